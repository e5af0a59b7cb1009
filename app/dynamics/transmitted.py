"""Forces into the floor from the rotors' unbalance, over the drive's speed range. SI units
(N, N·m), speeds in rpm; the speeds and their conventions are the unbalance response's
(:mod:`app.dynamics.unbalance`).

A floor element (body_b = None) with relative displacement δ = G_e q passes the force
(k + iω b) ⊙ δ into the floor at each rotor's frequency ω (a bushing also the moment
(k_r + iω b_r) ⊙ θ). Per axis each harmonic has a peak amplitude |F|; the rotors' harmonics
(different frequencies) are summed in power: amplitude = √(Σ_rotors |F|²).
Transmissibility = √(Σ_rotors Σ_axes |F_floor|²) / √(Σ_rotors Σ_axes |F_unbalance|²).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .assembly import ElementOperator, SystemMatrices, assemble
from .model import FloatArray, Machine
from .progress import Progress
from .results import Result, about
from .spin import ComplexArray, check_finite, drive
from .unbalance import UnbalanceHarmonic, bounded_speeds, unbalance_harmonics

AXES = ("x", "y", "z")
#: how the documents' force and moment fields are keyed
AXES_NOTE = "by axis 'x', 'y', 'z' of the reference frame"
#: how the documents' force fields sum the rotors' harmonics
PEAK = (
    "peak amplitude of each rotor's harmonic (the unbalance response's convention), the "
    "rotors' harmonics (different frequencies) summed in power: √(Σ |F|²)"
)


@dataclass(frozen=True)
class TransmittedElement(Result):
    """A floor element's force into the floor and moment (a bushing's), per drive speed
    (S,): peak amplitude by axis 'x', 'y', 'z' (N, N·m), rotors summed in power."""

    name: str = field(metadata=about("a floor element (body_b null)"))
    body: str = field(metadata=about("the body it holds"))
    force_n: dict[str, list[float]] = field(
        metadata=about(f"force into the floor at each speed, N, {AXES_NOTE}: {PEAK}")
    )
    moment_nm: dict[str, list[float]] = field(
        metadata=about(
            f"moment into the floor (rotational stiffness and damping), N·m, {AXES_NOTE}"
        )
    )


@dataclass(frozen=True)
class TransmittedResult(Result):
    """Forces into the floor at drive speeds speed_rpm (S,), rpm (the unbalance response's
    speeds: undamped resonances left out, listed in unbounded_speeds_rpm).

    floor_total_n: the sum of the floor elements' forces, peak amplitude by axis (N, rotors
    summed in power). unbalance_force_n: the unbalance forces U ω² likewise (N).
    transmissibility: the floor total over the unbalance force, each the root-sum-square
    over axes and rotors. nominal_*: the same at exactly the nominal speed (None when
    unbounded there)."""

    speed_rpm: list[float] = field(
        metadata=about(
            "drive speeds, rpm: the unbalance response's (equally spaced, the nominal speed "
            "among them, undamped resonances left out)"
        )
    )
    nominal_rpm: float = field(metadata=about("the drive's nominal speed, rpm"))
    unbounded_speeds_rpm: list[float] = field(
        metadata=about("drive speeds where the response is unbounded (undamped resonance), rpm")
    )
    elements: list[TransmittedElement]
    floor_total_n: dict[str, list[float]] = field(
        metadata=about(f"the sum of the floor elements' forces, N, {AXES_NOTE}: {PEAK}")
    )
    unbalance_force_n: dict[str, list[float]] = field(
        metadata=about(f"the unbalance forces U ω², N, {AXES_NOTE}: {PEAK}")
    )
    transmissibility: list[float] = field(
        metadata=about(
            "floor total over unbalance force, each the root-sum-square over axes and "
            "rotors (1: the isolators pass the whole unbalance force on)"
        )
    )
    nominal_floor_total_n: float | None = field(
        metadata=about(
            "root-sum-square of floor_total_n at exactly the nominal speed, N; null when "
            "unbounded there"
        )
    )
    nominal_transmissibility: float | None = field(
        metadata=about("transmissibility at exactly the nominal speed; null when unbounded there")
    )


@dataclass(frozen=True, eq=False)
class FloorHarmonic:
    """One harmonic's complex floor forces: per floor element force (E_f, 3) N and moment
    (E_f, 3) N·m, and the unbalance force (3,) N."""

    omega: float
    force: ComplexArray
    moment: ComplexArray
    unbalance: ComplexArray


def floor_harmonics(
    machine: Machine, op: ElementOperator, harmonics: list[UnbalanceHarmonic]
) -> list[FloorHarmonic]:
    """The floor elements' complex forces and moments of each unbalance harmonic (``op``:
    the machine's element operator)."""
    floor = [i for i, e in enumerate(machine.elements) if e.body_b is None]
    out = []
    for h in harmonics:
        d = op.g_dense @ h.q
        z = op.k + 1j * h.omega * op.b  # complex stiffness of each row
        force = np.zeros((len(floor), 3), complex)
        moment = np.zeros((len(floor), 3), complex)
        for j, i in enumerate(floor):
            t = slice(3 * i, 3 * i + 3)
            force[j] = z[t] * d[t]
            rot = op.rotation_rows(i)
            if rot.size:
                moment[j] = z[rot] * d[rot]
        out.append(FloorHarmonic(h.omega, force, moment, h.force))
    return out


