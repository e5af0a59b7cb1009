"""The flagship: an FD-3 impact test with the isolators at 70 % goes UFF file → upload →
modal estimation → identification, through the API; and the same with the machine as
installed, where no wear may be reported. Also the upload's error and storage rules."""

import io
import re

import numpy as np
import pytest

from app.dynamics import apply_condition
from app.dynamics.measurement import FD3_REFERENCES
from app.dynamics.simulate import ImpactSettings, impact_test_frfs, running_records
from app.dynamics.uff_io import frf_csv, frf_datasets, time_datasets, uff_bytes
from tests.api_helpers import count, estimate_and_identify
from tests.conftest import _role_client, make_client

# one worker for the module: the impact-test syntheses below (module fixtures) are made once
# in the run, not once on each worker that gets one of these tests
# the chain end to end (an impact test simulated, estimated, identified): slow
pytestmark = [pytest.mark.xdist_group("flagship"), pytest.mark.slow]

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
ACQUISITION = ImpactSettings(fs=640, oversample=8, duration_s=16, averages=4, noise=1e-4, seed=7)
"""As the core's flagship test: 0.0625 Hz lines over 16 s (the 4.9 Hz frame modes, ζ 1.4 %,
decay within a record), 4 hits per reference, noise 1e-4 of each channel's peak."""
F_MAX = 160.0  # Hz: every elastic mode of FD-3 (the highest, 119–150 Hz) below it


def _impact_uff(machine) -> bytes:
    frfs = impact_test_frfs(machine, FD3_REFERENCES, ACQUISITION, F_MAX)
    return uff_bytes(frf_datasets(frfs, binary=True))


@pytest.fixture(scope="module")
def worn_uff(fd3) -> bytes:
    return _impact_uff(apply_condition(fd3, WORN))


@pytest.fixture(scope="module")
def installed_uff(fd3) -> bytes:
    return _impact_uff(fd3)


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    # analyses in the request's thread: the module's client is not shared with a pool
    with make_client(tmp_path_factory.mktemp("flagship"), analysis_workers=0) as c:
        yield c


def _snapshot(api, label: str) -> int:
    r = api.post("/api/machines/1/snapshots", json={"label": label, "condition": {}})
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _diagnose(api, uff: bytes, label: str) -> tuple[dict, dict, dict]:
    sid = _snapshot(api, label)
    file = ("impact.uff", uff, "application/octet-stream")
    stored, est, ident = estimate_and_identify(api, "", 1, sid, file, shapes=False)
    return stored, est, {g["group"]: g for g in ident["groups"]}


def _worn(g: dict) -> bool:
    """A wear verdict: an identified stiffness whose 95 % interval lies below 100 %."""
    return g["stiffness_status"] == "identifiable" and g["stiffness_interval"][1] < 1.0


def test_flagship_worn_isolators_through_the_api(api, worn_uff, fd3):
    """Isolators at 70 %: recovered as 70 % ± 2 % (the issue's bound; the estimate's own σ
    is ~0.3 %), identifiable, with a wear verdict; the spindle and rotor bearings unchanged:
    100 % ± 3 % (the core test's 2 % plus the rotor bearings' weaker determination from
    frequencies alone) and 100 % inside their 95 % interval."""
    stored, est, groups = _diagnose(api, worn_uff, "isolators worn (impact test)")
    assert stored["kind"] == "frf" and stored["file_format"] == "uff"
    assert len(stored["summary"]["responses"]) == 27
    assert len(stored["summary"]["references"]) == 7
    # EMA against the model the data came from: every estimated mode near a worn-model
    # mode: the frame modes (< 40 Hz) to 0.5 % (LSCF on H1 with 1e-4 noise), the heavily
    # damped bearing modes above 80 Hz to 1.5 % (measured 1.2 % at 121.7 Hz). The MAC is
    # against the baseline model (the estimate's guide), not the worn one: no bound here
    damped = _modal(api, WORN)["damped_modes"]
    worn_f = np.array([d["natural_frequency_hz"] for d in damped])
    for m in est["modes"]:
        off = np.min(np.abs(worn_f - m["frequency_hz"]) / m["frequency_hz"])
        assert off < (5e-3 if m["frequency_hz"] < 40 else 1.5e-2)
    found = np.array([m["frequency_hz"] for m in est["modes"]])
    # frame modes (they carry the isolators) and bearing modes (the bearings) are there;
    # of the close frame pairs (4.13/4.15 Hz, 18.4/18.8 Hz) these data give one each
    assert np.count_nonzero(found < 40) >= 4 and np.count_nonzero(found > 80) >= 2
    assert np.median(est["reconstruction_error"]) < 0.05
    assert len(est["mac"]) == len(est["modes"])
    assert est["chart"]["data"] and est["chart"]["layout"]["yaxis"]["title"]["text"]
    iso = groups["isolator"]
    assert iso["stiffness_factor"] == pytest.approx(0.70, abs=0.02)
    assert _worn(iso)
    assert re.match(r"isolator: stiffness 70(\.\d+)?% ", iso["verdict"]), iso["verdict"]
    for name in ("spindle-bearing", "rotor-bearing"):
        g = groups[name]
        assert g["stiffness_factor"] == pytest.approx(1.0, abs=0.03)
        lo, hi = g["stiffness_interval"]
        assert lo <= 1.0 <= hi
        assert not _worn(g)


