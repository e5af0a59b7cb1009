"""Static deflection under gravity: C q = f with f the bodies' weights, solved on the
stiffness factor so that a rigid-body mode is recognised exactly as in the modal analysis.
SI units: displacements m and rad, forces N, moments N·m, gravity m/s².

With the undamped modes V (mass-normalised, VᵀMV = I, ω from the factor W = k^½ G L⁻ᵀ),
C = M V Λ Vᵀ M, so q = Σ_elastic V_j (V_jᵀ f) / ω_j². A free motion (a rigid mode, ω = 0)
takes no load: if the weight does work along one (V_jᵀ f ≠ 0) there is no equilibrium and
the body and direction are named. One step of iterative refinement on the residual
f − Gᵀ k G q recovers the digits the division by ω² may lose.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .assembly import ElementOperator, element_operator
from .modal import dense_undamped_modes
from .model import DEFAULT_MAX_STATIC_DEFLECTION_M, DOF_NAMES, FloatArray, Machine, ModelError
from .results import Result, about

#: Standard gravity, m/s², pointing down the reference z axis.
STANDARD_GRAVITY = (0.0, 0.0, -9.80665)
#: A load is "along a free motion" when its work on the free modes exceeds this fraction
#: of ‖V_j‖‖f‖ (the rounding of a rigid mode's shape is many decades below).
FREE_LOAD_TOL = 1e-8
#: Largest |g| component accepted, m/s² (a centrifuge's, not a machine's, beyond).
GRAVITY_MAX = 1e4


@dataclass(frozen=True)
class StaticBody(Result):
    """A body's static displacement [x, y, z, rx, ry, rz] (m, rad) of its centre of mass
    (translations) and about the reference axes (rotations)."""

    name: str
    displacement: list[float] = field(
        metadata=about(
            "[x, y, z, rx, ry, rz]: the centre of mass's displacement, m, and the rotation "
            "about the reference axes, rad"
        )
    )


@dataclass(frozen=True)
class StaticElement(Result):
    """An element under the static load, in reference axes.

    deflection_m: δ = (point a's displacement) − (point b's, or 0 for the ground), m.
    force_n: k ⊙ δ, N: the force the element exerts on body_b or the floor (body_a gets
    its negative; a compressed floor isolator pushes the floor down). rotation_rad: θ_a −
    θ_b and moment_nm: k_r ⊙ (θ_a − θ_b), N·m (zero without rotational stiffness).
    sag_m: ‖δ‖, against limit_m (max_static_deflection_m or the default 10 mm).
    """

    name: str
    body_a: str
    body_b: str | None = field(metadata=about("null: the element goes to the floor"))
    deflection_m: list[float] = field(
        metadata=about(
            "[dx, dy, dz]: point a's displacement minus point b's (0 for the floor), "
            "reference axes, m (negative dz: compressed under a body)"
        )
    )
    force_n: list[float] = field(
        metadata=about(
            "[fx, fy, fz] = stiffness ⊙ deflection, N: the force the element exerts on "
            "body b or the floor (body a takes its negative)"
        )
    )
    rotation_rad: list[float] = field(metadata=about("θ_a − θ_b about x, y, z, rad"))
    moment_nm: list[float] = field(
        metadata=about("rotational_stiffness ⊙ rotation, N·m (0 without rotational stiffness)")
    )
    sag_m: float = field(metadata=about("|deflection|, m"))
    limit_m: float = field(
        metadata=about("the element's max_static_deflection_m, or the default 0.01 m, m")
    )
    over_limit: bool = field(metadata=about("sag_m > limit_m"))


@dataclass(frozen=True)
class StaticResult(Result):
    """Static equilibrium under gravity_m_s2 (m/s², reference axes).

    floor_total_n: the sum of the floor elements' force_n (N; equals the total weight).
    free_motions: rigid-body modes the load leaves unloaded (their displacement is 0).
    max_sag_m / over_limit: the largest element sag and the elements over their limit.
    """

    gravity_m_s2: list[float]
    bodies: list[StaticBody]
    elements: list[StaticElement]
    floor_total_n: list[float] = field(
        metadata=about("sum of the floor elements' force_n, N (the machine's weight)")
    )
    free_motions: int = field(
        metadata=about("rigid-body modes (no stiffness) the load does not drive; they stay at 0")
    )
    max_sag_m: float = field(metadata=about("the largest element sag, m"))
    over_limit: list[str] = field(metadata=about("the elements whose sag exceeds their limit"))
    verdict: str = field(metadata=about("the sags against their limits, in plain words"))


def check_gravity(gravity: Any, path: str = "gravity_m_s2") -> FloatArray:
    """Gravity as 3 finite numbers (m/s²), each at most :data:`GRAVITY_MAX` in magnitude."""
    try:
        g = np.asarray(gravity, dtype=float)
        ok = g.shape == (3,) and bool(np.isfinite(g).all())
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ModelError.single(path, "must be 3 finite numbers [gx, gy, gz] (m/s²)")
    if float(np.abs(g).max()) > GRAVITY_MAX:
        raise ModelError.single(path, f"must be at most {GRAVITY_MAX:g} m/s² in magnitude")
    return g


def gravity_load(machine: Machine, gravity: FloatArray) -> FloatArray:
    """Generalised weight force (n,): m g on each body's translations, N."""
    f = np.zeros(machine.n_dof)
    for i, b in enumerate(machine.bodies):
        f[6 * i : 6 * i + 3] = b.mass * gravity
    return f


