"""Running vibration: band RMS of sines (in and out of band), order peaks of a synthetic
signal with known amplitudes and phases, the running-speed estimate, and the unbalance
recovered from records simulated with a known unbalance."""

import itertools
import math

import numpy as np
import pytest
import scipy.signal as sig

from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, Channel, parse_points, triaxial
from app.dynamics.simulate import running_records
from app.dynamics.uff_io import TimeRecord
from app.dynamics.vibration import (
    SPEED_PEAK_TO_FLOOR,
    analyse_running,
    band_rms,
    estimate_speed,
    g_grade,
    record_labels,
)

FS, T = 2560.0, 8.0
t = np.arange(int(FS * T)) / FS


H = 4.0 / T  # Hz: the band window's main-lobe half-width (4 lines of 1/T)


def _tone(f0: float, quantity: str) -> np.ndarray:
    """A tone of RMS 1 m/s velocity at f0, as velocity or as its acceleration."""
    w = 2 * math.pi * f0
    v = math.sqrt(2) * np.sin(w * t + 0.3)
    return v if quantity == "velocity" else math.sqrt(2) * w * np.cos(w * t + 0.3)


@pytest.mark.parametrize("quantity", ["velocity", "acceleration"])
@pytest.mark.parametrize("f0", [10.0, 10.05, 50.0, 333.3, 999.9, 1000.0])
def test_band_rms_of_a_tone_inside_or_at_an_edge(f0, quantity):
    """A tone of RMS 1 inside the band or exactly on an edge counts in full. Tolerance:
    velocity 1e-8 (the Blackman–Harris side lobes, −92 dB, are all that falls beyond the
    summed lines); acceleration 1/(T f0)² (the lines of the main lobe are divided by their
    own 2πf, not the tone's: a second-order error, 1.45e-4 at 10 Hz for T = 8 s)."""
    tol = 1e-8 if quantity == "velocity" else 1 / (T * f0) ** 2 + 1e-8
    assert band_rms(_tone(f0, quantity), FS, quantity) == pytest.approx(1.0, rel=tol, abs=0)


@pytest.mark.parametrize("quantity", ["velocity", "acceleration"])
@pytest.mark.parametrize("f0", [10 - 2 * H - 0.01, 4.0, 1000 + 2 * H + 0.01, 1100.0])
def test_band_rms_of_a_tone_just_outside(f0, quantity):
    """A tone more than 2h outside an edge (h = 4/T = 0.5 Hz) does not count: what is left
    is the window's side lobes, below 1e-4 of the tone's RMS (−80 dB in power)."""
    assert band_rms(_tone(f0, quantity), FS, quantity) < 1e-4


@pytest.mark.parametrize("f0", [10.0, 1000.0, 10 - 2 * 0.25 - 0.01, 1000 + 2 * 0.25 + 0.01])
def test_band_rms_of_a_long_record(f0):
    """40 s: Welch segments of 16 s (h = 4/16 = 0.25 Hz); a tone on an edge counts in full
    (1e-6: the segments' side lobes and the overlap's end effects), one more than 2h
    outside does not (1e-4)."""
    tt = np.arange(int(FS * 40)) / FS
    v = math.sqrt(2) * np.sin(2 * math.pi * f0 * tt + 0.3)
    inside = 10.0 <= f0 <= 1000.0
    got = band_rms(v, FS, "velocity")
    assert got == pytest.approx(1.0, rel=1e-6) if inside else got < 1e-4


def test_band_rms_transition_is_as_stated():
    """Between the edge and 2h outside it the count falls monotonically from all to none
    up to the side lobes' ripple (1e-4 of the RMS)."""
    f0s = [10 - H * x for x in np.linspace(0.0, 2.0, 21)]
    got = [band_rms(_tone(f, "velocity"), FS, "velocity") for f in f0s]
    assert all(a > b - 1e-4 for a, b in itertools.pairwise(got))
    assert 0.5 < got[10] < 0.95  # at h outside: part of it (0.87 for this record)
    assert got[0] == pytest.approx(1.0, abs=1e-8) and got[-1] < 1e-4


def test_g_grade():
    assert g_grade(6.29) == "G6.3" and g_grade(6.4) == "G16" and g_grade(0.1) == "G0.4"


def _records(signals, quantity="velocity"):
    return [TimeRecord(Channel(n, 1), quantity, 1 / FS, s) for n, s in signals]


