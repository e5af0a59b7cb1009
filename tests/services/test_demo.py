"""The demo history of a fresh database (SEED_DEMO_HISTORY), and its setting."""

import io
from datetime import UTC, datetime

import numpy as np
import pytest

from app.dynamics import apply_condition, modal_analysis
from app.services import demo_golden
from app.services.demo import HISTORY, demo_target, fingerprint
from app.services.measurements import running_records
from tests.api_helpers import count
from tests.conftest import make_client

# the demo history is seeded once, on one worker, for the module
pytestmark = pytest.mark.xdist_group("demo")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    with make_client(tmp_path_factory.mktemp("demo"), seed_demo_history=True) as c:
        yield c


def test_demo_history_a_year_of_snapshots_with_measurements(demo, fd3):
    """Four snapshots of FD-3 over a year, in the stated conditions, each with an impact
    test (FRFs at the nine points, triaxial) and running records at the nominal speed."""
    snaps = demo.get("/api/machines/1/snapshots").json()
    assert [s["label"] for s in snaps] == [h[1] for h in HISTORY]
    first, last = (datetime.fromisoformat(snaps[i]["taken_at"]) for i in (0, -1))
    assert (last - first).days == HISTORY[0][0] - HISTORY[-1][0]
    assert (datetime.now(UTC) - first).days >= 364
    detail = demo.get(f"/api/snapshots/{snaps[2]['id']}").json()
    assert detail["condition"]["isolator-1"]["stiffness"] == 0.7
    loose = demo.get(f"/api/snapshots/{snaps[3]['id']}").json()["condition"]
    assert loose["rotor-bearing-1"]["stiffness"] < 1 and loose["isolator-4"]["stiffness"] == 0.7
    # the stored results are the model's modes in that condition (an independent solve)
    f_model = modal_analysis(apply_condition(fd3, detail["condition"])).frequencies_hz
    f_stored = [m["frequency_hz"] for m in detail["results"]["modes"]]
    np.testing.assert_allclose(f_stored, f_model, rtol=1e-9, atol=1e-9)
    for s in snaps:
        items = demo.get(f"/api/snapshots/{s['id']}/measurements").json()
        assert [m["kind"] for m in items] == ["frf", "running"]
        assert len(items[0]["summary"]["responses"]) == 27
        assert items[1]["summary"]["speed_rpm"] == 2850.0


def test_demo_running_records_hold_the_unbalance_response(demo, fd3):
    """The running records' 1× line (the motor at 2850 rpm, 47.5 Hz) is the model's
    unbalance response: the record's spectral peak there against the simulator's
    amplitude, within the 2 % a 4 s Hann-free record of noise 0.002 m/s² allows."""
    from app.dynamics.measurement import triaxial
    from app.dynamics.simulate import unbalance_amplitudes

    session = demo.app.state.session_factory()
    try:
        sets = running_records(session, 1)
    finally:
        session.close()
    assert len(sets) == 1 and sets[0].speed_rpm == 2850.0
    recs = sets[0].records
    assert [str(r.channel) for r in recs] == [str(c) for c in triaxial(fd3.measurement_points)]
    ex = next(
        e
        for e in unbalance_amplitudes(
            fd3, fd3.measurement_points, triaxial(fd3.measurement_points), 2850.0
        )
        if e.body == "rotor"
    )
    w = 2 * np.pi * ex.frequency_hz
    k = int(np.argmax(np.abs(ex.displacement)))
    x = recs[k].data
    n = len(x)
    t = np.arange(n) * recs[k].dt
    amp = 2 * abs(np.sum(x * np.exp(-1j * w * t))) / n  # the record holds whole periods
    assert amp == pytest.approx(abs(ex.displacement[k]) * w**2, rel=0.02)