def _direction_words(dof: str) -> str:
    return f"along {dof}" if dof in ("x", "y", "z") else f"about {dof[1]} (rotation {dof})"


def _free_motion_error(
    machine: Machine, op: ElementOperator, V_free: FloatArray, f: FloatArray, path: str
) -> ModelError | None:
    """The error naming the body and direction the load drives freely, if it does."""
    work = V_free.T @ f
    scale = np.linalg.norm(V_free, axis=0) * float(np.linalg.norm(f))
    if not np.any(np.abs(work) > FREE_LOAD_TOL * scale):
        return None
    v = V_free @ work  # the free motion the load drives
    blocks = v.reshape(-1, 6)
    energy = (blocks * np.einsum("bij,bj->bi", op.mass_blocks, blocks)).ravel()
    j = int(np.argmax(energy))
    body, dof = machine.bodies[j // 6].name, DOF_NAMES[j % 6]
    return ModelError.single(
        path,
        f"has a component along a free motion of body '{body}' {_direction_words(dof)}: "
        "no element carries the load in that direction (add stiffness there)",
    )


def _residual(op: ElementOperator, q: FloatArray, f: FloatArray) -> FloatArray:
    """f − C q with C q = Gᵀ (k ⊙ G q), N."""
    G = op.g_dense
    return np.asarray(f - G.T @ (op.k * (G @ q)))


def solve_static(
    machine: Machine,
    f: FloatArray,
    path: str = "gravity_m_s2",
    op: ElementOperator | None = None,
) -> tuple[FloatArray, int]:
    """q (n,) with C q = f (m, rad) and the number of free motions; ModelError (at
    ``path``) when f does work along a free motion. ``op``: the machine's operator, if
    already built (e.g. with scaled stiffnesses)."""
    op = element_operator(machine) if op is None else op
    omega, V, rigid = dense_undamped_modes(op)
    error = _free_motion_error(machine, op, V[:, rigid], f, path)
    if error is not None:
        raise error
    Ve, lam = V[:, ~rigid], omega[~rigid] ** 2

    def apply(rhs: FloatArray) -> FloatArray:
        return np.asarray(Ve @ ((Ve.T @ rhs) / lam))

    q = apply(f)
    q = q + apply(_residual(op, q, f))
    return q, int(np.count_nonzero(rigid))


def _element_results(machine: Machine, op: ElementOperator, q: FloatArray) -> list[StaticElement]:
    d = op.g_dense @ q
    out = []
    for i, e in enumerate(machine.elements):
        delta = d[3 * i : 3 * i + 3]
        rot = op.rotation_rows(i)
        theta = d[rot] if rot.size else np.zeros(3)
        limit = e.max_static_deflection_m or DEFAULT_MAX_STATIC_DEFLECTION_M
        sag = float(np.linalg.norm(delta))
        out.append(
            StaticElement(
                name=e.name,
                body_a=e.body_a,
                body_b=e.body_b,
                deflection_m=delta.tolist(),
                force_n=(e.stiffness * delta).tolist(),
                rotation_rad=theta.tolist(),
                moment_nm=(e.rotational_stiffness * theta).tolist(),
                sag_m=sag,
                limit_m=limit,
                over_limit=sag > limit,
            )
        )
    return out


def _verdict(elements: Sequence[StaticElement]) -> str:
    if not elements:
        return "No elements."
    worst = max(elements, key=lambda e: e.sag_m / e.limit_m)
    over = [e for e in elements if e.over_limit]
    if over:
        names = ", ".join(e.name for e in over)
        return (
            f"{len(over)} of {len(elements)} elements sag beyond their limit ({names}); "
            f"{worst.name} sags {worst.sag_m * 1e3:.3g} mm against {worst.limit_m * 1e3:.3g} mm."
        )
    return (
        f"Every element sags within its limit; the closest is {worst.name}, "
        f"{worst.sag_m * 1e3:.3g} mm against {worst.limit_m * 1e3:.3g} mm."
    )


def static_deflection(
    machine: Machine, gravity_m_s2: Sequence[float] = STANDARD_GRAVITY
) -> StaticResult:
    """Bodies' displacements (m, rad) and elements' deflections (m) and forces (N) under
    gravity (m/s², reference axes); ModelError at ``gravity_m_s2`` naming the body and
    direction when the weight has a component along a free motion."""
    g = check_gravity(gravity_m_s2)
    op = element_operator(machine)
    q, free = solve_static(machine, gravity_load(machine, g), op=op)
    elements = _element_results(machine, op, q)
    floor = [e for e in elements if e.body_b is None]
    total = np.sum([e.force_n for e in floor], axis=0) if floor else np.zeros(3)
    return StaticResult(
        gravity_m_s2=g.tolist(),
        bodies=[
            StaticBody(b.name, q[6 * i : 6 * i + 6].tolist()) for i, b in enumerate(machine.bodies)
        ],
        elements=elements,
        floor_total_n=np.asarray(total, float).tolist(),
        free_motions=free,
        max_sag_m=max((e.sag_m for e in elements), default=0.0),
        over_limit=[e.name for e in elements if e.over_limit],
        verdict=_verdict(elements),
    )
