"""Synthetic measurements from the model: impact tests and running records.

Impact test: a half-sine hammer pulse F(t) = A sin(πt/T), 0 ≤ t ≤ T, at a reference
channel; the responses are the exact solution of M q̈ + D q̇ + C q = b F(t) in the
diagonal modal state form of :class:`~app.dynamics.spin.FrequencyModel` (each
state z_k' = p_k z_k + c_k F(t) convolved with the pulse in closed form, free rigid modes
analytically), sampled at ``oversample`` × fs and brought to fs by a polyphase low-pass
(the analyser's anti-aliasing filter: the same filter on force and response leaves H1
unchanged). Seeded Gaussian noise is added to every channel.

Running records: the steady unbalance response of every rotor at its speed
(:func:`~app.dynamics.harmonic.harmonic`, a direct solve with the gyroscopic matrix),
summed over the rotors, plus noise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .harmonic import harmonic
from .measurement import Channel, MeasurementPoint, channel_rows, direction_vector, triaxial
from .model import FloatArray, Machine, ModelError
from .points import generalized_force
from .spin import FrequencyModel, rotor_speeds
from .uff_io import ComplexArray, FrfSet, Quantity, TimeRecord, h1

_DERIVATIVE = {"displacement": 0, "velocity": 1, "acceleration": 2}
_CHUNK = 1 << 15


def _point(points: Sequence[MeasurementPoint], node: int) -> MeasurementPoint:
    for p in points:
        if p.node == node:
            return p
    raise ModelError.single("reference.node", f"node {node} is not a measurement point")


def _pulse_states(p: ComplexArray, t: FloatArray, T: float) -> ComplexArray:
    """∫₀^min(t,T) e^{p(t−τ)} sin(πτ/T) dτ for every root p (rows) and time t (columns)."""
    a = math.pi / T
    s = np.minimum(t, T)[None, :]
    pp = p[:, None]
    # e^{p(t−s)} (−p sin(as) − a cos(as)) + a e^{pt}, all over p² + a²: bounded for Re p < 0
    num = np.exp(pp * (t[None, :] - s)) * (-pp * np.sin(a * s) - a * np.cos(a * s))
    num = num + a * np.exp(pp * t[None, :])
    return np.asarray(num / (pp**2 + a**2))


def pulse_response(
    machine: Machine,
    rows: FloatArray,
    force: FloatArray,
    t: FloatArray,
    pulse_s: float,
    amplitude_n: float,
    quantity: Quantity = "acceleration",
    speeds_rpm: Mapping[str, float] | None = None,
) -> FloatArray:
    """Exact response ``rows @ q⁽ᵈ⁾(t)`` (d = 0, 1, 2 for displacement, velocity,
    acceleration) to the half-sine pulse of amplitude ``amplitude_n`` (N) and duration
    ``pulse_s`` (s) applied along the generalised force ``force`` (n, per N) at t = 0,
    from rest: (k × len(t))."""
    if quantity == "force":
        raise ModelError.single("quantity", "a response is displacement, velocity or accel.")
    d = _DERIVATIVE[quantity]
    fm = FrequencyModel.build(machine, speeds_rpm)
    m = fm.Q.shape[1]
    c = fm.W_inv @ np.concatenate([np.zeros(m), fm.Q.T @ force])
    # conjugate roots give conjugate terms: keep Im p ≥ 0, twice for the complex ones
    tol = 1e-9 * np.maximum(np.abs(fm.p), 1.0)
    keep = fm.p.imag >= -tol
    weight = np.where(fm.p.imag > tol, 2.0, 1.0)[keep]
    p, W, c = fm.p[keep], fm.W[:, keep], weight * c[keep]
    J = _pulse_states(p, t, pulse_s)  # (roots × nt)
    F = amplitude_n * np.where(t <= pulse_s, np.sin(math.pi * np.minimum(t, pulse_s) / pulse_s), 0)
    RQ = rows @ fm.Q
    if d == 0:
        out = RQ @ (W[:m] @ (c[:, None] * J))
    elif d == 1:
        out = RQ @ (W[m:] @ (c[:, None] * J))
    else:
        # q̈ = W_v (p z + c F): the second term is the instantaneous Qᵀ b F(t)
        out = RQ @ (W[m:] @ ((p * c)[:, None] * J)) + (RQ @ (fm.Q.T @ force))[:, None] * (
            F / amplitude_n
        )
    y = amplitude_n * np.real(out)
    if fm.V_free.shape[1]:
        # free rigid modes: q_r'' = V Vᵀ b F(t) (displacement and velocity grow without bound)
        Rf = rows @ fm.V_free
        g = Rf @ (fm.V_free.T @ force)
        tau = np.clip(t, 0, None)
        if d == 2:
            y = y + g[:, None] * F[None, :]
        else:
            # velocity/displacement of a free mode: the pulse's integrals
            a = math.pi / pulse_s
            s = np.minimum(tau, pulse_s)
            v = (1 - np.cos(a * s)) / a
            if d == 1:
                y = y + amplitude_n * g[:, None] * v[None, :]
            else:
                x = (s - np.sin(a * s) / a) / a + v * (tau - s)
                y = y + amplitude_n * g[:, None] * x[None, :]
    return np.asarray(y)


@dataclass(frozen=True)
class ImpactSettings:
    """Acquisition of an impact test: sampling rate fs (Hz; 1/fs should be exact in UFF's
    13.5e header field, e.g. 1280, 2000, 2560), record length (s), hammer pulse duration
    (s) and amplitude (N), pre-trigger delay (s), averages (hits), noise (standard
    deviation as a fraction of each channel's peak), seed, oversampling of the exact
    response before the anti-aliasing filter."""

    fs: float = 1280.0
    duration_s: float = 16.0
    pulse_s: float = 0.003
    amplitude_n: float = 500.0
    pretrigger_s: float = 0.05
    averages: int = 4
    noise: float = 0.0
    seed: int = 0
    oversample: int = 16
    quantity: Quantity = "acceleration"


def impact_test(
    machine: Machine,
    points: Sequence[MeasurementPoint],
    references: Sequence[Channel],
    responses: Sequence[Channel],
    settings: ImpactSettings | None = None,
    speed_rpm: float | None = None,
) -> list[TimeRecord]:
    """Force and response records of an impact test: for each reference channel
    (hammer point, direction) ``settings.averages`` hits, each recorded from rest."""
    import scipy.signal as sig

    s = settings or ImpactSettings()
    if s.fs <= 0 or s.duration_s <= 0 or s.pulse_s <= 0 or s.averages < 1 or s.oversample < 1:
        raise ModelError.single("settings", "fs, duration, pulse, averages must be positive")
    n = round(s.fs * s.duration_s)
    fs_int = s.fs * s.oversample
    t = np.arange(n * s.oversample) / fs_int - s.pretrigger_s
    rows = channel_rows(machine, points, responses)
    speeds = rotor_speeds(machine, speed_rpm) if speed_rpm is not None and machine.rotors else None
    rng = np.random.default_rng(s.seed)
    out: list[TimeRecord] = []
    for ref in references:
        p = _point(points, ref.node)
        # the hammer pushes into the surface: force along the reference direction
        force = generalized_force(machine, p.body, p.point, direction_vector(ref.direction)).real
        tt = np.clip(t, 0, None)
        y = np.zeros((len(responses), len(t)))
        for lo in range(0, len(t), _CHUNK):  # bounded memory: (2m × chunk) complex states
            part = slice(lo, lo + _CHUNK)
            y[:, part] = pulse_response(
                machine, rows, force, tt[part], s.pulse_s, s.amplitude_n, s.quantity, speeds
            )
        y[:, t < 0] = 0.0
        f = s.amplitude_n * np.where(
            (t >= 0) & (t <= s.pulse_s), np.sin(math.pi * tt / s.pulse_s), 0.0
        )
        sig_all = np.vstack([f, y])
        if s.oversample > 1:
            sig_all = sig.resample_poly(sig_all, 1, s.oversample, axis=1)
        for a in range(1, s.averages + 1):
            noisy = sig_all.copy()
            if s.noise > 0:
                scale = s.noise * np.abs(sig_all).max(axis=1, keepdims=True)
                noisy = noisy + scale * rng.standard_normal(sig_all.shape)
            out.append(TimeRecord(ref, "force", 1 / s.fs, noisy[0], ref, a))
            for k, ch in enumerate(responses):
                out.append(TimeRecord(ch, s.quantity, 1 / s.fs, noisy[k + 1], ref, a))
    return out


def impact_test_frfs(
    machine: Machine,
    references: Sequence[Channel],
    settings: ImpactSettings | None = None,
    f_max_hz: float | None = None,
) -> FrfSet:
    """H1 FRFs of an impact test with a triaxial accelerometer at every one of the
    machine's measurement points, the hammer at ``references``; lines up to ``f_max_hz``
    (None: all, to fs/2)."""
    points = machine.measurement_points
    frfs = h1(impact_test(machine, points, references, triaxial(points), settings))
    return frfs if f_max_hz is None else frfs.up_to(f_max_hz)


# ------------------------------------------------------------------------ running records


def _rotation_plane(axis: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit e1, e2 spanning the plane normal to ``axis`` with e1 × e2 = axis/|axis|."""
    a = axis / np.linalg.norm(axis)
    e1, e2 = sla.null_space(a[None, :]).T
    if np.cross(e1, e2) @ a < 0:
        e2 = -e2
    return e1, e2


@dataclass(frozen=True, eq=False)
class RotorExcitation:
    """One rotor's unbalance response at the channels: frequency (Hz) and complex
    amplitudes (m) of displacement, x(t) = Re(X e^{iΩt}), per kg·m of unbalance scale."""

    body: str
    frequency_hz: float
    unbalance_kg_m: float
    displacement: ComplexArray


def unbalance_amplitudes(
    machine: Machine,
    points: Sequence[MeasurementPoint],
    channels: Sequence[Channel],
    drive_rpm: float,
    unbalance_kg_m: Mapping[str, float] | None = None,
) -> list[RotorExcitation]:
    """Steady displacement amplitudes at the channels from each rotor's unbalance (the
    definition's, or ``unbalance_kg_m`` {body: kg·m}) rotating at its speed with the drive
    at ``drive_rpm``; gyroscopic coupling included."""
    speeds = rotor_speeds(machine, drive_rpm)
    by_node = {p.node: p for p in points}
    channel_rows(machine, points, channels)  # validates nodes and directions
    outputs = [
        {
            "body": by_node[c.node].body,
            "point": list(by_node[c.node].point),
            "direction": direction_vector(c.direction).tolist(),
        }
        for c in channels
    ]
    out = []
    for r in machine.rotors:
        u = (unbalance_kg_m or {}).get(r.body, r.unbalance_kg_m)
        rpm = speeds[r.body]
        if rpm <= 0:
            continue
        w = 2 * math.pi * rpm / 60
        e1, e2 = _rotation_plane(r.axis)
        loads = [
            {"body": r.body, "point": r.unbalance_point.tolist(), "force": (u * w**2 * e).tolist()}
            for e in (e1, e2)
        ]
        loads[1]["phase_deg"] = -90.0  # U Ω² (e1 cos Ωt + e2 sin Ωt) = Re(U Ω² (e1 − i e2) e^{iΩt})
        res = harmonic(machine, rpm / 60, loads, outputs, speed_rpm=drive_rpm)
        X = np.array(
            [
                o.amplitude_m["along"] * np.exp(1j * math.radians(o.phase_deg["along"]))
                for o in res.outputs
            ]
        )
        out.append(RotorExcitation(r.body, rpm / 60, u, X))
    return out


def running_records(
    machine: Machine,
    points: Sequence[MeasurementPoint],
    channels: Sequence[Channel],
    drive_rpm: float,
    *,
    fs: float = 2560.0,
    duration_s: float = 8.0,
    noise_rms: float = 0.0,
    seed: int = 0,
    quantity: Quantity = "acceleration",
    unbalance_kg_m: Mapping[str, float] | None = None,
) -> list[TimeRecord]:
    """Records of the machine running with the drive at ``drive_rpm``: the sum of every
    rotor's unbalance response at the channels, plus Gaussian noise of RMS ``noise_rms``
    (SI units of ``quantity``)."""
    if quantity == "force":
        raise ModelError.single("quantity", "must be acceleration, velocity or displacement")
    t = np.arange(round(fs * duration_s)) / fs
    y = np.zeros((len(channels), len(t)))
    for ex in unbalance_amplitudes(machine, points, channels, drive_rpm, unbalance_kg_m):
        w = 2 * math.pi * ex.frequency_hz
        X = ex.displacement * (1j * w) ** _DERIVATIVE[quantity]
        y += np.real(X[:, None] * np.exp(1j * w * t)[None, :])
    rng = np.random.default_rng(seed)
    if noise_rms > 0:
        y = y + noise_rms * rng.standard_normal(y.shape)
    return [TimeRecord(c, quantity, 1 / fs, y[k]) for k, c in enumerate(channels)]
