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
from app.dynamics.severity import SEVERITY_LIMITS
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
        return int(
            conn.execute(
                text(
                    "SELECT count(*) FROM measurements"
                    " WHERE kind = 'running' AND result IS NOT NULL"
                )
            ).scalar_one()
        )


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
    assert res["speed_source"] == "given" and res["speed_uncertainty_rpm"] is None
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
    assert res["speed_source"] == "estimated" and res["speed_message"] is None
    assert abs(res["speed_rpm"] - 2870.0) < 4 * res["speed_uncertainty_rpm"]
    assert res["speed_peak_to_floor"] >= 25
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
    # the orders' labels in the axis's convention, RMS: the peak amplitude / √2
    labels = [a["text"] for a in fig["layout"]["annotations"]]
    assert labels == [
        f"{p['order']:g}× {p['rotor']} {p['velocity_mm_s'] / math.sqrt(2):.2f} mm/s RMS"
        for p in peaks
    ]
    assert fig["layout"]["xaxis"]["title"]["text"] == "frequency, Hz"
    assert "mm/s" in fig["layout"]["yaxis"]["title"]["text"]
    # titled by the machine's and the snapshot's names, not the record's id
    assert fig["layout"]["title"]["text"].startswith("FD-3, first (2026-01-01)")
    assert client.get(f"/api/running/{rid}/charts/spectrum?channel=7+Z").status_code == 422
    wf = client.get("/api/machines/1/charts/waterfall?channel=1%2BX").json()
    assert [tr["name"][:10] for tr in wf["data"]] == ["2026-01-01", "2026-06-01"]
    assert max(wf["data"][1]["z"]) == pytest.approx(2 * max(wf["data"][0]["z"]), rel=1e-9)
    assert wf["layout"]["title"]["text"].startswith("FD-3")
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


PYUFF_DATA = Path(__file__).parents[1] / "data" / "pyuff"
MPSTD = "MPSTD#Set001_2024_10_08_10_27_07.uff"


def _parseval_band_rms(acc: np.ndarray, fs: float, lo: float, hi: float) -> float:
    """An independent reference, m/s: the record high-passed at 3 Hz (4th-order
    Butterworth, forward and back: gain 1 − 1e-4 at 10 Hz) so that its strong content
    below the band cannot leak, then Parseval on the whole record's plain FFT (every
    instant weighs alike), the acceleration's lines in [lo, hi] divided by 2πf."""
    import scipy.signal as sig

    a = sig.sosfiltfilt(sig.butter(4, 3.0, btype="high", fs=fs, output="sos"), acc)
    n = len(a)
    spec = np.fft.rfft(a)
    f = np.fft.rfftfreq(n, 1 / fs)
    sel = (f >= lo) & (f <= hi)
    return math.sqrt(float(np.sum(2 * np.abs(spec[sel]) ** 2 / n**2 / (2 * math.pi * f[sel]) ** 2)))


