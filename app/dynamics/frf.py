"""Frequency response functions (receptance, mobility, accelerance) at one spin speed, from
the modal state-space form (:class:`~app.dynamics.spin.FrequencyModel`). SI units; speeds
in rpm."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .model import FloatArray, Machine
from .points import check_point, generalized_force, point_row
from .results import NATURAL_FREQUENCY, Result, about
from .spin import (
    POLE_GAP,
    UNDAMPED,
    FrequencyModel,
    SpinModel,
    check_finite,
    natural_frequencies,
    rotor_speeds,
    unit_vector,
)

FrfKind = Literal["receptance", "mobility", "accelerance"]


@dataclass(frozen=True)
class FrfOutput(Result):
    """|H| (in the result's unit) and arg H (°) at each of the result's frequencies (F,)."""

    label: str
    magnitude: list[float] = field(metadata=about("|H| at each frequency_hz, in unit"))
    phase_deg: list[float] = field(metadata=about("arg H, °"))


@dataclass(frozen=True)
class FrfResult(Result):
    """A frequency response function between an input and output points: unit m/N,
    m/(N·s) or m/(N·s²) by kind."""

    kind: FrfKind
    unit: str
    frequency_hz: list[float] = field(
        metadata=about(
            "sampled frequencies, Hz: log-spaced, refined around each resonance, never "
            "within 1e-9 (relative) of an undamped natural frequency"
        )
    )
    outputs: list[FrfOutput]
    natural_frequencies_hz: list[float] = field(
        metadata=about(
            f"{NATURAL_FREQUENCY}, Hz, of every oscillatory root in the band at this speed"
        )
    )
    unbounded_at_hz: list[float] = field(
        metadata=about(
            "undamped natural frequencies in the band (ζ = 0): the FRF is unbounded there, "
            "so they are not sampled"
        )
    )
    speed_rpm: float | None = field(metadata=about("drive speed, rpm; null: at rest"))


def _undamped_hz(fn: FloatArray, zeta: FloatArray) -> FloatArray:
    """The natural frequencies (Hz) of the undamped roots among (f_n, ζ)."""
    return np.asarray(fn[np.abs(zeta) <= UNDAMPED])


def frf_band(
    f_min: float,
    f_max: float,
    points: int,
    resonances: Sequence[tuple[float, float]],
) -> FloatArray:
    """Log-spaced frequencies (Hz), refined with 21 points across ±3 half-power bandwidths of
    each damped resonance (f_n, ζ) in the band, so that no peak is missed, and with points
    closing in on each undamped one geometrically (from 3 % to 10⁻⁸ of f_n away), never at
    it: a sample within POLE_GAP of an undamped natural frequency is dropped."""
    base = np.geomspace(f_min, f_max, points)
    extra = []
    undamped = []
    close = np.geomspace(3e-2, 1e-8, 14)
    for fn, zeta in resonances:
        if not f_min <= fn <= f_max:
            continue
        if abs(zeta) <= UNDAMPED:
            undamped.append(fn)
            extra.append(fn * np.concatenate([1 - close, 1 + close]))
        else:
            extra.append(fn * (1 + zeta * np.linspace(-3, 3, 21)))
    allf = np.concatenate([base, *extra]) if extra else base
    allf = np.unique(allf[(allf >= f_min) & (allf <= f_max)])
    for fn in undamped:
        allf = allf[np.abs(allf - fn) > POLE_GAP * fn]
    return allf


def frf(
    machine: Machine,
    inp: Mapping[str, Any],
    outputs: Sequence[Mapping[str, Any]],
    f_min: float,
    f_max: float,
    points: int,
    kind: FrfKind = "receptance",
    speed_rpm: float | None = None,
) -> FrfResult:
    """FRF from a unit force at ``inp`` (body, point, direction) to each output point and
    direction over [f_min, f_max] Hz; magnitude and phase (deg). Units: receptance m/N,
    mobility m/(N·s), accelerance m/(N·s²). Undamped natural frequencies in the band are
    listed in ``unbounded_at_hz`` and never sampled (the FRF is unbounded there)."""
    body, point, direction = check_point(machine, inp, "input", True)
    assert direction is not None
    rows = []
    labels = []
    for j, spec in enumerate(outputs):
        b, pt, d = check_point(machine, spec, f"outputs[{j}]", True)
        rows.append(point_row(machine, b, pt, d)[0])
        dd = unit_vector(d)  # type: ignore[arg-type]
        labels.append(
            spec.get("label")
            or f"{b} ({pt[0]:g}, {pt[1]:g}, {pt[2]:g}) m along ({dd[0]:g}, {dd[1]:g}, {dd[2]:g})"
        )
    speeds = rotor_speeds(machine, speed_rpm) if speed_rpm is not None and machine.rotors else None
    spin = SpinModel(machine)
    fm = FrequencyModel.build(machine, speeds, spin)
    fn, zeta, _ = natural_frequencies(machine, speeds, spin)
    f = frf_band(f_min, f_max, points, list(zip(fn.tolist(), zeta.tolist(), strict=True)))
    w = 2 * np.pi * f
    force = generalized_force(machine, body, point, unit_vector(direction)).real
    H = fm.receptance(w, force, np.array(rows))
    if kind == "mobility":
        H = H * (1j * w)[None, :]
    elif kind == "accelerance":
        H = H * (-(w**2))[None, :]
    check_finite(np.abs(H), "outputs.magnitude")
    unit = {"receptance": "m/N", "mobility": "m/(N·s)", "accelerance": "m/(N·s²)"}[kind]
    return FrfResult(
        kind=kind,
        unit=unit,
        frequency_hz=f.tolist(),
        outputs=[
            FrfOutput(lab, np.abs(h).tolist(), np.degrees(np.angle(h)).tolist())
            for lab, h in zip(labels, H, strict=True)
        ],
        natural_frequencies_hz=[x for x in fn.tolist() if f_min <= x <= f_max],
        unbounded_at_hz=[x for x in _undamped_hz(fn, zeta).tolist() if f_min <= x <= f_max],
        speed_rpm=speed_rpm,
    )
