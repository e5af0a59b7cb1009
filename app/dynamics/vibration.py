"""Running vibration: velocity spectrum, ISO 10816/20816 severity, rotor order peaks and the
unbalance they imply.

- Velocity spectrum: acceleration (or velocity) records to velocity by integration in the
  frequency domain, V(f) = A(f)/(i 2π f); a Welch PSD (Hann window) of it, m²/s²/Hz.
- Overall velocity: the RMS in the band 10–1000 Hz (ISO 10816-1 / 20816-1: the broadband
  r.m.s. of velocity over 10–1000 Hz for machines above 600 rpm), √(Σ PSD·Δf) over the
  lines in the band, in mm/s; its zone by :func:`~app.dynamics.operating.severity_zone`.
- Running speed: given, or the drive speed that maximises the summed 1× amplitudes of all
  rotors (each at ratio × drive) within ± ``search`` of the nominal.
- Order peaks: amplitudes and phases of every rotor order (1×, 2×, z× …) by a least-squares
  fit of sines at the exact order frequencies (no leakage between orders); phases relative
  to the same order at a reference channel when one is given.
- Unbalance: the measured 1× of a rotor against the model's response to its definition's
  unbalance at the same speed (complex least-squares ratio s over the channels, linear in
  U): U = |s| U₀ in kg·m, e = U/m and G = e Ω in mm/s (ISO 21940-11).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.optimize as opt
import scipy.signal as sig

from .measurement import Channel, MeasurementPoint
from .model import FloatArray, Issue, Machine, ModelError
from .severity import DEFAULT_STANDARD, SEVERITY_LIMITS, severity_zone
from .simulate import unbalance_amplitudes
from .spin import drive, rotor_speeds
from .uff_io import TimeRecord

#: ISO 21940-11 balance quality grades, mm/s.
G_GRADES = (0.4, 1.0, 2.5, 6.3, 16.0, 40.0, 100.0, 250.0, 630.0, 1600.0, 4000.0)
ISO_BAND_HZ = (10.0, 1000.0)


def velocity_spectrum(
    data: FloatArray, fs: float, quantity: str = "acceleration", nperseg: int | None = None
) -> tuple[FloatArray, FloatArray]:
    """(f Hz, PSD of velocity m²/s²/Hz) from an acceleration or velocity record."""
    if quantity not in ("acceleration", "velocity"):
        raise ModelError.single("quantity", "must be acceleration or velocity")
    n = len(data)
    seg = min(n, nperseg or n)
    f, p = sig.welch(data, fs=fs, window="hann", nperseg=seg, detrend="constant")
    if quantity == "acceleration":
        with np.errstate(divide="ignore"):
            p = np.where(f > 0, p / (2 * math.pi * np.where(f > 0, f, 1.0)) ** 2, 0.0)
    return np.asarray(f, float), np.asarray(p, float)


def band_rms(f: FloatArray, psd: FloatArray, band: tuple[float, float] = ISO_BAND_HZ) -> float:
    """√(Σ PSD Δf) over the lines with band[0] ≤ f ≤ band[1] (the PSD's units, rooted)."""
    df = float(f[1] - f[0])
    sel = (f >= band[0]) & (f <= band[1])
    return math.sqrt(float(np.sum(psd[sel])) * df)


def _fit_sines(
    data: FloatArray, fs: float, freqs: Sequence[float]
) -> np.ndarray[Any, np.dtype[np.complex128]]:
    """Complex amplitudes X_k with data ≈ c + Σ Re(X_k e^{i2πf_k t}) (least squares)."""
    t = np.arange(len(data)) / fs
    cols = [np.ones_like(t)]
    for fk in freqs:
        cols += [np.cos(2 * math.pi * fk * t), np.sin(2 * math.pi * fk * t)]
    coef = np.linalg.lstsq(np.column_stack(cols), data, rcond=None)[0]
    # a cos + b sin = Re((a − i b) e^{iωt})
    return np.asarray(coef[1::2] - 1j * coef[2::2])


def estimate_speed(
    records: Sequence[TimeRecord], machine: Machine, nominal_rpm: float | None, search: float = 0.1
) -> float:
    """Drive speed (rpm) whose rotors' 1× lines carry the most power, within ± ``search``
    (relative) of ``nominal_rpm`` (default: the drive's nominal speed): the peak of the
    summed zero-padded Hann spectra, refined by a bounded scalar search."""
    nominal = nominal_rpm or drive(machine).speed_rpm_nominal
    ratios = rotor_speeds(machine, 1.0)
    fs = 1 / records[0].dt
    X = np.array([r.data - r.data.mean() for r in records]) * np.hanning(len(records[0].data))
    t = np.arange(X.shape[1]) / fs

    def power(rpm: float) -> float:
        total = 0.0
        for ratio in ratios.values():
            e = np.exp(-2j * math.pi * ratio * rpm / 60 * t)
            total += float(np.sum(np.abs(X @ e) ** 2))
        return total

    # coarse: the zero-padded FFT power, summed over channels, at each rotor's 1× line
    pad = 8 * X.shape[1]
    P = np.sum(np.abs(np.fft.rfft(X, n=pad, axis=1)) ** 2, axis=0)
    fgrid = np.fft.rfftfreq(pad, 1 / fs)
    lo, hi = nominal * (1 - search), nominal * (1 + search)
    grid = np.arange(lo, hi, 60 * fs / pad / max(ratios.values()) / 2)
    coarse = sum(np.interp(r * grid / 60, fgrid, P) for r in ratios.values())
    k = int(np.argmax(coarse))
    a, b = grid[max(k - 2, 0)], grid[min(k + 2, len(grid) - 1)]
    res = opt.minimize_scalar(lambda r: -power(float(r)), bounds=(a, b), method="bounded")
    return float(res.x)


@dataclass(frozen=True)
class OrderPeak:
    """One order of one rotor at a channel: frequency (Hz), velocity amplitude (mm/s,
    peak) and phase (deg, relative to the reference channel's same order, or None)."""

    rotor: str
    order: float
    frequency_hz: float
    velocity_mm_s: float
    phase_deg: float | None


@dataclass(frozen=True)
class ChannelVibration:
    """Severity at one channel: band RMS velocity (mm/s), zone, and the order peaks."""

    channel: Channel
    velocity_rms_mm_s: float
    zone: str
    peaks: tuple[OrderPeak, ...]


@dataclass(frozen=True)
class UnbalanceEstimate:
    """A rotor's unbalance implied by its measured 1×: ratio to the model's response to
    the definition's unbalance, U (kg·m), eccentricity e = U/m (m), G = eΩ (mm/s) and the
    smallest ISO 21940-11 grade that holds it; fit: relative residual of the complex
    least-squares ratio over the channels; model_unbalance_kg_m: the definition's U₀;
    measured / model: the complex 1× velocity amplitudes (m/s) at each channel, measured
    and from U₀ (in the records' channel order)."""

    rotor: str
    frequency_hz: float
    ratio: float
    unbalance_kg_m: float
    eccentricity_m: float
    g_mm_s: float
    grade: str
    fit: float
    model_unbalance_kg_m: float = 0.0
    measured: tuple[complex, ...] = ()
    model: tuple[complex, ...] = ()


@dataclass(frozen=True)
class RunningAnalysis:
    speed_rpm: float
    speed_estimated: bool
    standard: str
    band_hz: tuple[float, float]
    channels: tuple[ChannelVibration, ...]
    unbalance: tuple[UnbalanceEstimate, ...]
    frequency_hz: FloatArray
    velocity_psd: FloatArray  # (channels × lines), m²/s²/Hz

    @property
    def worst_zone(self) -> str:
        return max((c.zone for c in self.channels), default="A")


def g_grade(g_mm_s: float) -> str:
    """The smallest ISO 21940-11 grade G with G ≥ g (e.g. 'G6.3')."""
    for g in G_GRADES:
        if g_mm_s <= g * (1 + 1e-9):
            return f"G{g:g}"
    return f"above G{G_GRADES[-1]:g}"


def analyse_running(
    records: Sequence[TimeRecord],
    machine: Machine,
    points: Sequence[MeasurementPoint],
    *,
    speed_rpm: float | None = None,
    standard: str = DEFAULT_STANDARD,
    band: tuple[float, float] = ISO_BAND_HZ,
    reference: Channel | None = None,
    nperseg: int | None = None,
) -> RunningAnalysis:
    """Severity, order peaks and unbalance estimate from running records (acceleration or
    velocity, one time base). ``speed_rpm`` is the drive's; None estimates it."""
    issues: list[Issue] = []
    if not records:
        issues.append(Issue("records", "needs at least one record"))
    elif any(r.quantity not in ("acceleration", "velocity") for r in records):
        issues.append(Issue("records", "running records are acceleration or velocity"))
    elif any(r.dt != records[0].dt or len(r.data) != len(records[0].data) for r in records):
        issues.append(Issue("records", "all records must share dt and length"))
    if standard not in SEVERITY_LIMITS:
        issues.append(Issue("standard", f"must be one of {', '.join(SEVERITY_LIMITS)}"))
    if not machine.rotors:
        issues.append(Issue("machine.rotors", "needs rotors for order analysis"))
    if issues:
        raise ModelError(issues)
    fs = 1 / records[0].dt
    if band[1] >= fs / 2:
        raise ModelError.single("band", f"upper edge must be below fs/2 = {fs / 2:g} Hz")
    estimated = speed_rpm is None
    rpm = estimate_speed(records, machine, None) if speed_rpm is None else float(speed_rpm)
    speeds = rotor_speeds(machine, rpm)
    orders = [(r.body, o, o * speeds[r.body] / 60) for r in machine.rotors for o in r.orders]
    freqs = [f for _, _, f in orders]
    amps = {}
    for r in records:
        X = _fit_sines(r.data, fs, freqs)
        w = 2 * math.pi * np.asarray(freqs)
        amps[r.channel] = X / (1j * w) if r.quantity == "acceleration" else X  # velocity
    ref = amps.get(reference) if reference is not None else None
    if reference is not None and ref is None:
        raise ModelError.single("reference", f"no record at {reference}")
    out = []
    psds = []
    f_axis = np.zeros(0)
    for r in records:
        f_axis, p = velocity_spectrum(r.data, fs, r.quantity, nperseg)
        psds.append(p)
        v = 1e3 * band_rms(f_axis, p, band)
        V = amps[r.channel]
        peaks = tuple(
            OrderPeak(
                body,
                o,
                fk,
                1e3 * float(abs(V[k])),
                None
                if ref is None
                else float(np.degrees(np.angle(V[k] * np.conj(ref[k]) / abs(ref[k]) ** 2))),
            )
            for k, (body, o, fk) in enumerate(orders)
        )
        out.append(ChannelVibration(r.channel, v, severity_zone(v, standard), peaks))
    # unbalance: measured 1× velocity against the model's at the same speed
    channels = [r.channel for r in records]
    first_order = {b: k for k, (b, o, _) in enumerate(orders) if o == 1.0}
    estimates = []
    for ex in unbalance_amplitudes(machine, points, channels, rpm):
        k1 = first_order.get(ex.body)
        if k1 is None or ex.unbalance_kg_m == 0:
            continue
        w1 = 2 * math.pi * ex.frequency_hz
        model_v = 1j * w1 * ex.displacement
        meas_v = np.array([amps[c][k1] for c in channels])
        s = complex(np.vdot(model_v, meas_v) / np.vdot(model_v, model_v))
        resid = float(np.linalg.norm(meas_v - s * model_v))
        fit = resid / max(float(np.linalg.norm(meas_v)), 1e-300)
        u = abs(s) * ex.unbalance_kg_m
        mass = machine.bodies[machine.body_index[ex.body]].mass
        e = u / mass
        g = e * w1 * 1e3
        estimates.append(
            UnbalanceEstimate(
                ex.body,
                ex.frequency_hz,
                abs(s),
                u,
                e,
                g,
                g_grade(g),
                fit,
                ex.unbalance_kg_m,
                tuple(complex(v) for v in meas_v),
                tuple(complex(v) for v in model_v),
            )
        )
    return RunningAnalysis(
        rpm,
        estimated,
        standard,
        band,
        tuple(out),
        tuple(estimates),
        f_axis,
        np.array(psds),
    )