def test_order_peaks_and_phases(fd3):
    """Velocity records built from the FD-3 rotor orders at 2850 rpm (motor 47.5 Hz, spindle
    2.105 × = 99.99 Hz and its 4× knives): amplitudes and phases come back from the exact
    least-squares fit to 1e-9 (noise-free, the orders' frequencies given)."""
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    f1, f2 = 2850 / 60, 2.105 * 2850 / 60
    lines = [(f1, 2e-3, 0.2), (f2, 5e-3, -1.0), (4 * f2, 1e-3, 0.7)]
    ref = sum(a * np.cos(2 * math.pi * f * t + ph) for f, a, ph in lines)
    shift = [0.5, -0.25, 1.5]  # the second channel leads the reference by these (rad)
    other = sum(
        0.4 * a * np.cos(2 * math.pi * f * t + ph + d)
        for (f, a, ph), d in zip(lines, shift, strict=True)
    )
    res = analyse_running(
        _records([(11, ref), (12, other)]), fd3, pts, speed_rpm=2850.0, reference=Channel(11, 1)
    )
    c_ref, c_other = res.channels
    assert [(p.rotor, p.order) for p in c_ref.peaks] == [
        ("rotor", 1.0),
        ("spindle", 1.0),
        ("spindle", 4.0),
    ]
    for p, (f, a, _), d in zip(c_other.peaks, lines, shift, strict=True):
        assert p.frequency_hz == pytest.approx(f, rel=1e-12)
        assert p.velocity_mm_s == pytest.approx(0.4e3 * a, rel=1e-9)
        assert p.phase_deg == pytest.approx(math.degrees(d), abs=1e-7)
    assert all(p.phase_deg == pytest.approx(0.0, abs=1e-9) for p in c_ref.peaks)
    # overall: the three lines' RMS √(Σ a²/2), zone by ISO 10816-1 class I
    v = 1e3 * math.sqrt(sum(a**2 / 2 for _, a, _ in lines))
    assert c_ref.velocity_rms_mm_s == pytest.approx(v, rel=1e-4)
    assert c_ref.zone == "C"  # 3.88 mm/s: between B/C 1.8 and C/D 4.5
    assert c_other.zone == "B"  # 1.55 mm/s: between A/B 0.71 and B/C 1.8


@pytest.mark.parametrize("rpm", [2790.0, 2850.0, 2905.5])
def test_running_speed_and_unbalance(fd3, rpm):
    """Records simulated with the spindle's unbalance tripled and 5 mm/s² noise: the
    estimated drive speed within 0.05 rpm (Cramér–Rao for an 8 s record at this SNR is
    ~1e-3 rpm), the unbalance ratios 3 and 1 within 1 %, and G = U Ω / m."""
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    u_spindle = 3 * fd3.rotors[1].unbalance_kg_m
    recs = running_records(
        fd3,
        pts,
        triaxial(pts),
        rpm,
        fs=FS,
        duration_s=T,
        noise_rms=5e-3,
        seed=3,
        unbalance_kg_m={"spindle": u_spindle},
    )
    res = analyse_running(recs, fd3, pts)
    assert res.speed.source == "estimated" and res.speed_rpm == pytest.approx(rpm, abs=0.05)
    # within 4 of its stated standard uncertainties (Cramér–Rao, floored at 1e-4 of 60/T)
    assert abs(res.speed_rpm - rpm) < 4 * res.speed.uncertainty_rpm
    assert res.speed.peak_to_floor > SPEED_PEAK_TO_FLOOR
    est = {u.rotor: u for u in res.unbalance}
    assert est["spindle"].ratio == pytest.approx(3.0, rel=0.01)
    assert est["rotor"].ratio == pytest.approx(1.0, rel=0.01)
    spindle_mass = fd3.bodies[fd3.body_index["spindle"]].mass
    omega = 2 * math.pi * 2.105 * rpm / 60
    assert est["spindle"].g_mm_s == pytest.approx(1e3 * u_spindle / spindle_mass * omega, rel=0.01)
    # the preset's U is G6.3 at the nominal 2850 rpm: G grows with speed past 6.3
    assert est["rotor"].grade == ("G6.3" if rpm <= 2850 else "G16")
    assert res.worst_zone == "D"  # the spindle nose, as the model's unbalance response says


