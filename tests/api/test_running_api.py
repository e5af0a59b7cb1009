"""Running vibration through the API: a sine of known amplitude gives its RMS, zone edges
on both sides, the unbalance recovered from records simulated with a known unbalance, bad
files named with nothing stored, the spectrum and waterfall charts."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import text

from app.dynamics import load_preset
from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, Channel, parse_points
from app.dynamics.operating import SEVERITY_LIMITS
from app.dynamics.simulate import running_records
from app.dynamics.uff_io import TimeRecord, time_csv, time_datasets, write_uff

FS, T = 2560.0, 4.0
POINTS = json.dumps(list(FD3_MEASUREMENT_POINTS))


def snapshot(client, label="running", condition=None, taken_at=None) -> int:
    body = {"label": label, "condition": condition or {}}
    if taken_at:
        body["taken_at"] = taken_at
    r = client.post("/api/machines/1/snapshots", json=body)
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def running_rows(client) -> int:
    with client.app.state.engine.connect() as conn:
        return int(conn.execute(text("SELECT count(*) FROM running_measurements")).scalar_one())


def upload(client, sid, files, **form):
    data = {k: str(v) for k, v in form.items()}
    return client.post(
        f"/api/snapshots/{sid}/running",
        files=[("files", (name, content, "application/octet-stream")) for name, content in files],
        data=data,
    )


def sine_csv(amplitudes_m_s: list[float], f0: float = 50.0) -> bytes:
    """Velocity sines v = a sin(2π f0 t) at nodes 1, 2, … in +X."""
    t = np.arange(int(FS * T)) / FS
    recs = [
        TimeRecord(Channel(k + 1, 1), "velocity", 1 / FS, a * np.sin(2 * math.pi * f0 * t))
        for k, a in enumerate(amplitudes_m_s)
    ]
    return time_csv(recs).encode()


def test_a_sine_gives_its_rms_and_zones_either_side_of_a_boundary(client):
    """RMS of a sin = a/√2: 1e-4 relative (the Hann window's leakage out of 10–1000 Hz is
    below that for a line 40 lines inside the band). The B/C boundary of ISO 10816-1
    class I (1.8 mm/s) with the RMS 0.2 % below and above it: zone B, then C."""
    bc = SEVERITY_LIMITS["iso10816-1-class-I"][1]
    rms = [3.0, bc * 0.998, bc * 1.002]  # mm/s
    amps = [math.sqrt(2) * v * 1e-3 for v in rms]
    sid = snapshot(client)
    r = upload(client, sid, [("sines.csv", sine_csv(amps))], speed_rpm=2850)
    assert r.status_code == 201, r.text
    res = r.json()["result"]
    got = {c["channel"]: c for c in res["channels"]}
    for k, v in enumerate(rms):
        assert got[f"{k + 1}+X"]["velocity_rms_mm_s"] == pytest.approx(v, rel=1e-4)
    assert [got[f"{k}+X"]["zone"] for k in (1, 2, 3)] == ["C", "B", "C"]
    assert res["speed_estimated"] is False and res["speed_rpm"] == 2850
    # the points are the definition's measurement points, by node (FD-3: 1–5 on the frame)
    assert [got[f"{k}+X"]["body"] for k in (1, 2, 3)] == ["frame", "frame", "frame"]
    assert got["1+X"]["point"] == [0.309, 0.316, -0.55]
    assert res["worst_zone"] == "C" and res["worst_channel"] == "1+X"


def test_a_sine_across_the_ca_d_boundary_and_a_zone_a_case(client):
    """Both sides of C/D (4.5 mm/s) and of A/B (0.71 mm/s), and an order peak's amplitude:
    the 1× of the motor at 47.5 Hz read back as the sine's amplitude (1e-6 relative: the
    least-squares fit at the exact order frequency is exact for a pure sine)."""
    _, _, cd = SEVERITY_LIMITS["iso10816-1-class-I"]
    ab = SEVERITY_LIMITS["iso10816-1-class-I"][0]
    rms = [cd * 0.998, cd * 1.002, ab * 0.99]
    amps = [math.sqrt(2) * v * 1e-3 for v in rms]
    sid = snapshot(client)
    r = upload(client, sid, [("s.csv", sine_csv(amps, f0=47.5))], speed_rpm=2850)
    assert r.status_code == 201, r.text
    chans = r.json()["result"]["channels"]
    assert [c["zone"] for c in chans] == ["C", "D", "A"]
    motor = next(p for p in chans[0]["peaks"] if p["rotor"] == "rotor" and p["order"] == 1.0)
    assert motor["frequency_hz"] == pytest.approx(47.5, rel=1e-12)
    assert motor["velocity_mm_s"] == pytest.approx(1e3 * amps[0], rel=1e-6)
    assert motor["phase_deg"] is None  # no reference given


@pytest.mark.parametrize("fmt", ["uff", "csv"])
def test_unbalance_recovered_from_simulated_records(client, tmp_path: Path, fmt):
    """FD-3 running at 2870 rpm with the spindle's unbalance tripled, 5 mm/s² noise; speed
    not given. The estimated speed within 0.05 rpm, the unbalance ratios 3 (spindle) and 1
    (motor) within 1 % (the core's test shows the noise leaves < 0.3 %), U in kg·m = ratio
    × the definition's, the G grade of e·Ω; phases relative to the reference are 0 there."""
    fd3 = load_preset("fd3")
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    channels = [Channel(11, 1), Channel(11, 2), Channel(21, 1), Channel(21, 2), Channel(5, 1)]
    u_sp = 3 * fd3.rotors[1].unbalance_kg_m
    recs = running_records(
        fd3, pts, channels, 2870.0, fs=FS, duration_s=T, noise_rms=5e-3, seed=7,
        unbalance_kg_m={"spindle": u_sp},
    )  # fmt: skip
    if fmt == "uff":
        path = tmp_path / "run.uff"
        write_uff(path, time_datasets(recs))
        content = path.read_bytes()
    else:
        content = time_csv(recs).encode()
    sid = snapshot(client)
    r = upload(client, sid, [(f"run.{fmt}", content)], points=POINTS, reference="11+X")
    assert r.status_code == 201, r.text
    res = r.json()["result"]
    assert res["speed_estimated"] and res["speed_rpm"] == pytest.approx(2870.0, abs=0.05)
    est = {u["rotor"]: u for u in res["unbalance"]}
    assert est["spindle"]["ratio"] == pytest.approx(3.0, rel=0.01)
    assert est["rotor"]["ratio"] == pytest.approx(1.0, rel=0.01)
    assert est["spindle"]["unbalance_kg_m"] == pytest.approx(u_sp, rel=0.01)
    assert est["spindle"]["model_unbalance_kg_m"] == fd3.rotors[1].unbalance_kg_m
    m = fd3.bodies[fd3.body_index["spindle"]].mass
    omega = 2 * math.pi * res["rotor_speeds_rpm"]["spindle"] / 60
    g = 1e3 * est["spindle"]["unbalance_kg_m"] / m * omega
    assert est["spindle"]["g_mm_s"] == pytest.approx(g, rel=1e-9)
    # measured 1× beside the model's (from U₀): their ratio is the estimate, channel by channel
    nose = next(c for c in est["spindle"]["channels"] if c["channel"] == "11+X")
    assert nose["measured_mm_s"] / nose["model_mm_s"] == pytest.approx(3.0, rel=0.01)
    ref = next(c for c in res["channels"] if c["channel"] == "11+X")
    assert all(p["phase_deg"] == pytest.approx(0.0, abs=1e-9) for p in ref["peaks"])
    assert ref["label"] == "spindle nose" and ref["zone"] == "D"


def test_bad_files_name_file_and_line_and_store_nothing(client, tmp_path):
    sid = snapshot(client)
    good = sine_csv([1e-3])
    bad = b"# time records\ntime_s,vel(1+X)#1\n0.0,1.0\n0.0004,abc\n"
    r = upload(client, sid, [("good.csv", good), ("bad.csv", bad)], speed_rpm=2850)
    assert r.status_code == 422, r.text
    body = r.json()
    paths = [d["path"] for d in body["detail"]]
    assert any(p.startswith("files[bad.csv].line 4") for p in paths), body
    # a UFF with a broken dataset names it
    r = upload(client, sid, [("x.uff", b"    -1\n    58\nnot a dataset\n    -1\n")])
    assert r.status_code == 422
    assert r.json()["detail"][0]["path"].startswith("files[x.uff]")
    # force records are no running records; FRFs neither; a duplicate channel
    force = b"# t\ntime_s,force(1+X)#1\n0,1\n0.1,2\n0.2,3\n"
    r = upload(client, sid, [("f.csv", force)])
    assert r.status_code == 422 and "not a running record" in r.json()["detail"][0]["rule"]
    r = upload(client, sid, [("a.csv", good), ("b.csv", good)], speed_rpm=2850)
    assert r.status_code == 422 and "appears twice" in r.json()["detail"][0]["rule"]
    # nodes without points; a bad standard; a bad reference; bad points JSON
    r = upload(client, sid, [("g.csv", sine_csv([1e-3] * 6))], speed_rpm=2850)  # no node 6
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "points"
    r = upload(client, sid, [("g.csv", good)], speed_rpm=2850, standard="iso-nothing")
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "standard"
    r = upload(client, sid, [("g.csv", good)], speed_rpm=2850, reference="9+Q")
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "reference"
    r = upload(client, sid, [("g.csv", good)], speed_rpm=2850, points="[{")
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "points"
    # a sampling rate too low for the 1000 Hz band
    t = np.arange(1200) / 1000.0
    low = time_csv([TimeRecord(Channel(1, 1), "velocity", 1e-3, np.sin(2 * math.pi * 50 * t))])
    r = upload(client, sid, [("low.csv", low.encode())], speed_rpm=2850)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "band"
    # too short (0.5 s); values no vibration record has (units wrong)
    t = np.arange(1280) / FS
    short = time_csv([TimeRecord(Channel(1, 1), "velocity", 1 / FS, np.sin(100 * t))])
    r = upload(client, sid, [("short.csv", short.encode())], speed_rpm=2850)
    assert r.status_code == 422 and "at least 1 s" in r.json()["detail"][0]["rule"]
    huge = sine_csv([1e7])
    r = upload(client, sid, [("huge.csv", huge)], speed_rpm=2850)
    assert r.status_code == 422 and "not a plausible" in r.json()["detail"][0]["rule"]
    assert r.json()["detail"][0]["path"] == "files[huge.csv]"
    r = upload(client, sid, [("g.csv", good)], speed_rpm=2850, points="[" * 5000 + "]" * 5000)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "points"
    assert running_rows(client) == 0
    assert client.get(f"/api/snapshots/{sid}/running").json() == []
    r = upload(client, 999, [("g.csv", good)], speed_rpm=2850)
    assert r.status_code == 404 and running_rows(client) == 0


def test_roles(client, viewer_client, engineer_client):
    sid = snapshot(client)
    files = [("g.csv", sine_csv([1e-3]))]
    assert upload(viewer_client, sid, files, speed_rpm=2850).status_code == 403
    r = upload(engineer_client, sid, files, speed_rpm=2850)
    assert r.status_code == 201
    rid = r.json()["id"]
    assert viewer_client.get(f"/api/running/{rid}").status_code == 200
    assert viewer_client.get(f"/api/snapshots/{sid}/running").json()[0]["id"] == rid


def test_spectrum_and_waterfall_charts(client):
    """The spectrum marks every rotor order as a layout shape at its frequency; the
    waterfall has one line per snapshot, oldest first; axes name their SI units."""
    amps = [2e-3]
    first = snapshot(client, "first", taken_at="2026-01-01T00:00:00Z")
    second = snapshot(client, "second", taken_at="2026-06-01T00:00:00Z")
    for sid, scale in ((second, 2.0), (first, 1.0)):
        r = upload(client, sid, [("s.csv", sine_csv([scale * a for a in amps]))], speed_rpm=2850)
        assert r.status_code == 201
    rid = client.get(f"/api/snapshots/{first}/running").json()[0]["id"]
    fig = client.get(f"/api/running/{rid}/charts/spectrum").json()
    res = client.get(f"/api/running/{rid}").json()["result"]
    peaks = res["channels"][0]["peaks"]
    assert [s["x0"] for s in fig["layout"]["shapes"]] == [p["frequency_hz"] for p in peaks]
    # FD-3: motor 1× 47.5 Hz, spindle 1× and 4× at 2.105 × 2850 rpm
    spindle_hz = 2.105 * 2850 / 60
    expected = [47.5, spindle_hz, 4 * spindle_hz]
    assert [p["frequency_hz"] for p in peaks] == pytest.approx(expected, rel=1e-12)
    assert fig["layout"]["xaxis"]["title"]["text"] == "frequency, Hz"
    assert "mm/s" in fig["layout"]["yaxis"]["title"]["text"]
    assert client.get(f"/api/running/{rid}/charts/spectrum?channel=7+Z").status_code == 422
    wf = client.get("/api/machines/1/charts/waterfall?channel=1%2BX").json()
    assert [tr["name"][:10] for tr in wf["data"]] == ["2026-01-01", "2026-06-01"]
    assert max(wf["data"][1]["z"]) == pytest.approx(2 * max(wf["data"][0]["z"]), rel=1e-9)
    scene = wf["layout"]["scene"]
    assert scene["xaxis"]["title"]["text"] == "frequency, Hz"
    assert "mm/s" in scene["zaxis"]["title"]["text"]
    listing = client.get("/api/machines/1/running").json()
    assert [x["snapshot_id"] for x in listing] == [first, second]
    assert client.get("/api/machines/99/running").status_code == 404
    assert client.get("/api/machines/99/charts/waterfall").status_code == 404
    r = client.get("/api/machines/1/charts/waterfall?channel=1%2BQ")
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "channel"
    r = client.get("/api/machines/1/charts/waterfall?channel=9%2BZ")
    assert r.status_code == 422 and "not measured" in r.json()["detail"][0]["rule"]
