"""Unbalance response over the drive's speed range: displacement and velocity RMS at
measurement points, and the severity zone at the nominal speed. SI units, velocity RMS in
mm/s; speeds in rpm."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .assembly import assemble
from .model import FloatArray, Machine, ModelError
from .points import check_point, default_points, generalized_force, point_row
from .progress import Progress, report
from .results import Result, about
from .severity import DEFAULT_STANDARD, SEVERITY_LIMITS, SeverityZone, severity_zone
from .spin import (
    ComplexArray,
    SpinModel,
    check_bounded,
    check_finite,
    drive,
    gyroscopic_matrix,
    rotor_speeds,
    speed_grid,
    spin_plane,
    unit_vector,
)
from .verdicts import Context, severity

#: how the velocity RMS of several rotors is summed (each rotor's harmonic its own frequency)
RMS_TEXT = (
    "velocity RMS, mm/s, per axis: each rotor's harmonic contributes its peak velocity/√2 "
    "(ω|u|/√2), and the rotors' harmonics (different frequencies) are summed in power: "
    "√(Σ_rotors (ω|u|)²/2)"
)


@dataclass(frozen=True)
class UnbalancePoint(Result):
    """At one measurement point (body frame, m), per drive speed (S,): displacement peak
    (m) and velocity RMS (mm/s) by axis 'x', 'y', 'z', the largest axis's RMS, and at
    exactly the nominal speed that RMS (None: unbounded there) and its severity zone."""

    label: str
    body: str
    point: list[float] = field(metadata=about("body frame, m"))
    displacement_peak_m: dict[str, list[float]] = field(
        metadata=about("peak displacement per axis x, y, z, m: the rotors' amplitudes summed")
    )
    velocity_rms_mm_s: dict[str, list[float]] = field(metadata=about(RMS_TEXT))
    velocity_rms_max_mm_s: list[float] = field(
        metadata=about(
            "the largest of the three axes' velocity RMS at each speed, mm/s: the "
            "severity zone is judged by the largest axis"
        )
    )
    nominal_velocity_rms_mm_s: float | None = field(
        metadata=about(
            "velocity_rms_max_mm_s at exactly the nominal speed, mm/s; null only when "
            "nominal_unbounded (an undamped resonance at the nominal speed)"
        )
    )
    nominal_zone: SeverityZone = field(
        metadata=about(
            "severity zone of the largest axis at exactly the nominal speed (D when unbounded)"
        )
    )


@dataclass(frozen=True)
class UnbalanceResult(Result):
    """Unbalance response over the drive's speed range and severity at nominal speed."""

    speed_rpm: list[float] = field(
        metadata=about(
            "drive speeds, rpm: equally spaced over its range with the nominal speed "
            "exactly among them; speeds in unbounded_speeds_rpm left out"
        )
    )
    nominal_rpm: float = field(metadata=about("the drive's nominal speed, rpm"))
    nominal_rotor_rpm: dict[str, float] = field(
        metadata=about("every rotor's own speed, rpm, with the drive at its nominal speed")
    )
    nominal_unbounded: bool = field(
        metadata=about(
            "an unbalance excites an undamped mode at its natural frequency at the nominal "
            "speed: the response there is unbounded"
        )
    )
    unbounded_speeds_rpm: list[float] = field(
        metadata=about("drive speeds where the response is unbounded (undamped resonance), rpm")
    )
    points: list[UnbalancePoint]
    standard: str
    zone_limits_mm_s: dict[str, float] = field(
        metadata=about("zone boundaries A/B, B/C, C/D of velocity RMS, mm/s")
    )
    #: made by :mod:`.verdicts`
    verdict: str = field(
        default="", metadata=about("the severity at the nominal speed, in plain words")
    )
    action: str = field(default="", metadata=about("what to do about it, in plain words"))


@dataclass(frozen=True, eq=False)
class UnbalanceHarmonic:
    """One rotor's unbalance at one drive speed: omega (rad/s), the rotating force's
    complex amplitude force (3,) N in reference axes (U ω² (e1 − i e2), the real part of
    force·e^{iωt} is the force), and the response q (n,) m and rad, C q − ω² M q + iω D q =
    generalised force."""

    body: str
    omega: float
    force: ComplexArray
    q: ComplexArray


def unbalance_harmonics(
    machine: Machine, B: FloatArray, K: FloatArray, M: FloatArray, rpm: float
) -> list[UnbalanceHarmonic]:
    """Each unbalanced rotor's harmonic with the drive at ``rpm``: its unbalance force
    U ω² rotating in its plane at its own speed ω, and the steady response to it."""
    sp = rotor_speeds(machine, rpm)
    D = B + gyroscopic_matrix(machine, sp)
    out = []
    for r in machine.rotors:
        if r.unbalance_kg_m == 0 or sp[r.body] == 0:
            continue
        w = 2 * math.pi * sp[r.body] / 60
        e1, e2 = spin_plane(unit_vector(r.axis))
        fvec = r.unbalance_kg_m * w**2 * (e1 - 1j * e2)
        f = generalized_force(machine, r.body, r.unbalance_point, fvec)
        q = np.linalg.solve(K - w**2 * M + 1j * w * D, f)
        out.append(UnbalanceHarmonic(r.body, w, np.asarray(fvec, complex), np.asarray(q, complex)))
    return out


