"""Running vibration: velocity spectrum, ISO 10816/20816 severity, rotor order peaks and the
unbalance they imply.

- Velocity spectrum (the one stored and drawn): acceleration (or velocity) records to
  velocity by integration in the frequency domain, V(f) = A(f)/(i 2π f); a Welch PSD
  (Hann window) of it, m²/s²/Hz.
- Overall velocity: the RMS in the band 10–1000 Hz (ISO 10816-1 / 20816-1: the broadband
  r.m.s. of velocity over 10–1000 Hz for machines above 600 rpm), as an ideal band with a
  stated edge (:func:`band_rms`: Blackman–Harris Welch segments of up to 16 s; a tone
  counts in full from edge to edge and not at all beyond 2h = 8/segment Hz outside), in
  mm/s; its zone by :func:`~app.dynamics.severity.severity_zone`.
- Running speed (:func:`running_speed`): given, else a tachometer record's (quantity
  ``speed``, rpm), else estimated as the drive speed that maximises the summed 1×
  power of all rotors (each at ratio × drive) within ± 10 % of the nominal, kept only when
  that peak stands SPEED_PEAK_TO_FLOOR times above the window's median and away from its
  edges; otherwise unknown (no order peaks and no unbalance then).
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
from typing import Any, Literal

import numpy as np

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
    data: FloatArray,
    fs: float,
    quantity: str | Sequence[str] = "acceleration",
    nperseg: int | None = None,
) -> tuple[FloatArray, FloatArray]:
    """(f Hz, PSD of velocity m²/s²/Hz) from acceleration or velocity records: ``data``
    (n,) or (records × n) samples, ``quantity`` one for all or one per record; the PSD has
    data's leading shape, one Welch (Hann) over the last axis for all records."""
    import scipy.signal as sig

    accel = _is_acceleration(quantity, data)
    n = data.shape[-1]
    seg = min(n, nperseg or n)
    f, p = sig.welch(data, fs=fs, window="hann", nperseg=seg, detrend="constant", axis=-1)
    if np.any(accel):
        with np.errstate(divide="ignore"):
            w2 = np.where(f > 0, (2 * math.pi * f) ** 2, np.inf)
        p = np.where(accel[..., None], p / w2, p)
    return np.asarray(f, float), np.asarray(p, float)


def _is_acceleration(quantity: str | Sequence[str], data: FloatArray) -> np.ndarray[Any, Any]:
    """Whether each record of ``data`` (n,) or (records × n) is an acceleration (else a
    velocity); a bad quantity is a ModelError."""
    names = [quantity] * (data.shape[0] if data.ndim > 1 else 1)
    if not isinstance(quantity, str):
        names = list(quantity)
    if any(q not in ("acceleration", "velocity") for q in names):
        raise ModelError.single("quantity", "must be acceleration or velocity")
    accel = np.array([q == "acceleration" for q in names])
    return accel if data.ndim > 1 else accel.reshape(())


#: ISO band RMS: Welch averages of 4-term Blackman–Harris segments of BAND_SEGMENT_S
#: (the whole record when shorter), 75 % overlap (every instant weighs alike); the
#: window's main lobe is ± BAND_LOBE_BINS lines (of 1/segment Hz), its side lobes −92 dB.
BAND_WINDOW = "blackmanharris"
BAND_LOBE_BINS = 4.0
BAND_SEGMENT_S = 16.0


def band_rms(
    data: FloatArray,
    fs: float,
    quantity: str = "velocity",
    band: tuple[float, float] = ISO_BAND_HZ,
) -> float:
    """RMS velocity (m/s) in ``band`` (Hz) of one acceleration (m/s²) or velocity (m/s)
    record (:func:`band_rms_rows` of a single row)."""
    return float(band_rms_rows(data[None, :], fs, [quantity], band)[0])


