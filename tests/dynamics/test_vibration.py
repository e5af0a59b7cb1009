"""Running vibration: band RMS of sines (in and out of band), order peaks of a synthetic
signal with known amplitudes and phases, the running-speed estimate, and the unbalance
recovered from records simulated with a known unbalance."""

import math

import numpy as np
import pytest

from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, Channel, parse_points, triaxial
from app.dynamics.simulate import running_records
from app.dynamics.uff_io import TimeRecord
from app.dynamics.vibration import analyse_running, band_rms, g_grade, velocity_spectrum

FS, T = 2560.0, 8.0
t = np.arange(int(FS * T)) / FS


@pytest.mark.parametrize("f0", [50.0, 333.3, 900.0])
def test_band_rms_of_a_sine_in_band(f0):
    """RMS of A sin = A/√2. Tolerance 1e-4 relative: the Hann window's leakage beyond the
    10–1000 Hz edges is below that for a line ≥ 10 resolution lines inside."""
    a = 3e-3  # m/s
    f, p = velocity_spectrum(a * np.sin(2 * math.pi * f0 * t + 0.3), FS, "velocity")
    assert band_rms(f, p) == pytest.approx(a / math.sqrt(2), rel=1e-4)
    # the same velocity given as acceleration a ω cos(ωt): integrated in the frequency domain
    acc = a * 2 * math.pi * f0 * np.cos(2 * math.pi * f0 * t + 0.3)
    f, p = velocity_spectrum(acc, FS, "acceleration")
    assert band_rms(f, p) == pytest.approx(a / math.sqrt(2), rel=1e-4)


@pytest.mark.parametrize("f0", [4.0, 1100.0])
def test_band_rms_of_a_sine_out_of_band(f0):
    f, p = velocity_spectrum(np.sin(2 * math.pi * f0 * t), FS, "velocity")
    assert band_rms(f, p) < 1e-4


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
    assert res.speed_estimated and res.speed_rpm == pytest.approx(rpm, abs=0.05)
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