def test_real_mpstd_file_from_pyuff(client):
    """pyuff's MPSTD file (an analyser's binary UFF58b, 1+Z recorded twice): stored by the
    measurements upload, then analysed by /running with each record kept apart (1+Z#1,
    1+Z#2). No speed given and no machine line in it (an ambient record): the estimate
    does not stand (peak/floor 14 < 25), so severity only. Each band RMS lies between the
    independent reference over the band and over the band widened by the stated 2h
    (h = 0.25 Hz): a steep velocity spectrum at 10 Hz makes the edge matter by ~5 % here.
    Slack 1 %: Welch's segment averages against the reference's single FFT."""
    import pyuff

    content = (PYUFF_DATA / MPSTD).read_bytes()
    sid = snapshot(client)
    r = client.post(
        f"/api/snapshots/{sid}/measurements",
        files=[("files", (MPSTD, content, "application/octet-stream"))],
    )
    assert r.status_code == 201, r.text
    r = upload(client, sid, [(MPSTD, content)])
    assert r.status_code == 201, r.text
    res = r.json()["result"]
    assert [c["channel"] for c in res["channels"]] == ["1+Z#1", "2+Z", "3+Z", "1+Z#2"]
    assert res["speed_rpm"] is None and res["speed_source"] == "unknown"
    assert res["speed_message"].startswith("speed unknown: give speed_rpm")
    assert res["unbalance"] == [] and all(c["peaks"] == [] for c in res["channels"])
    assert res["rotor_speeds_rpm"] == {}
    uff = pyuff.UFF(str(PYUFF_DATA / MPSTD))
    for k, c in enumerate(res["channels"]):
        acc = np.asarray(uff.read_sets(k)["data"], float)
        lower = 1e3 * _parseval_band_rms(acc, 3200.0, 10.0, 1000.0)
        upper = 1e3 * _parseval_band_rms(acc, 3200.0, 9.5, 1000.5)
        assert 0.99 * lower <= c["velocity_rms_mm_s"] <= 1.01 * upper, c["channel"]
        assert c["zone"] == "A"  # 0.05–0.06 mm/s
    rid = r.json()["id"]
    fig = client.get(f"/api/running/{rid}/charts/spectrum").json()
    assert "speed unknown" in fig["layout"]["title"]["text"]
    listing = client.get("/api/machines/1/running").json()
    assert listing[-1]["speed_rpm"] is None
    # with the speed given: its source says so, and the orders and unbalance are there
    r = upload(client, sid, [(MPSTD, content)], speed_rpm=2850, reference="1+Z#2")
    assert r.status_code == 201, r.text
    res = r.json()["result"]
    assert res["speed_source"] == "given" and len(res["unbalance"]) == 2
    ref = next(c for c in res["channels"] if c["channel"] == "1+Z#2")
    assert all(p["phase_deg"] == pytest.approx(0.0, abs=1e-9) for p in ref["peaks"])
    r = upload(client, sid, [(MPSTD, content)], speed_rpm=2850, reference="1+Z")
    assert r.status_code == 422 and "1+Z has 2 records" in r.json()["detail"][0]["rule"]


@pytest.mark.parametrize("name", ["Sample_UFF58b_bin.uff", "Sample_UFF58_ascii.uff"])
def test_real_pressure_files_are_refused_by_dataset(client, name):
    """pyuff's sample microphone record (binary and ASCII): read, and refused as a running
    record with the file and dataset named; nothing stored."""
    sid = snapshot(client)
    r = upload(client, sid, [(name, (PYUFF_DATA / name).read_bytes())], speed_rpm=2850)
    assert r.status_code == 422, r.text
    paths = {d["path"] for d in r.json()["detail"]}
    assert paths == {f"files[{name}].dataset 1"}
    assert running_rows(client) == 0


def test_speed_unknown_then_given_then_tachometer(client, tmp_path):
    """FD-3 records at a true 2100 rpm (the nominal is 2850): with no speed the answer is
    'speed unknown' and no unbalance, never a confident 2936 rpm; a tachometer column
    (rpm) in the CSV sets the speed; a given speed wins over it."""
    fd3 = load_preset("fd3")
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    channels = [Channel(11, 1), Channel(11, 2), Channel(21, 1)]
    recs = running_records(fd3, pts, channels, 2100.0, fs=FS, duration_s=T, noise_rms=5e-3)
    sid = snapshot(client)
    r = upload(client, sid, [("slow.csv", time_csv(recs).encode())], points=POINTS)
    assert r.status_code == 201, r.text
    res = r.json()["result"]
    assert res["speed_rpm"] is None and res["unbalance"] == []
    assert "speed unknown: give speed_rpm" in res["speed_message"]
    tach = TimeRecord(Channel(99, 1), "speed", 1 / FS, np.full(len(recs[0].data), 2100.0))
    text = time_csv([*recs, tach]).encode()
    assert b"rpm(99+X)" in text
    r = upload(client, sid, [("tach.csv", text)], points=POINTS)
    assert r.status_code == 201, r.text
    res = r.json()["result"]
    assert res["speed_source"] == "tachometer" and res["speed_rpm"] == pytest.approx(2100.0)
    assert res["speed_uncertainty_rpm"] == pytest.approx(0.0, abs=1e-9)
    assert {u["rotor"]: round(u["ratio"], 2) for u in res["unbalance"]} == {
        "rotor": 1.0,
        "spindle": 1.0,
    }
    assert [c["channel"] for c in res["channels"]] == ["11+X", "11+Y", "21+X"]
    r = upload(client, sid, [("tach.csv", text)], points=POINTS, speed_rpm=2101)
    assert r.json()["result"]["speed_source"] == "given"
    # the same tachometer in a universal file: ordinate type 19 (rpm)
    path = tmp_path / "tach.uff"
    write_uff(path, time_datasets([*recs, tach]))
    r = upload(client, sid, [("tach.uff", path.read_bytes())], points=POINTS)
    assert r.status_code == 201, r.text
    res = r.json()["result"]
    assert res["speed_source"] == "tachometer" and res["speed_rpm"] == pytest.approx(2100.0)