def band_rms_rows(
    data: FloatArray,
    fs: float,
    quantities: Sequence[str],
    band: tuple[float, float] = ISO_BAND_HZ,
) -> FloatArray:
    """RMS velocity (m/s) in ``band`` (Hz) of each record (rows of ``data``, records × n;
    ``quantities`` acceleration or velocity per row), as an ideal band with a stated edge:
    a Welch PSD (Blackman–Harris segments of T = min(16 s, the record), 75 % overlap; the
    acceleration's lines divided by (2πf)²) summed over the lines up to h = 4/T Hz (the
    window's main-lobe half-width) outside each edge. A tone at f counts in full for
    band[0] ≤ f ≤ band[1], not at all for f ≤ band[0] − 2h or f ≥ band[1] + 2h, and in
    part between (less the farther out). One Welch over the last axis for all rows."""
    import scipy.signal as sig

    accel = _is_acceleration(quantities, data)
    seg = min(data.shape[-1], round(BAND_SEGMENT_S * fs))
    f, p = sig.welch(
        data,
        fs=fs,
        window=BAND_WINDOW,
        nperseg=seg,
        noverlap=3 * seg // 4,
        detrend="constant",
        axis=-1,
    )
    h = BAND_LOBE_BINS * fs / seg
    sel = (f >= max(band[0] - h, fs / seg)) & (f <= band[1] + h)
    p = p[:, sel]
    p = np.where(accel[:, None], p / (2 * math.pi * f[sel]) ** 2, p)
    return np.asarray(np.sqrt(np.sum(p, axis=-1) * fs / seg), float)


def _fit_sines(
    data: FloatArray, fs: float, freqs: Sequence[float]
) -> np.ndarray[Any, np.dtype[np.complex128]]:
    """Complex amplitudes X_k with each record ≈ c + Σ Re(X_k e^{i2πf_k t}) (least squares):
    ``data`` records × n samples at ``fs`` Hz, the result records × len(freqs). The design
    matrix is the same for every record (one time base): one least-squares solve for all."""
    t = np.arange(data.shape[-1]) / fs
    phase = 2 * math.pi * np.outer(t, np.asarray(freqs, float))
    design = np.empty((t.size, 1 + 2 * phase.shape[1]))
    design[:, 0] = 1.0
    design[:, 1::2], design[:, 2::2] = np.cos(phase), np.sin(phase)
    coef = np.linalg.lstsq(design, data.T, rcond=None)[0].T
    # a cos + b sin = Re((a − i b) e^{iωt})
    return np.asarray(coef[:, 1::2] - 1j * coef[:, 2::2])


#: An estimated speed stands when its peak of summed 1× power is this many times the
#: median of that sum over the search window (the noise floor): 25 (14 dB) puts the chance
#: that white noise alone reaches it at ~1e-5 for one channel (max of ~300 independent
#: exponential lines over a median of ln 2 times their mean).
SPEED_PEAK_TO_FLOOR = 25.0
SPEED_UNKNOWN = "speed unknown: give speed_rpm"


#: where a running analysis's drive speed came from
SpeedSource = Literal["given", "tachometer", "estimated", "unknown"]


@dataclass(frozen=True)
class SpeedEstimate:
    """The drive speed an analysis used: rpm (None: unknown), where it came from
    (``given``, ``tachometer``, ``estimated`` or ``unknown``), its standard uncertainty
    (rpm; None for a given speed, taken as exact), the estimate's peak-to-floor ratio and,
    when unknown, why."""

    rpm: float | None
    source: SpeedSource
    uncertainty_rpm: float | None = None
    peak_to_floor: float | None = None
    message: str | None = None


def tachometer_speed(records: Sequence[TimeRecord]) -> SpeedEstimate | None:
    """The drive speed from the tachometer records (quantity ``speed``, rpm samples): the
    mean over their samples, its uncertainty their standard deviation (rpm); None when
    there is no such record. A non-positive mean is refused."""
    tach = [r.data for r in records if r.quantity == "speed"]
    if not tach:
        return None
    samples = np.concatenate(tach)
    rpm = float(np.mean(samples))
    if not rpm > 0:
        raise ModelError.single("records", f"tachometer speed {rpm:g} rpm must be positive")
    return SpeedEstimate(rpm, "tachometer", float(np.std(samples)))


def _speed_grid(
    X: FloatArray, fs: float, ratios: Sequence[float], lo: float, hi: float
) -> tuple[FloatArray, FloatArray]:
    """(drive rpm grid, summed zero-padded Hann power at every rotor's 1× line)."""
    pad = 8 * X.shape[1]
    P = np.sum(np.abs(np.fft.rfft(X, n=pad, axis=1)) ** 2, axis=0)
    fgrid = np.fft.rfftfreq(pad, 1 / fs)
    grid = np.arange(lo, hi, 60 * fs / pad / max(ratios) / 2)
    coarse = sum(np.interp(r * grid / 60, fgrid, P) for r in ratios)
    return grid, np.asarray(coarse, float)


