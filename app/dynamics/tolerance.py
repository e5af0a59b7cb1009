"""Tolerance study: how likely the nominal speed lies in a resonance zone, and which
vibration severity zone it reaches, when element stiffnesses scatter within stated
tolerances. Frequencies in Hz, severity in mm/s RMS.

Each tolerance is a relative half-width t of a uniform factor on an element's stiffness,
θ ∈ [1 − t, 1 + t]; for a group, every element draws its own factor, or, ``correlated``,
the group draws one (rubber from one batch). The factors are a scrambled Halton sequence
(scipy.stats.qmc): quasi-random, stratified in every dimension, reproducible by ``seed``.
Each sample reuses the modal basis built once (:mod:`app.dynamics.scaled`): one SVD of the
stiffness factor (3E × m) for the undamped ω and one eigen-solve of the 2m modal state
matrix at the nominal speed for the damped roots, judged by the resonance zones' own band
(:func:`app.dynamics.zones.zone_edge`), and one solve per rotor for the unbalance severity.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .identify import default_groups
from .model import Issue, Machine, ModelError
from .progress import Progress, report
from .results import Result, about
from .scaled import ScaledModel, hz
from .severity import DEFAULT_STANDARD, SEVERITY_LIMITS, severity_zone
from .zones import zone_edge

#: Largest number of samples of one study.
MAX_SAMPLES = 100_000
#: A tolerance is a relative half-width below this (a factor must stay > 0).
MAX_TOLERANCE = 0.95


@dataclass(frozen=True)
class ModeSpread(Result):
    """Undamped natural frequency of mode ``number`` (the modal analysis's numbers) over
    the samples: its 5th, 50th and 95th percentiles, Hz."""

    number: int = field(metadata=about("mode number (the modal analysis's: rigid modes first)"))
    f_hz_p5: float = field(metadata=about("5th percentile of the undamped natural frequency, Hz"))
    f_hz_p50: float = field(metadata=about("median, Hz"))
    f_hz_p95: float = field(metadata=about("95th percentile, Hz"))


@dataclass(frozen=True)
class ToleranceResult(Result):
    """The study's answer: p_in_zone, the share of samples whose nominal speed lies in a
    resonance zone; p_zone, the share per severity zone A–D (worst point at nominal);
    p_error, a conservative 95 % sampling half-width of a probability (the binomial
    1.96·√(p(1−p)/n) at p = ½, which scrambled quasi-random sampling does not exceed in
    expectation); the modes' spreads; the tolerances applied per group or element."""

    samples: int
    seed: int | None
    correlated: bool
    tolerances: dict[str, float]
    criterion: str = field(metadata=about("the zone criterion: half-power band or ±margin"))
    standard: str
    nominal_rpm: float = field(metadata=about("the drive's nominal speed, rpm"))
    p_in_zone: float = field(
        metadata=about(
            "share of the samples whose nominal speed lies in a resonance zone (an order's "
            "excitation inside a damped root's band there)"
        )
    )
    p_zone: dict[str, float] = field(
        metadata=about(
            "share per severity zone A–D of the largest velocity RMS at the measurement "
            "points at nominal"
        )
    )
    p_error: float = field(
        metadata=about("conservative 95 % sampling half-width of a probability, 1.96·√(¼/n)")
    )
    modes: list[ModeSpread]
    verdict: str


def _draws(
    machine: Machine, tolerances: Mapping[str, float], correlated: bool
) -> tuple[list[list[int]], list[float]]:
    """The independent draws: for each, the elements (indices) it scales and its
    half-width. ModelError names an unknown key, a bad width or an element given twice."""
    groups = default_groups(machine)
    index = {e.name: i for i, e in enumerate(machine.elements)}
    issues: list[Issue] = []
    draws: list[list[int]] = []
    widths: list[float] = []
    owner: dict[int, str] = {}
    if not tolerances:
        raise ModelError.single("tolerances", "must name at least one group or element")
    for key, t in tolerances.items():
        path = f"tolerances.{key}"
        if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
            issues.append(Issue(path, "must be a number"))
            continue
        if not 0 < t <= MAX_TOLERANCE:
            issues.append(Issue(path, f"must be > 0 and ≤ {MAX_TOLERANCE} (relative half-width)"))
            continue
        if key in groups:
            members = [index[n] for n in groups[key]]
        elif key in index:
            members = [index[key]]
        else:
            known = ", ".join(sorted(groups))
            issues.append(Issue(path, f"unknown group or element (groups: {known})"))
            continue
        twice = [machine.elements[i].name for i in members if i in owner]
        if twice:
            issues.append(Issue(path, f"element {twice[0]} is also in {owner[members[0]]!r}"))
            continue
        owner.update({i: key for i in members})
        per = [members] if correlated or len(members) == 1 else [[i] for i in members]
        draws += per
        widths += [float(t)] * len(per)
    if issues:
        raise ModelError(issues)
    return draws, widths


def _percent(p: float) -> str:
    return f"{100 * p:.0f} %" if p >= 0.01 or p == 0 else f"{100 * p:.1f} %"


def _verdict(tolerances: Mapping[str, float], p_in: float, p_zone: Mapping[str, float]) -> str:
    what = ", ".join(f"{k} ±{100 * t:g} %" for k, t in tolerances.items())
    bad = p_zone["C"] + p_zone["D"]
    return (
        f"With {what}, the nominal speed is in a zone with probability {_percent(p_in)}; "
        f"the severity reaches zone C or D with probability {_percent(bad)}."
    )


def tolerance_study(
    machine: Machine,
    tolerances: Mapping[str, float],
    correlated: bool = False,
    samples: int = 1000,
    seed: int | None = None,
    margin_percent: float | None = None,
    standard: str = DEFAULT_STANDARD,
    progress: Progress | None = None,
) -> ToleranceResult:
    """The probabilities that the nominal speed lies in a resonance zone (the half-power
    band, or ±margin_percent as the zones take it) and of each severity zone, and the
    modes' 5/50/95 % frequencies, over ``samples`` quasi-random stiffness factors."""
    from scipy.stats import qmc

    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 2:
        raise ModelError.single("samples", "must be an integer ≥ 2")
    if samples > MAX_SAMPLES:
        raise ModelError.single("samples", f"must be ≤ {MAX_SAMPLES}")
    if margin_percent is not None and not 0 < margin_percent < 100:
        raise ModelError.single("margin_percent", "must be between 0 and 100")
    if standard not in SEVERITY_LIMITS:
        raise ModelError.single("standard", f"must be one of {', '.join(SEVERITY_LIMITS)}")
    if not machine.rotors:
        raise ModelError.single("rotors", "needs at least one rotor with speed_rpm")
    draws, widths = _draws(machine, tolerances, correlated)
    model = ScaledModel(machine)
    u = qmc.Halton(d=len(draws), scramble=True, seed=seed).random(samples)
    factors = 1.0 + (2.0 * u - 1.0) * np.asarray(widths)[None, :]
    margin = None if margin_percent is None else margin_percent / 100
    low, up = zone_edge(-1.0, margin), zone_edge(1.0, margin)
    fe = model.excitation_hz(model.nominal_rpm)
    inside = np.zeros(samples, bool)
    zone_of: list[str] = []
    freqs = np.zeros((samples, model.n_elastic))
    per_element = np.ones(len(machine.elements))
    for s in range(samples):
        if s % 50 == 0:
            report(progress, s / samples, f"sample {s + 1} of {samples}")
        for members, f in zip(draws, factors[s], strict=True):
            per_element[members] = f
        rows = model.rows(per_element)
        ev = model.evaluate(rows)
        freqs[s] = hz(ev.omega)
        lo, hi = low(ev.p), up(ev.p)
        inside[s] = bool(((fe[:, None] >= lo[None, :]) & (fe[:, None] <= hi[None, :])).any())
        zone_of.append(severity_zone(model.severity(rows), standard))
    p_zone = {z: zone_of.count(z) / samples for z in "ABCD"}
    p_in = float(inside.mean())
    q = np.percentile(freqs, [5, 50, 95], axis=0) if model.n_elastic else np.zeros((3, 0))
    modes = [
        ModeSpread(model.n_rigid + j + 1, float(q[0, j]), float(q[1, j]), float(q[2, j]))
        for j in range(model.n_elastic)
    ]
    report(progress, 1.0, "done")
    return ToleranceResult(
        samples=samples,
        seed=seed,
        correlated=correlated,
        tolerances={k: float(v) for k, v in tolerances.items()},
        criterion="half-power band ±ζ f_n" if margin_percent is None else f"±{margin_percent} %",
        standard=standard,
        nominal_rpm=model.nominal_rpm,
        p_in_zone=p_in,
        p_zone=p_zone,
        p_error=1.96 * math.sqrt(0.25 / samples),
        modes=modes,
        verdict=_verdict(tolerances, p_in, p_zone),
    )