def test_flagship_as_installed_reports_no_wear(api, installed_uff):
    """The negative case: the same test on the machine as installed gives the isolators
    at 100 % ± 2 % with 100 % inside their interval, and no group is reported worn."""
    _, _, groups = _diagnose(api, installed_uff, "as installed (impact test)")
    iso = groups["isolator"]
    assert iso["stiffness_factor"] == pytest.approx(1.0, abs=0.02)
    lo, hi = iso["stiffness_interval"]
    assert lo <= 1.0 <= hi
    assert not any(_worn(g) for g in groups.values())


def _modal(api, condition: dict) -> dict:
    r = api.post("/api/machines/1/snapshots", json={"label": "model", "condition": condition})
    assert r.status_code == 201, r.text
    return r.json()["results"]


def test_estimate_stores_shapes_at_points_for_identification(api, worn_uff):
    """With shapes, the stored measured data are at measured points and directions
    (shape_points), and identification takes them: the isolators again at 70 % ± 2 %."""
    sid = _snapshot(api, "with shapes")
    api.post(
        f"/api/snapshots/{sid}/measurements",
        files=[("files", ("impact.uff", worn_uff, "application/octet-stream"))],
    ).raise_for_status()
    est = api.post(f"/api/snapshots/{sid}/modal-estimate", json={}).json()
    measured = api.get(f"/api/snapshots/{sid}").json()["measured"]
    assert measured["shape_points"][:3] == ["1+X", "1+Y", "1+Z"]
    assert len(measured["mode_shapes"]) == len(est["modes"])
    again = api.get(f"/api/snapshots/{sid}/modal-estimate")
    assert again.status_code == 200 and again.json()["modes"] == est["modes"]
    ident = api.post("/api/machines/1/identify", json={"snapshot": sid, "damping": False})
    assert ident.status_code == 200, ident.text
    iso = next(g for g in ident.json()["groups"] if g["group"] == "isolator")
    assert iso["stiffness_factor"] == pytest.approx(0.70, abs=0.02)


def test_bad_file_names_file_and_dataset_and_stores_nothing(api, worn_uff, fd3):
    """A good file and a bad one in one upload: 422 naming the bad file and its line or
    dataset; neither is stored."""
    sid = _snapshot(api, "bad upload")
    before = count(api, "measurements")
    bad_csv = b"frequency_hz,re(1+X/5+X),im(1+X/5+X)\n0,0,0\n0.5,abc,0\n"
    r = api.post(
        f"/api/snapshots/{sid}/measurements",
        files=[
            ("files", ("good.uff", worn_uff, "application/octet-stream")),
            ("files", ("bad.csv", bad_csv, "text/csv")),
        ],
    )
    assert r.status_code == 422, r.text
    paths = [d["path"] for d in r.json()["detail"]]
    assert any(p.startswith("bad.csv: line 3") for p in paths), paths
    assert count(api, "measurements") == before
    # a node that is no measurement point
    frfs = impact_test_frfs(
        fd3, FD3_REFERENCES[:1], ImpactSettings(fs=64, duration_s=4, averages=1)
    )
    text = frf_csv(frfs).replace("(21+", "(99+")
    r = api.post(
        f"/api/snapshots/{sid}/measurements", files=[("files", ("nodes.csv", text, "text/csv"))]
    )
    assert r.status_code == 422
    assert "node" in r.json()["detail"][0]["rule"] and "99" in r.json()["detail"][0]["rule"]
    assert count(api, "measurements") == before