def _crb_rpm(records: Sequence[TimeRecord], ratios: Sequence[float], rpm: float) -> float:
    """Cramér–Rao standard deviation (rpm) of the drive speed from the rotors' 1× lines,
    the noise being all that the 1× sines leave unexplained (conservative): per channel
    and rotor the line's SNR η = A²/(2σ²), var f = 12 fs² / ((2π)² N³ Σ r² η)."""
    fs, n = 1 / records[0].dt, len(records[0].data)
    data = np.array([rec.data for rec in records])
    freqs = [r * rpm / 60 for r in ratios]
    X = _fit_sines(data, fs, freqs)  # records × rotors
    waves = np.exp(2j * math.pi * np.outer(freqs, np.arange(n) / fs))
    resid = data - data.mean(axis=1, keepdims=True) - np.real(X @ waves)
    var = np.maximum(np.mean(resid**2, axis=1), 1e-300)
    r2 = np.asarray(ratios, float) ** 2
    info = float(np.sum(r2 * np.abs(X) ** 2 / (2 * var[:, None])))
    info *= (2 * math.pi) ** 2 * n**3 / (12 * fs**2)
    return 60 * math.sqrt(1 / info) if info > 0 else math.inf


def estimate_speed(
    records: Sequence[TimeRecord], machine: Machine, nominal_rpm: float | None, search: float = 0.1
) -> SpeedEstimate:
    """The drive speed (rpm) whose rotors' 1× lines carry the most power within ± ``search``
    (relative) of ``nominal_rpm`` (default: the drive's nominal): the peak of the summed
    zero-padded Hann spectra, refined by a bounded search. It stands only when the peak is
    SPEED_PEAK_TO_FLOOR times the window's median (its noise floor) and lies more than the
    Hann main-lobe half-width (2/T Hz at the 1× line) inside the window's ends; otherwise
    the speed is unknown (``rpm`` None, the rule that failed in ``message``)."""
    import scipy.optimize as opt

    nominal = nominal_rpm or drive(machine).speed_rpm_nominal
    ratios = list(rotor_speeds(machine, 1.0).values())
    fs = 1 / records[0].dt
    n = len(records[0].data)
    X = np.array([r.data - r.data.mean() for r in records]) * np.hanning(n)
    t = np.arange(n) / fs
    lo, hi = nominal * (1 - search), nominal * (1 + search)
    grid, coarse = _speed_grid(X, fs, ratios, lo, hi)
    k = int(np.argmax(coarse))
    floor = float(np.median(coarse))
    ratio = float(coarse[k]) / floor if floor > 0 else math.inf
    window = f"{lo:.0f}–{hi:.0f} rpm"
    if ratio < SPEED_PEAK_TO_FLOOR:
        why = f"no 1× line stands above the noise in {window}: peak/floor {ratio:.3g} < "
        return SpeedEstimate(
            None, "unknown", None, ratio, f"{SPEED_UNKNOWN} ({why}{SPEED_PEAK_TO_FLOOR:g})"
        )
    edge = 60 * 2 / (n / fs)  # the Hann main lobe's half-width at ratio 1, drive rpm
    if grid[k] - lo < edge or hi - grid[k] < edge:
        why = f"the strongest 1× line, {grid[k]:.1f} rpm, is at the edge of {window}"
        return SpeedEstimate(None, "unknown", None, ratio, f"{SPEED_UNKNOWN} ({why})")

    def power(rpm: float) -> float:
        total = 0.0
        for r in ratios:
            e = np.exp(-2j * math.pi * r * rpm / 60 * t)
            total += float(np.sum(np.abs(X @ e) ** 2))
        return total

    a, b = grid[max(k - 2, 0)], grid[min(k + 2, len(grid) - 1)]
    res = opt.minimize_scalar(
        lambda r: -power(float(r)), bounds=(a, b), method="bounded", options={"xatol": 1e-9}
    )
    rpm = float(res.x)
    vib = [r for r in records if r.quantity != "speed"]
    # the other rotors' lines leak into each 1× through the window and shift its peak: a
    # floor of 1e-4 of the resolution 60/T rpm (FD-3 records: 3e-6 of it, noise-free)
    floor_rpm = 1e-4 * 60 * fs / n
    return SpeedEstimate(rpm, "estimated", max(_crb_rpm(vib, ratios, rpm), floor_rpm), ratio)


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
    """Severity at one record of a channel: band RMS velocity (mm/s), zone, the order
    peaks (none when the speed is unknown) and its label (``1+Z``; ``1+Z#2`` for the
    second record of a channel recorded more than once)."""

    channel: Channel
    velocity_rms_mm_s: float
    zone: str
    peaks: tuple[OrderPeak, ...]
    label: str = ""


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
    """Severity per record, order peaks and unbalance at ``speed`` (none of the last two
    when the speed is unknown), the band (Hz) and the velocity PSD (m²/s²/Hz)."""

    speed: SpeedEstimate
    standard: str
    band_hz: tuple[float, float]
    channels: tuple[ChannelVibration, ...]
    unbalance: tuple[UnbalanceEstimate, ...]
    frequency_hz: FloatArray
    velocity_psd: FloatArray  # (channels × lines), m²/s²/Hz

    @property
    def speed_rpm(self) -> float | None:
        return self.speed.rpm

    @property
    def worst_zone(self) -> str:
        return max((c.zone for c in self.channels), default="A")