def test_running_rejects_bad_input(fd3):
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    recs = _records([(11, np.zeros(64))], quantity="force")
    with pytest.raises(Exception, match="acceleration or velocity"):
        analyse_running(recs, fd3, pts)
    with pytest.raises(Exception, match="standard: must be one of"):
        analyse_running(_records([(11, np.zeros(64))]), fd3, pts, standard="iso1")


def _fd3_run(fd3, rpm, noise=5e-3, seed=3, duration=T):
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    recs = running_records(
        fd3, pts, triaxial(pts), rpm, fs=FS, duration_s=duration, noise_rms=noise, seed=seed
    )
    return pts, recs


@pytest.mark.parametrize("rpm", [2100.0, 3140.0])
def test_speed_outside_the_window_is_unknown_not_wrong(fd3, rpm):
    """True 2100 rpm with the nominal 2850 (window 2565–3135): the old rule answered 2936
    rpm. Now no line stands above the floor (peak/floor 1.4) → speed unknown, severity
    only. True 3140 rpm, just past the window: its line's skirt peaks on the window's edge
    → unknown too. Never a speed, no peaks, no unbalance."""
    pts, recs = _fd3_run(fd3, rpm)
    res = analyse_running(recs, fd3, pts)
    assert res.speed.rpm is None and res.speed.source == "unknown"
    assert res.speed.message.startswith("speed unknown: give speed_rpm")
    assert ("noise" if rpm == 2100 else "edge") in res.speed.message
    assert res.unbalance == () and all(c.peaks == () for c in res.channels)
    assert res.channels and all(c.velocity_rms_mm_s > 0 for c in res.channels)
    # given, the same records give the unbalance again (ratio 1: the preset's own)
    given = analyse_running(recs, fd3, pts, speed_rpm=rpm)
    assert given.speed.source == "given" and given.speed.uncertainty_rpm is None
    assert {u.rotor: round(u.ratio, 2) for u in given.unbalance} == {"rotor": 1.0, "spindle": 1.0}


def test_noise_floor_rule_yes_and_no(fd3):
    """One motor 1× line of amplitude A in unit white noise, 8 s at 2560 Hz, one channel;
    the floor rule stands at peak/floor 25. Measured with this seed: noise alone 6.7 and
    A = 0.05 6.3 (unknown); A = 0.5 464 (estimated, within 4 standard uncertainties of
    2850 rpm). For scale, a Hann periodogram puts A²N/(6 ln2) ≈ 1200 for A = 0.5 over one
    rotor's line (the spindle's noise-only line in the sum halves it)."""
    rng = np.random.default_rng(11)
    noise = rng.standard_normal(len(t))
    line = np.sin(2 * math.pi * 2850 / 60 * t)
    for amp, stands in ((0.0, False), (0.05, False), (0.5, True)):
        rec = _records([(11, amp * line + noise)])
        est = estimate_speed(rec, fd3, None)
        assert (est.rpm is not None) is stands, (amp, est)
        assert (est.peak_to_floor >= SPEED_PEAK_TO_FLOOR) is stands
        if stands:
            assert abs(est.rpm - 2850) < 4 * est.uncertainty_rpm


def test_tachometer_wins_over_estimate_and_given_over_both(fd3):
    """A tachometer record (rpm samples) at 2861 ± 0.5 rpm while the vibration runs at
    2850: the tachometer's mean wins (its standard deviation the uncertainty); a given
    speed wins over both."""
    pts, recs = _fd3_run(fd3, 2850.0)
    tach_rpm = 2861 + 0.5 * np.sin(2 * math.pi * 0.5 * t)
    tach = TimeRecord(Channel(99, 1), "speed", 1 / FS, tach_rpm)
    res = analyse_running([*recs, tach], fd3, pts)
    assert res.speed.source == "tachometer"
    assert res.speed.rpm == pytest.approx(2861.0, abs=1e-9)  # whole periods of the ripple
    assert res.speed.uncertainty_rpm == pytest.approx(0.5 / math.sqrt(2), rel=1e-9)
    assert len(res.channels) == len(recs)  # the tachometer is no vibration channel
    assert analyse_running(recs, fd3, pts).speed.source == "estimated"
    given = analyse_running([*recs, tach], fd3, pts, speed_rpm=2855.0)
    assert given.speed.source == "given" and given.speed.rpm == 2855.0


