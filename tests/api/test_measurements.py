"""POST /api/snapshots/{id}/measurements: the upload is spooled to disk and parsed from
its path, within the size limit (413) and the stored-measurement quotas (507); a failed
upload stores nothing."""

import pytest

from app.dynamics import load_preset
from app.dynamics.measurement import FD3_REFERENCES
from app.dynamics.simulate import ImpactSettings, impact_test_frfs
from app.dynamics.uff_io import frf_csv
from app.services import measurements
from app.store.measurements import stored_bytes
from tests.api_helpers import count, db_state
from tests.conftest import make_client


@pytest.fixture(scope="module")
def frf_text() -> str:
    frfs = impact_test_frfs(
        load_preset("fd3"), FD3_REFERENCES[:1], ImpactSettings(fs=64, duration_s=4, averages=1)
    )
    return frf_csv(frfs)


def _snapshot(c, label: str = "upload") -> int:
    r = c.post("/api/machines/1/snapshots", json={"label": label, "condition": {}})
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _upload(c, sid: int, text: str, name: str = "frf.csv"):
    return c.post(f"/api/snapshots/{sid}/measurements", files=[("files", (name, text, "text/csv"))])


def _held(c, machine_id: int | None = 1) -> int:
    session = c.app.state.session_factory()
    try:
        with session.begin():
            return stored_bytes(session, machine_id)
    finally:
        session.close()


def test_the_route_parses_a_spooled_file_by_its_path(tmp_path, frf_text, monkeypatch):
    """The route never reads the upload into memory (UploadFile.read is not called): the
    parser gets the path of a temporary file holding the upload's bytes, removed after."""
    from starlette.datastructures import UploadFile

    def no_read(self, size=-1):
        raise AssertionError("the upload was read into memory")

    monkeypatch.setattr(UploadFile, "read", no_read)
    calls: list[tuple[str, str, bytes]] = []
    parse = measurements.parse_upload

    def spy(path, filename, *rest):
        with open(path, "rb") as f:
            calls.append((path, filename, f.read()))
        return parse(path, filename, *rest)

    monkeypatch.setattr(measurements, "parse_upload", spy)
    with make_client(tmp_path, analysis_workers=0) as c:
        r = _upload(c, _snapshot(c), frf_text)
        assert r.status_code == 201, r.text
    [(path, filename, content)] = calls
    assert filename == "frf.csv" and content == frf_text.encode()
    assert not (tmp_path / path).exists()


def test_over_the_size_limit_is_413_naming_the_setting(tmp_path, frf_text):
    with make_client(tmp_path, analysis_workers=0, max_upload_bytes=len(frf_text) - 1) as c:
        sid = _snapshot(c)
        before = db_state(c)
        r = _upload(c, sid, frf_text)
        assert r.status_code == 413
        assert f"the limit of {len(frf_text) - 1} bytes (MAX_UPLOAD_BYTES)" in r.json()["message"]
        assert db_state(c) == before


def test_machine_quota_just_under_accepted_over_is_507_and_stores_nothing(tmp_path, frf_text):
    """Each upload of the file stores the same bytes: a quota of exactly two uploads takes
    the second; the third is a 507 naming MEASUREMENT_QUOTA_MACHINE, nothing stored."""
    with make_client(tmp_path, analysis_workers=0) as c:
        sid = _snapshot(c)
        assert _upload(c, sid, frf_text).status_code == 201
        one = _held(c)
        settings = c.app.state.settings
        c.app.state.settings = settings.model_copy(update={"measurement_quota_machine": 2 * one})
        assert _upload(c, sid, frf_text).status_code == 201
        assert _held(c) == 2 * one
        before = db_state(c)
        r = _upload(c, sid, frf_text)
        assert r.status_code == 507, r.text
        body = r.json()
        assert body["error"] == "insufficient_storage"
        assert "machine 1 holds" in body["message"]
        assert "the quota MEASUREMENT_QUOTA_MACHINE is" in body["message"]
        assert db_state(c) == before and count(c, "measurements") == 2


def test_total_quota_counts_every_machine(tmp_path, frf_text, fd3):
    """MEASUREMENT_QUOTA_TOTAL sums the measurements of all machines: a second machine's
    upload that fits its own quota is refused once the total would pass."""
    with make_client(tmp_path, analysis_workers=0) as c:
        assert _upload(c, _snapshot(c), frf_text).status_code == 201
        one = _held(c)
        other = c.post("/api/machines", json=fd3.to_dict() | {"name": "FD-3 b"}).json()["id"]
        r = c.post(f"/api/machines/{other}/snapshots", json={"label": "b", "condition": {}})
        sid = r.json()["id"]
        settings = c.app.state.settings
        c.app.state.settings = settings.model_copy(update={"measurement_quota_total": 2 * one})
        assert _upload(c, sid, frf_text).status_code == 201
        before = db_state(c)
        r = _upload(c, sid, frf_text)
        assert r.status_code == 507
        assert "the quota MEASUREMENT_QUOTA_TOTAL is" in r.json()["message"]
        assert db_state(c) == before and _held(c, None) == 2 * one


@pytest.mark.slow
def test_a_large_file_of_bad_lines_is_422_with_50_errors_and_a_count(tmp_path):
    """8 MB of bad lines (400 000): 422 listing the first 50 (file, line, column, rule)
    and one count of the rest, nothing stored."""
    bad = "time_s,acc(1+X),acc(1+Y)\n" + "0.0,1.5,not-a-number\n" * 400_000
    with make_client(tmp_path, analysis_workers=1) as c:
        sid = _snapshot(c)
        before = db_state(c)
        r = _upload(c, sid, bad, "bad.csv")
        assert r.status_code == 422, r.text
        detail = r.json()["detail"]
        assert len(detail) == 51
        assert detail[0] == {
            "path": "bad.csv: line 2",
            "rule": "column 3: 'not-a-number' is not a finite number",
        }
        assert detail[49]["path"] == "bad.csv: line 51"
        assert detail[50] == {"path": "bad.csv", "rule": "… and 399 950 more lines with errors"}
        assert db_state(c) == before