def _power(values: list[ComplexArray], shape: tuple[int, ...]) -> FloatArray:
    """√(Σ |v|²) over harmonics, entrywise (zeros without any)."""
    total = np.zeros(shape)
    for v in values:
        total += np.abs(v) ** 2
    return np.sqrt(total)


def _at_speed(
    machine: Machine, mats: SystemMatrices, rpm: float
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float]:
    """Per-axis amplitudes at one drive speed: element forces (E_f, 3), moments (E_f, 3),
    floor total (3,), unbalance force (3,), and the transmissibility."""
    harmonics = unbalance_harmonics(machine, mats.B, mats.C, mats.M, rpm)
    hs = floor_harmonics(machine, mats.operator, harmonics)
    n_f = sum(1 for e in machine.elements if e.body_b is None)
    forces = _power([h.force for h in hs], (n_f, 3))
    moments = _power([h.moment for h in hs], (n_f, 3))
    total = _power([h.force.sum(axis=0) for h in hs], (3,))
    unb = _power([h.unbalance for h in hs], (3,))
    u = float(np.linalg.norm(unb))
    return forces, moments, total, unb, float(np.linalg.norm(total)) / u if u > 0 else 0.0


def transmitted_forces(
    machine: Machine, speeds: int = 200, progress: Progress | None = None
) -> TransmittedResult:
    """Forces (N) and moments (N·m) into the floor, their total and the transmissibility,
    over the drive's speed range (the unbalance response's speeds and conventions: peak
    amplitudes per axis, rotors' harmonics summed in power)."""
    mats = assemble(machine, sparse=False)
    nominal = drive(machine).speed_rpm_nominal
    kept, unbounded = bounded_speeds(machine, speeds, progress)
    rows = [_at_speed(machine, mats, rpm) for rpm in kept]
    floor = [e for e in machine.elements if e.body_b is None]
    S, n_f = len(kept), len(floor)
    forces = np.array([r[0] for r in rows]).reshape(S, n_f, 3)
    moments = np.array([r[1] for r in rows]).reshape(S, n_f, 3)
    total = np.array([r[2] for r in rows]).reshape(S, 3)
    unb = np.array([r[3] for r in rows]).reshape(S, 3)
    trans = np.array([r[4] for r in rows])
    check_finite(forces, "elements.force_n")
    at_nominal = [i for i, rpm in enumerate(kept) if rpm == nominal]

    def by_axis(a: FloatArray) -> dict[str, list[float]]:
        return {d: a[:, k].tolist() for k, d in enumerate(AXES)}

    return TransmittedResult(
        speed_rpm=list(kept),
        nominal_rpm=nominal,
        unbounded_speeds_rpm=unbounded,
        elements=[
            TransmittedElement(e.name, e.body_a, by_axis(forces[:, j]), by_axis(moments[:, j]))
            for j, e in enumerate(floor)
        ],
        floor_total_n=by_axis(total),
        unbalance_force_n=by_axis(unb),
        transmissibility=trans.tolist(),
        nominal_floor_total_n=float(np.linalg.norm(total[at_nominal[0]])) if at_nominal else None,
        nominal_transmissibility=float(trans[at_nominal[0]]) if at_nominal else None,
    )