def record_labels(records: Sequence[TimeRecord]) -> list[str]:
    """Each record's label: its channel (``1+Z``), or ``1+Z#k`` for the k-th record (in
    file order) of a channel recorded more than once; records of one channel are kept
    apart, not averaged (an average of records taken at other times cancels their 1×)."""
    count: dict[Channel, int] = {}
    for r in records:
        count[r.channel] = count.get(r.channel, 0) + 1
    seen: dict[Channel, int] = {}
    out = []
    for r in records:
        seen[r.channel] = seen.get(r.channel, 0) + 1
        out.append(f"{r.channel}#{seen[r.channel]}" if count[r.channel] > 1 else str(r.channel))
    return out


def _reference_index(labels: Sequence[str], reference: Channel | str) -> int:
    """The record a phase reference names (``11+X``, or ``1+Z#2`` when repeated)."""
    text = str(reference)
    if text in labels:
        return labels.index(text)
    repeated = [lb for lb in labels if lb.startswith(f"{text}#")]
    if repeated:
        raise ModelError.single(
            "reference", f"{text} has {len(repeated)} records: name one ({', '.join(repeated)})"
        )
    raise ModelError.single("reference", f"no record at {text}")


def g_grade(g_mm_s: float) -> str:
    """The smallest ISO 21940-11 grade G with G ≥ g (e.g. 'G6.3')."""
    for g in G_GRADES:
        if g_mm_s <= g * (1 + 1e-9):
            return f"G{g:g}"
    return f"above G{G_GRADES[-1]:g}"


def _check(records: Sequence[TimeRecord], machine: Machine, standard: str) -> list[TimeRecord]:
    """The vibration records (tachometer records left out), or ModelError."""
    vib = [r for r in records if r.quantity != "speed"]
    issues: list[Issue] = []
    if not vib:
        issues.append(Issue("records", "needs at least one acceleration or velocity record"))
    elif any(r.quantity not in ("acceleration", "velocity") for r in vib):
        issues.append(Issue("records", "running records are acceleration or velocity"))
    elif any(r.dt != vib[0].dt or len(r.data) != len(vib[0].data) for r in vib):
        issues.append(Issue("records", "all records must share dt and length"))
    if standard not in SEVERITY_LIMITS:
        issues.append(Issue("standard", f"must be one of {', '.join(SEVERITY_LIMITS)}"))
    if not machine.rotors:
        issues.append(Issue("machine.rotors", "needs rotors for order analysis"))
    if issues:
        raise ModelError(issues)
    return vib


def running_speed(
    records: Sequence[TimeRecord], machine: Machine, speed_rpm: float | None
) -> SpeedEstimate:
    """The drive speed by rule: ``speed_rpm`` when given, else a tachometer record's, else
    the estimate from the 1× lines (which may be unknown)."""
    if speed_rpm is not None:
        return SpeedEstimate(float(speed_rpm), "given")
    tach = tachometer_speed(records)
    if tach is not None:
        return tach
    return estimate_speed([r for r in records if r.quantity != "speed"], machine, None)