def unbalance_at(
    machine: Machine, B: FloatArray, K: FloatArray, M: FloatArray, rows: FloatArray, rpm: float
) -> tuple[FloatArray, FloatArray]:
    """Displacement peak (m, summed over the rotors' frequencies) and mean-square velocity
    (m²/s², summed over the rotors) at the rows (x, y, z of each point) with the drive at
    ``rpm``."""
    disp = np.zeros(rows.shape[0])
    vel2 = np.zeros(rows.shape[0])
    for h in unbalance_harmonics(machine, B, K, M, rpm):
        u = rows @ h.q
        disp += np.abs(u)
        vel2 += (h.omega * np.abs(u)) ** 2 / 2  # the RMS² of a harmonic of peak w|u|
    return disp, vel2


def bounded_speeds(
    machine: Machine, speeds: int, progress: Progress | None = None
) -> tuple[list[float], list[float]]:
    """The drive speeds (rpm) of the sweep (:func:`speed_grid`) where every unbalance
    response is bounded, and those where an unbalance hits an undamped mode at its natural
    frequency. ``progress`` is told each speed."""
    spin = SpinModel(machine)
    kept, unbounded = [], []
    sweep = speed_grid(machine, speeds).tolist()
    for i, rpm in enumerate(sweep, start=1):
        report(progress, (i - 1) / len(sweep), f"speed {i} of {len(sweep)} ({rpm:.0f} rpm)")
        sp = rotor_speeds(machine, rpm)
        omegas = [
            2 * math.pi * sp[r.body] / 60
            for r in machine.rotors
            if r.unbalance_kg_m != 0 and sp[r.body] != 0
        ]
        if check_bounded(machine, spin, rpm, omegas) is not None:
            unbounded.append(rpm)
        else:
            kept.append(rpm)
    return kept, unbounded


def unbalance_response(
    machine: Machine,
    points: Sequence[Mapping[str, Any]] | None = None,
    speeds: int = 200,
    standard: str = DEFAULT_STANDARD,
    progress: Progress | None = None,
    context: Context = "service",
) -> UnbalanceResult:
    """Displacement peak (m, sum over the rotors' frequencies) and velocity RMS (mm/s) in
    x, y, z at measurement points over the drive's speed range (its nominal speed one of
    the speeds), from every rotor's unbalance (a rotating force U Ω² in its plane), with
    the severity zone at exactly the nominal speed, judged by the largest axis.

    Velocity RMS per axis: each rotor's harmonic contributes (peak velocity)/√2, summed in
    power over the rotors (their frequencies differ). Drive speeds where an unbalance
    excites an undamped mode at its natural frequency (the response is unbounded) are
    left out of ``speed_rpm`` and listed in ``unbounded_speeds_rpm``. ``progress`` is told
    each speed."""
    if standard not in SEVERITY_LIMITS:
        raise ModelError.single("standard", f"must be one of {', '.join(SEVERITY_LIMITS)}")
    pts = list(points) if points else default_points(machine)
    checked = [check_point(machine, p, f"points[{j}]", False) for j, p in enumerate(pts)]
    rows = np.vstack([point_row(machine, b, pt) for b, pt, _ in checked])  # (3P × n)
    mats = assemble(machine, sparse=False)
    nominal = drive(machine).speed_rpm_nominal
    kept, unbounded = bounded_speeds(machine, speeds, progress)
    disp_rows, vel_rows = [], []
    for rpm in kept:
        d, v2 = unbalance_at(machine, mats.B, mats.C, mats.M, rows, rpm)
        disp_rows.append(d)
        vel_rows.append(v2)
    grid = np.array(kept)
    disp = np.array(disp_rows).reshape(len(kept), rows.shape[0])
    vrms = np.sqrt(np.array(vel_rows).reshape(len(kept), rows.shape[0])) * 1e3
    check_finite(disp, "points.displacement_peak_m")
    at_nominal = np.flatnonzero(grid == nominal)
    out = []
    for j, (b, pt, _) in enumerate(checked):
        sl = slice(3 * j, 3 * j + 3)
        worst = vrms[:, sl].max(axis=1)
        v_nom = float(worst[at_nominal[0]]) if at_nominal.size else None
        out.append(
            UnbalancePoint(
                label=pts[j].get("label") or f"{b} {pt.tolist()}",
                body=b,
                point=pt.tolist(),
                displacement_peak_m={d: disp[:, 3 * j + k].tolist() for k, d in enumerate("xyz")},
                velocity_rms_mm_s={d: vrms[:, 3 * j + k].tolist() for k, d in enumerate("xyz")},
                velocity_rms_max_mm_s=worst.tolist(),
                nominal_velocity_rms_mm_s=v_nom,
                # unbounded at nominal: beyond every limit
                nominal_zone="D" if v_nom is None else severity_zone(v_nom, standard),
            )
        )
    a, b_, c = SEVERITY_LIMITS[standard]
    result = UnbalanceResult(
        speed_rpm=grid.tolist(),
        nominal_rpm=nominal,
        nominal_rotor_rpm=rotor_speeds(machine, nominal),
        nominal_unbounded=not at_nominal.size,
        unbounded_speeds_rpm=unbounded,
        points=out,
        standard=standard,
        zone_limits_mm_s={"A/B": a, "B/C": b_, "C/D": c},
    )
    words = severity(result.to_dict(), drive(machine).body, context)
    return replace(result, verdict=words["verdict"], action=words["action"])