def test_a_file_in_g_written_by_pyuff(client, tmp_path):
    """A record written by pyuff itself in g: read as 9.80665 m/s² per g, so its band RMS
    is that of the same record in SI (1e-4: pyuff writes single-precision ASCII with 6
    significant digits, %13.5e; the measured error is 2.6e-5)."""
    import pyuff

    w = 2 * math.pi * 47.5
    tt = np.arange(int(FS * T)) / FS
    acc_si = 0.02 * w * np.cos(w * tt)  # velocity 20 mm/s peak
    path = tmp_path / "g.uff"
    path.write_bytes(b"")
    d = pyuff.prepare_58(
        binary=0, func_type=1, rsp_node=1, rsp_dir=1, ref_node=0, ref_dir=0,
        data=acc_si / 9.80665, x=tt, abscissa_spacing=1, abscissa_spec_data_type=17,
        abscissa_axis_units_lab="s", ordinate_spec_data_type=12, ordinate_axis_units_lab="g",
        orddenom_spec_data_type=0, z_axis_spec_data_type=0,
    )  # fmt: skip
    pyuff.UFF(str(path)).write_sets([d], mode="add")
    sid = snapshot(client)
    r = upload(client, sid, [("g.uff", path.read_bytes())], speed_rpm=2850)
    assert r.status_code == 201, r.text
    v = r.json()["result"]["channels"][0]["velocity_rms_mm_s"]
    assert v == pytest.approx(20 / math.sqrt(2), rel=1e-4)


@pytest.mark.slow  # three running analyses: about 6 s on the loaded 2-core machine
def test_running_uploads_count_against_the_machine_quota(tmp_path):
    """A running upload stores its records and its file: with the machine quota at
    exactly two of them the second is taken, the third is a 507 naming
    MEASUREMENT_QUOTA_MACHINE and stores nothing."""
    from app.store.measurements import stored_bytes
    from tests.api_helpers import db_state
    from tests.conftest import make_client

    csv = sine_csv([1e-3])
    with make_client(tmp_path, analysis_workers=0) as c:
        sid = snapshot(c)
        assert upload(c, sid, [("a.csv", csv)], speed_rpm=2850).status_code == 201
        session = c.app.state.session_factory()
        with session.begin():
            one = stored_bytes(session, 1)
        session.close()
        settings = c.app.state.settings
        c.app.state.settings = settings.model_copy(update={"measurement_quota_machine": 2 * one})
        assert upload(c, sid, [("a.csv", csv)], speed_rpm=2850).status_code == 201
        before = db_state(c)
        r = upload(c, sid, [("a.csv", csv)], speed_rpm=2850)
        assert r.status_code == 507, r.text
        assert "the quota MEASUREMENT_QUOTA_MACHINE is" in r.json()["message"]
        assert db_state(c) == before and running_rows(c) == 2
