"""Downloads of what a snapshot stored: an uploaded measurement as UFF58 (read back by
pyuff, whatever format it came in), the modal estimate and the identification as CSV
and JSON, each with the numbers the API answered; and the refusals (404, 422)."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from app.dynamics import apply_condition
from app.dynamics.measurement import FD3_REFERENCES, triaxial
from app.dynamics.simulate import ImpactSettings, impact_test_frfs, running_records
from app.dynamics.uff_io import frf_csv, read_measurement, time_csv
from tests.conftest import make_client

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
#: the demo's modest impact test (0.125 Hz lines to 150 Hz, one hit): a quick estimate
ACQUISITION = ImpactSettings(fs=320, oversample=2, duration_s=8, averages=1, noise=1e-4, seed=3)


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    with make_client(tmp_path_factory.mktemp("downloads"), analysis_workers=0) as c:
        yield c


@pytest.fixture(scope="module")
def frfs(fd3):
    return impact_test_frfs(apply_condition(fd3, WORN), FD3_REFERENCES, ACQUISITION, 150.0)


@pytest.fixture(scope="module")
def estimated(api, frfs) -> dict:
    """A snapshot whose FRFs came as CSV, estimated and identified."""
    r = api.post("/api/machines/1/snapshots", json={"label": "=impact, CSV", "condition": {}})
    sid = r.json()["id"]
    up = api.post(
        f"/api/snapshots/{sid}/measurements",
        files=[("files", ("=impact test.csv", frf_csv(frfs).encode(), "text/csv"))],
    )
    assert up.status_code == 201, up.text
    est = api.post(f"/api/snapshots/{sid}/modal-estimate", json={"shapes": True})
    assert est.status_code == 200, est.text
    ident = api.post("/api/machines/1/identify", json={"snapshot": sid, "damping": False})
    assert ident.status_code == 200, ident.text
    return {"sid": sid, "mid": up.json()[0]["id"], "est": est.json(), "ident": ident.json()}


def _rows(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def test_a_csv_upload_downloads_as_uff58_with_the_stored_frfs(api, estimated, frfs):
    r = api.get(f"/api/snapshots/{estimated['sid']}/measurements/{estimated['mid']}/uff")
    assert r.status_code == 200
    assert r.headers["content-type"] == "application/octet-stream"
    # the user's file name, reduced to a safe one, with the UFF extension
    assert 'filename="impact-test.uff"' in r.headers["content-disposition"]
    fmt, back, records = read_measurement(r.content)  # pyuff reads it
    assert fmt == "uff" and back is not None and records == []
    assert back.responses == frfs.responses and back.references == frfs.references
    np.testing.assert_allclose(back.frequency_hz, frfs.frequency_hz, rtol=1e-12)
    # stored in single precision (complex64: 6e-8 relative), so that far from the generator
    scale = np.abs(frfs.H).max()
    assert np.abs(back.H - frfs.H).max() < 1e-6 * scale
    # the coherence goes along (function type 6), float32 as stored: 1.2e-7 absolute
    assert back.coherence is not None and frfs.coherence is not None
    assert np.abs(back.coherence - frfs.coherence).max() < 1e-6


def test_running_records_download_as_uff58_time_records(api, fd3):
    sid = api.post("/api/machines/1/snapshots", json={"label": "running"}).json()["id"]
    channels = list(triaxial(fd3.measurement_points[:1]))
    records = running_records(fd3, fd3.measurement_points, channels, 2850.0, duration_s=1.0)
    up = api.post(
        f"/api/snapshots/{sid}/measurements",
        files=[("files", ("run.csv", time_csv(records).encode(), "text/csv"))],
        data={"speed_rpm": "2850"},
    )
    assert up.status_code == 201, up.text
    r = api.get(f"/api/snapshots/{sid}/measurements/{up.json()[0]['id']}/uff")
    assert r.status_code == 200
    _, back_frfs, back = read_measurement(r.content)
    assert back_frfs is None and len(back) == len(records)
    for a, b in zip(records, back, strict=True):
        assert (a.channel, a.quantity) == (b.channel, b.quantity)
        assert b.dt == pytest.approx(a.dt, rel=1e-9)
        # float32 storage: 1.2e-7 relative to the record's peak
        assert np.abs(a.data - b.data).max() <= 2e-7 * np.abs(a.data).max()


def test_the_estimate_downloads_as_csv_and_json_with_the_answered_numbers(api, estimated):
    sid, est = estimated["sid"], estimated["est"]
    r = api.get(f"/api/snapshots/{sid}/modal-estimate/download")  # CSV by default
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    assert f'filename="modal-estimate-snapshot-{sid}.csv"' in r.headers["content-disposition"]
    rows = _rows(r.text)
    header, body = rows[0], rows[1:]
    assert header[:3] == ["mode", "frequency_hz", "damping_ratio"]
    loose = [row for row in body if row[0] == "not matched"]
    assert len(loose) == len(est["not_matched"]) and len(body) - len(loose) == len(est["modes"]) > 0
    col = {name: k for k, name in enumerate(header)}
    for row, mode in zip(body[: len(est["modes"])], est["modes"], strict=True):
        # full precision (repr): equal to the JSON's numbers, not rounded
        assert float(row[col["frequency_hz"]]) == mode["frequency_hz"]
        assert int(row[col["model_mode"]]) == mode["model_mode"]
        first = est["responses"][0]
        assert float(row[col[f"shape_re({first})"]]) == mode["shape_real"][0]
        assert float(row[col[f"shape_im({first})"]]) == mode["shape_imag"][0]
    j = api.get(f"/api/snapshots/{sid}/modal-estimate/download?format=json")
    assert j.status_code == 200 and j.headers["content-type"] == "application/json"
    data = j.json()
    assert "chart" not in data  # the data, not the figure
    # every field the API answered, as answered (the stored modes may hold more)
    assert [{k: m[k] for k in a} for m, a in zip(data["modes"], est["modes"], strict=True)] == est[
        "modes"
    ]
    assert data["measured"] == est["measured"]


def test_the_identification_downloads_as_csv_and_json(api, estimated):
    sid, ident = estimated["sid"], estimated["ident"]
    r = api.get(f"/api/snapshots/{sid}/identification/download?format=csv")
    assert r.status_code == 200
    rows = _rows(r.text)
    col = {name: k for k, name in enumerate(rows[0])}
    by_group = {row[col["group"]]: row for row in rows[1:]}
    assert set(by_group) == {g["group"] for g in ident["groups"]}
    for g in ident["groups"]:
        row = by_group[g["group"]]
        assert float(row[col["stiffness_factor"]]) == g["stiffness_factor"]
        assert [float(row[col["stiffness_low"]]), float(row[col["stiffness_high"]])] == g[
            "stiffness_interval"
        ]
        assert row[col["stiffness_status"]] == g["stiffness_status"]
        assert row[col["verdict"]] == g["verdict"]
        assert row[col["damping_factor"]] == ""  # not fitted (damping: false)
    j = api.get(f"/api/snapshots/{sid}/identification/download?format=json")
    assert j.status_code == 200
    assert j.json()["groups"] == ident["groups"] and j.json()["verdict"] == ident["verdict"]


def test_a_formula_like_text_is_not_run_by_a_spreadsheet():
    from app.services.downloads import csv_text

    rows = _rows(csv_text(["name", "x"], [["=SUM(A1)", -1.5], ["-x", None], ["+1", "@a"]]).decode())
    assert rows[1:] == [["'=SUM(A1)", "-1.5"], ["'-x", ""], ["'+1", "'@a"]]


def test_missing_things_are_404_and_a_bad_format_422(api, estimated):
    sid = api.post("/api/machines/1/snapshots", json={"label": "empty"}).json()["id"]
    for path in (
        f"/api/snapshots/{sid}/modal-estimate/download",
        f"/api/snapshots/{sid}/identification/download?format=json",
        f"/api/snapshots/{sid}/measurements/{estimated['mid']}/uff",  # another snapshot's
        "/api/snapshots/999999/modal-estimate/download",
        "/api/snapshots/999999/measurements/1/uff",
    ):
        r = api.get(path)
        assert r.status_code == 404, (path, r.text)
        assert r.json()["detail"][0]["path"] == "id"
    r = api.get(f"/api/snapshots/{estimated['sid']}/modal-estimate/download?format=xlsx")
    assert r.status_code == 422
    assert r.json()["detail"][0]["path"] == "format"