def test_demo_setting_off_and_presets_off(tmp_path):
    """SEED_DEMO_HISTORY=false: FD-3 alone; SEED_PRESETS=false: nothing at all."""
    with make_client(tmp_path / "a", seed_demo_history=False) as c:
        assert count(c, "snapshots") == 0 and count(c, "machines") == 1
    with make_client(tmp_path / "b", seed_presets=False, seed_demo_history=True) as c:
        assert count(c, "machines") == 0 and count(c, "measurements") == 0


def test_demo_running_records_are_analysed_for_the_fleet(demo):
    """Each demo snapshot's running records are analysed as an upload would be, so the
    fleet overview shows FD-3's severity from the latest of them (and not 'never measured')."""
    snaps = demo.get("/api/machines/1/snapshots").json()
    for s in snaps:
        runs = demo.get(f"/api/snapshots/{s['id']}/running").json()
        assert len(runs) == 1
    fleet = demo.get("/api/fleet").json()
    rows = fleet["machines"] if isinstance(fleet, dict) else fleet
    fd3 = next(r for r in rows if r["name"] == "FD-3")
    assert fd3["worst_zone"] in ("A", "B", "C", "D")
    assert fd3["worst_velocity_rms_mm_s"] > 0
    assert fd3["last_measurement_at"] is not None


def _stored_history(client) -> demo_golden.Golden:
    """The demo history stored in ``client``'s database, as the golden file holds it."""
    session = client.app.state.session_factory()
    try:
        target = demo_target(session)
        assert target is not None
        return demo_golden.golden_of(session, target[0], fingerprint(target[2]))
    finally:
        session.close()


def test_demo_history_is_the_golden_files_rows(demo):
    """Start-up stored the golden file's rows: the file fits today's inputs (the FD-3
    preset, the history, the tests' settings) and the stored snapshots and measurements
    are its content, arrays bit for bit."""
    golden = demo_golden.read()
    assert golden is not None, f"no golden file at {demo_golden.GOLDEN}"
    stored = _stored_history(demo)
    assert golden.fingerprint == stored.fingerprint, (
        "the demo's inputs changed: regenerate the golden file (make demo-golden)"
    )
    assert demo_golden.differences(stored, golden) == []


@pytest.mark.slow  # computes the whole demo history (about 10 s on an idle core)
def test_golden_file_is_what_the_computation_gives(tmp_path, monkeypatch):
    """Without the golden file, start-up computes the demo history (impact tests, running
    records and their analyses): what it stores is the golden file's content, exactly.
    This fails when the computation changes; then regenerate the file."""
    golden = demo_golden.read()
    assert golden is not None
    monkeypatch.setattr(demo_golden, "GOLDEN", tmp_path / "none.zip")
    with make_client(tmp_path / "computed", seed_demo_history=True) as c:
        computed = _stored_history(c)
    assert demo_golden.differences(computed, golden) == [], (
        "the demo history's computation changed: regenerate the golden file with "
        "`python -m app.services.demo_golden` (make demo-golden) and commit it"
    )


def test_golden_file_round_trip_and_differences(tmp_path):
    """The golden file written and read back is the same history; a changed array, result
    or column is named by ``differences``."""
    golden = demo_golden.read()
    assert golden is not None
    path = tmp_path / "copy.zip"
    demo_golden.write(golden, path)
    again = demo_golden.read(path)
    assert again is not None and demo_golden.differences(again, golden) == []
    first = golden.snapshots[0]
    m = first.measurements[0]
    arrays = demo_golden._arrays(m.data)
    key = next(iter(arrays))
    arrays[key] = arrays[key].copy()
    arrays[key].flat[0] += 1e-3  # one value
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    changed = demo_golden.GoldenMeasurement({**m.columns, "file_format": "csv"}, buf.getvalue())
    snap = demo_golden.GoldenSnapshot({**first.results, "x": 1}, (changed, *first.measurements[1:]))
    other = demo_golden.Golden(golden.fingerprint, (snap, *golden.snapshots[1:]))
    assert demo_golden.differences(other, golden) == [
        "snapshot 0: results",
        "snapshot 0, measurement 0: file_format",
        "snapshot 0, measurement 0: data",
    ]