def test_repeated_channel_records_are_kept_apart(fd3):
    """Two records of 11+X: labelled 11+X#1 and 11+X#2, each its own severity; a phase
    reference must name one."""
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    a, b = 2e-3 * np.sin(2 * math.pi * 47.5 * t), 4e-3 * np.sin(2 * math.pi * 47.5 * t)
    recs = _records([(11, a), (12, a), (11, b)])
    assert record_labels(recs) == ["11+X#1", "12+X", "11+X#2"]
    res = analyse_running(recs, fd3, pts, speed_rpm=2850.0, reference="11+X#2")
    v = {c.label: c.velocity_rms_mm_s for c in res.channels}
    assert v["11+X#2"] == pytest.approx(2 * v["11+X#1"], rel=1e-9)
    assert v["11+X#1"] == pytest.approx(1e3 * 2e-3 / math.sqrt(2), rel=1e-8)
    with pytest.raises(Exception, match="11\\+X has 2 records: name one"):
        analyse_running(recs, fd3, pts, speed_rpm=2850.0, reference=Channel(11, 1))


def test_a_non_positive_tachometer_is_refused(fd3):
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    recs = _records([(11, np.sin(2 * math.pi * 47.5 * t))])
    tach = TimeRecord(Channel(99, 1), "speed", 1 / FS, np.zeros(len(t)))
    with pytest.raises(Exception, match="tachometer speed 0 rpm must be positive"):
        analyse_running([*recs, tach], fd3, pts)
    with pytest.raises(Exception, match="at least one acceleration or velocity record"):
        analyse_running([tach], fd3, pts, speed_rpm=2850.0)


def test_batched_analysis_equals_each_channel_alone(fd3):
    """All 27 FD-3 channels are analysed at once (one sine fit, one Welch per spectrum):
    every channel's band RMS, order amplitudes, phases and velocity PSD equal those of the
    channel analysed alone, and its PSD and sine fit equal a direct scipy Welch and a
    least-squares fit of that record, to 1e-12 (of the channel's largest order amplitude
    for the orders; rounding of the shared solves).
    Half the records are velocities, to mix the quantities in one batch."""
    pts, recs = _fd3_run(fd3, 2850.0)
    recs = [
        r if k % 2 else TimeRecord(r.channel, "velocity", r.dt, r.data) for k, r in enumerate(recs)
    ]
    ref = recs[4].channel
    res = analyse_running(recs, fd3, pts, speed_rpm=2850.0, nperseg=1280, reference=ref)
    alone_ref = analyse_running([recs[4]], fd3, pts, speed_rpm=2850.0, nperseg=1280)
    v_ref = [p.velocity_mm_s for p in alone_ref.channels[0].peaks]
    for k, rec in enumerate(recs):
        one = analyse_running([rec], fd3, pts, speed_rpm=2850.0, nperseg=1280)
        got, alone = res.channels[k], one.channels[0]
        assert got.velocity_rms_mm_s == pytest.approx(alone.velocity_rms_mm_s, rel=1e-12)
        peak = max(p.velocity_mm_s for p in alone.peaks)
        for p, q in zip(got.peaks, alone.peaks, strict=True):
            assert p.velocity_mm_s == pytest.approx(q.velocity_mm_s, rel=0, abs=1e-12 * peak)
        np.testing.assert_allclose(res.velocity_psd[k], one.velocity_psd[0], rtol=1e-12)
        f, p = sig.welch(rec.data, fs=FS, window="hann", nperseg=1280)
        if rec.quantity == "acceleration":
            p = np.where(f > 0, p / (2 * math.pi * np.where(f > 0, f, 1.0)) ** 2, 0.0)
        np.testing.assert_allclose(res.velocity_psd[k], p, rtol=1e-12, atol=0)
        freqs = [p.frequency_hz for p in got.peaks]
        cols = [np.ones_like(t)]
        for fk in freqs:
            cols += [np.cos(2 * math.pi * fk * t), np.sin(2 * math.pi * fk * t)]
        c = np.linalg.lstsq(np.column_stack(cols), rec.data, rcond=None)[0]
        x = np.abs(c[1::2] - 1j * c[2::2])
        if rec.quantity == "acceleration":
            x = x / (2 * math.pi * np.asarray(freqs))
        np.testing.assert_allclose(
            [p.velocity_mm_s for p in got.peaks], 1e3 * x, rtol=0, atol=1e-12 * peak
        )
    assert all(p.phase_deg == pytest.approx(0.0, abs=1e-9) for p in res.channels[4].peaks)
    assert [p.velocity_mm_s for p in res.channels[4].peaks] == pytest.approx(v_ref, rel=1e-12)