def test_csv_frfs_and_running_records_are_stored_and_listed(api, fd3):
    """CSV FRFs (re/im) are kind frf; UFF time records without a force are kind running,
    with the speed given; GET lists them in order."""
    sid = _snapshot(api, "csv and running")
    frfs = impact_test_frfs(
        fd3, FD3_REFERENCES[:2], ImpactSettings(fs=64, duration_s=4, averages=1)
    )
    recs = running_records(fd3, fd3.measurement_points, [c for c in frfs.responses[:3]], 2850.0)
    r = api.post(
        f"/api/snapshots/{sid}/measurements",
        files=[
            ("files", ("frf.csv", frf_csv(frfs), "text/csv")),
            (
                "files",
                ("run.uff", io.BytesIO(uff_bytes(time_datasets(recs))), "application/octet-stream"),
            ),
        ],
        data={"speed_rpm": "2850"},
    )
    assert r.status_code == 201, r.text
    listed = api.get(f"/api/snapshots/{sid}/measurements").json()
    assert [(m["filename"], m["kind"], m["file_format"]) for m in listed] == [
        ("frf.csv", "frf", "csv"),
        ("run.uff", "running", "uff"),
    ]
    assert listed[1]["summary"]["speed_rpm"] == 2850.0
    assert [x["channel"] for x in listed[1]["summary"]["records"]] == ["1+X", "1+Y", "1+Z"]
    # the service hands the running records back unchanged (the alarms' input)
    from app.services.measurements import running_records as stored_running

    session = api.app.state.session_factory()
    try:
        sets = stored_running(session, sid)
    finally:
        session.close()
    assert len(sets) == 1 and sets[0].speed_rpm == 2850.0
    np.testing.assert_allclose(sets[0].records[0].data, recs[0].data, rtol=1e-6)


def test_upload_and_estimate_need_engineer(api):
    sid = _snapshot(api, "roles")
    viewer = _role_client(api, "viewer")
    r = viewer.post(
        f"/api/snapshots/{sid}/measurements", files=[("files", ("x.csv", b"x", "text/csv"))]
    )
    assert r.status_code == 403
    assert viewer.get(f"/api/snapshots/{sid}/measurements").status_code == 200
    assert viewer.post(f"/api/snapshots/{sid}/modal-estimate", json={}).status_code == 403


def test_estimate_over_its_budget_is_refused_before_any_work(tmp_path, fd3, monkeypatch):
    """MAX_COST_EMA one unit under the request's cost: 422 naming the budget and the
    formula (27 FRFs × 122 lines to 30.4 Hz, the default band's cut at 0.95 × 32 Hz, × 80²),
    the worker never reached, nothing stored; at the cost itself the work starts."""
    from app.services import compute, workers
    from tests.api_helpers import db_state

    frfs = impact_test_frfs(
        fd3, FD3_REFERENCES[:1], ImpactSettings(fs=64, duration_s=4, averages=1)
    )
    cost = 27 * 122 * 80**2
    with make_client(tmp_path, analysis_workers=0) as c:
        sid = _snapshot(c, "budget")
        c.post(
            f"/api/snapshots/{sid}/measurements",
            files=[("files", ("frf.csv", frf_csv(frfs), "text/csv"))],
        ).raise_for_status()
        calls: list[str] = []

        def never(kind, *args, **kwargs):
            calls.append(kind)
            raise RuntimeError(kind)

        monkeypatch.setattr(workers, "_in_worker", never)
        monkeypatch.setattr(compute, "run", never)
        settings = c.app.state.settings
        c.app.state.settings = settings.model_copy(update={"max_cost_ema": cost - 1})
        before = db_state(c)
        r = c.post(f"/api/snapshots/{sid}/modal-estimate", json={})
        assert r.status_code == 422, r.text
        message = r.json()["message"]
        assert "(MAX_COST_EMA)" in message and "27 × 122 × 80²" in message, message
        assert calls == [] and db_state(c) == before
        c.app.state.settings = settings.model_copy(update={"max_cost_ema": cost})
        with pytest.raises(RuntimeError):
            c.post(f"/api/snapshots/{sid}/modal-estimate", json={})
        assert calls == ["ema"]


def test_uploads_have_their_own_size_limit(tmp_path):
    """An upload larger than MAX_UPLOAD_BYTES is a 413 naming it, nothing stored; the same
    size is allowed on the upload path while other requests keep MAX_REQUEST_BYTES."""
    with make_client(tmp_path, max_request_bytes=2048, max_upload_bytes=8192) as c:
        sid = _snapshot(c, "sizes")
        big = ("files", ("x.csv", b"#" * 9000, "text/csv"))
        r = c.post(f"/api/snapshots/{sid}/measurements", files=[big])
        assert r.status_code == 413 and "MAX_UPLOAD_BYTES" in r.json()["message"]
        mid = ("files", ("x.csv", b"#" * 4000 + b"\nfrequency_hz\n", "text/csv"))
        r = c.post(f"/api/snapshots/{sid}/measurements", files=[mid])
        assert r.status_code == 422  # past the size limit, refused by the parser
        r = c.post("/api/machines/1/snapshots", json={"label": "x" * 4000})
        assert r.status_code == 413 and "MAX_REQUEST_BYTES" in r.json()["message"]
        assert count(c, "measurements") == 0