def analyse_running(
    records: Sequence[TimeRecord],
    machine: Machine,
    points: Sequence[MeasurementPoint],
    *,
    speed_rpm: float | None = None,
    standard: str = DEFAULT_STANDARD,
    band: tuple[float, float] = ISO_BAND_HZ,
    reference: Channel | str | None = None,
    nperseg: int | None = None,
) -> RunningAnalysis:
    """Severity, order peaks and unbalance estimate from running records (acceleration or
    velocity, one time base; tachometer records give the speed). ``speed_rpm`` is the
    drive's (None: :func:`running_speed`); with the speed unknown, severity only."""
    vib = _check(records, machine, standard)
    fs = 1 / vib[0].dt
    if band[1] >= fs / 2:
        raise ModelError.single("band", f"upper edge must be below fs/2 = {fs / 2:g} Hz")
    labels = record_labels(vib)
    ref_k = None if reference is None else _reference_index(labels, reference)
    speed = running_speed(records, machine, speed_rpm)
    orders = _orders(machine, speed.rpm)
    amps = _order_velocities(vib, fs, [f for _, _, f in orders])
    ref = None if ref_k is None else amps[ref_k]
    data = np.array([r.data for r in vib])
    quantities = [r.quantity for r in vib]
    f_axis, psd = velocity_spectrum(data, fs, quantities, nperseg)
    rms = 1e3 * band_rms_rows(data, fs, quantities, band)
    out = [
        ChannelVibration(r.channel, float(v), severity_zone(float(v), standard), peaks, label)
        for r, v, label, peaks in zip(
            vib, rms, labels, (_order_peaks(orders, V, ref) for V in amps), strict=True
        )
    ]
    estimates = (
        _unbalance(machine, points, vib, amps, orders, speed.rpm) if speed.rpm is not None else []
    )
    return RunningAnalysis(speed, standard, band, tuple(out), tuple(estimates), f_axis, psd)


def _orders(machine: Machine, rpm: float | None) -> list[tuple[str, float, float]]:
    """(rotor, order, frequency in Hz) of every order each rotor lists, at the drive's
    ``rpm`` (none when the speed is unknown)."""
    if rpm is None:
        return []
    speeds = rotor_speeds(machine, rpm)
    return [(r.body, o, o * speeds[r.body] / 60) for r in machine.rotors for o in r.orders]


def _order_velocities(
    vib: Sequence[TimeRecord], fs: float, freqs: Sequence[float]
) -> np.ndarray[Any, np.dtype[np.complex128]]:
    """Each record's complex velocity amplitude (m/s) at each of ``freqs`` (Hz), records ×
    freqs, by one least-squares sine fit for all records (acceleration divided by jω)."""
    if not freqs:
        return np.zeros((len(vib), 0), complex)
    X = _fit_sines(np.array([r.data for r in vib]), fs, freqs)
    accel = np.array([r.quantity == "acceleration" for r in vib])
    w = 2 * math.pi * np.asarray(freqs)
    return np.asarray(np.where(accel[:, None], X / (1j * w), X))  # velocity


def _order_peaks(
    orders: Sequence[tuple[str, float, float]],
    V: np.ndarray[Any, Any],
    ref: np.ndarray[Any, Any] | None,
) -> tuple[OrderPeak, ...]:
    """One channel's peak per order: velocity amplitude (mm/s) and, with a reference
    channel's amplitudes ``ref``, the phase against it (degrees)."""
    return tuple(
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


def _unbalance(
    machine: Machine,
    points: Sequence[MeasurementPoint],
    records: Sequence[TimeRecord],
    amps: np.ndarray[Any, np.dtype[np.complex128]],
    orders: Sequence[tuple[str, float, float]],
    rpm: float,
) -> list[UnbalanceEstimate]:
    """Each rotor's unbalance: its measured 1× velocity (m/s) at the records against the
    model's response to the definition's unbalance at the same speed."""
    channels = [r.channel for r in records]
    first_order = {b: k for k, (b, o, _) in enumerate(orders) if o == 1.0}
    estimates = []
    for ex in unbalance_amplitudes(machine, points, channels, rpm):
        k1 = first_order.get(ex.body)
        if k1 is None or ex.unbalance_kg_m == 0:
            continue
        w1 = 2 * math.pi * ex.frequency_hz
        model_v = 1j * w1 * ex.displacement
        meas_v = amps[:, k1]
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
    return estimates
