"""Spinning rotors, shared by the operating analyses: each rotor's speed from the drive's,
the gyroscopic matrix, the modal state-space model per drive speed and the modes followed
over speed. SI units; speeds in rpm.

With spinning rotors the equations are M q̈ + (B + G(Ω)) q̇ + C q = f, where a rotor of polar
moment J_p = aᵀ I a spinning at Ω about the unit axis a adds to its rotation block
G = −J_p Ω [a]× (skew-symmetric: it moves frequencies, splitting whirl pairs, without
dissipating energy).

FRFs use the modal state-space form once per spin speed: in the undamped modal basis the
free rigid-body modes (no stiffness, no damping, no gyroscopic coupling) decouple exactly
(their receptance is −1/ω²) and the rest is diagonalised, so a band of any length costs one
eigen-decomposition and a matrix product.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import scipy.linalg as sla

from .assembly import assemble
from .modal import undamped_modes
from .model import FloatArray, Machine, ModelError, Rotor
from .pairing import mode_numbers
from .progress import Progress, scaled
from .tracking import Tracker, oscillatory_roots

ComplexArray = np.ndarray[Any, np.dtype[np.complex128]]


def drive(machine: Machine) -> Rotor:
    """The first rotor with its own speed range: analyses over speed sweep it."""
    for r in machine.rotors:
        if r.tied_to is None:
            return r
    raise ModelError.single("rotors", "needs at least one rotor with speed_rpm")


def speed_coefficients(machine: Machine) -> dict[str, tuple[float, float]]:
    """Each rotor's speed as a + b·Ω in the drive speed Ω: {body: (a, b)}, rpm. The drive
    has (0, 1); another independent rotor runs at its nominal speed (nominal, 0); a tied
    rotor follows its driver times its ratio."""
    d = drive(machine)
    own = {
        r.body: ((0.0, 1.0) if r is d else (r.speed_rpm_nominal, 0.0))
        for r in machine.rotors
        if r.tied_to is None
    }
    return {
        r.body: own[r.body]
        if r.tied_to is None
        else (r.ratio * own[r.tied_to][0], r.ratio * own[r.tied_to][1])
        for r in machine.rotors
    }


def rotor_speeds(machine: Machine, drive_rpm: float) -> dict[str, float]:
    """Speed of every rotor (rpm) with the drive at ``drive_rpm``; other independent rotors
    at their nominal speed, tied rotors at ratio × their driver."""
    return {b: a + k * drive_rpm for b, (a, k) in speed_coefficients(machine).items()}


def speed_grid(machine: Machine, points: int, from_zero: bool = False) -> FloatArray:
    """``points`` equally spaced drive speeds (rpm) over the drive's range (from 0 when
    ``from_zero``), and its nominal speed exactly as one of them (an equally spaced point
    within 10⁻⁹ of the range of it gives way)."""
    d = drive(machine)
    lo = 0.0 if from_zero else d.speed_rpm_min
    grid = np.linspace(lo, d.speed_rpm_max, points)
    nominal = d.speed_rpm_nominal
    near = np.abs(grid - nominal) <= 1e-9 * max(d.speed_rpm_max - lo, 1.0)
    keep = grid[~near | (grid == lo) | (grid == d.speed_rpm_max)]
    return np.unique(np.append(keep, nominal))


def at_nominal(machine: Machine, nominal_rpm: float | None, path: str = "nominal_rpm") -> Machine:
    """The machine with its drive's nominal speed moved to ``nominal_rpm`` (rpm, within the
    drive's range); the machine itself when None."""
    if nominal_rpm is None:
        return machine
    d = drive(machine)
    if not d.speed_rpm_min <= nominal_rpm <= d.speed_rpm_max:
        raise ModelError.single(
            path,
            f"must be within the {d.body}'s speed range {d.speed_rpm_min:g}–"
            f"{d.speed_rpm_max:g} rpm",
        )
    rotors = tuple(
        replace(r, speed_rpm_nominal=float(nominal_rpm)) if r is d else r for r in machine.rotors
    )
    return replace(machine, rotors=rotors)


def unit_vector(v: FloatArray) -> FloatArray:
    return np.asarray(v / np.linalg.norm(v))


def spin_plane(a: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Unit e1, e2 with e1 × e2 = a (a: unit vector)."""
    t = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = unit_vector(t - a * (t @ a))
    return e1, np.cross(a, e1)


def gyroscopic_matrix(machine: Machine, speeds_rpm: Mapping[str, float]) -> FloatArray:
    """G (n × n, N·m·s) of the rotors spinning at ``speeds_rpm`` {body: rpm}."""
    n = machine.n_dof
    G = np.zeros((n, n))
    for r in machine.rotors:
        rpm = speeds_rpm.get(r.body, 0.0)
        if rpm == 0.0:
            continue
        i = machine.body_index[r.body]
        body = machine.bodies[i]
        a = unit_vector(r.axis)
        jp = float(a @ body.inertia @ a)
        omega = 2 * math.pi * rpm / 60.0
        x, y, z = a
        skew = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        G[6 * i + 3 : 6 * i + 6, 6 * i + 3 : 6 * i + 6] += -jp * omega * skew
    return G


class SpinModel:
    """The speed-independent part, built once: the undamped modal basis split into free
    rigid modes (no stiffness, damping or gyroscopic coupling at any speed) and the kept
    basis Q, with B and the gyroscopic matrix per drive rpm projected on Q."""

    def __init__(self, machine: Machine) -> None:
        self.machine = machine
        mats = assemble(machine, sparse=False)
        self.M = mats.M
        omega, V, rigid = undamped_modes(mats)  # rigid = the nullity of C, from its factor
        self.modes = (omega, V, rigid, mats.M)  # the standstill modes that number all others
        lam = omega**2
        G0: FloatArray | None = None
        G1: FloatArray | None = None
        if machine.rotors:
            coef = speed_coefficients(machine)
            G0 = gyroscopic_matrix(machine, {b: a for b, (a, _) in coef.items()})
            G1 = gyroscopic_matrix(machine, {b: k for b, (_, k) in coef.items()})
        Vr = V[:, rigid]
        free = np.zeros((V.shape[0], 0))
        kept_r = Vr
        if Vr.shape[1]:
            stacked = (
                mats.B @ Vr
                if G0 is None or G1 is None
                else np.vstack([mats.B @ Vr, G0 @ Vr, G1 @ Vr])
            )
            _, sv, Vt = np.linalg.svd(stacked, full_matrices=True)
            s_full = np.concatenate([sv, np.zeros(Vr.shape[1] - len(sv))])
            scale = max(float(np.abs(mats.B).max()), 1e-300)
            null = s_full <= 1e-9 * scale
            free = Vr @ Vt[null].T
            kept_r = Vr @ Vt[~null].T
        self.V_free = free
        self.Q = np.hstack([V[:, ~rigid], kept_r])
        self.K = np.concatenate([lam[~rigid], np.zeros(kept_r.shape[1])])
        self.Bq = self.Q.T @ mats.B @ self.Q
        # G(Ω) = G0 + Ω G1 (other independent rotors at their nominal speed, the rest ∝ Ω)
        self.G0q = None if G0 is None else self.Q.T @ G0 @ self.Q
        self.G1q = None if G1 is None else self.Q.T @ G1 @ self.Q
        self.m = self.Q.shape[1]
        self._A = np.zeros((2 * self.m, 2 * self.m))
        self._A[: self.m, self.m :] = np.eye(self.m)
        self._A[self.m :, : self.m] = -np.diag(self.K)
        # purely imaginary roots need a mode that no damper moves: none when Bq > 0
        eig_b = np.linalg.eigvalsh(self.Bq) if self.m else np.zeros(0)
        self.fully_damped = bool(
            self.m and eig_b.min() > 1e-12 * max(float(np.abs(eig_b).max()), 1e-300)
        )

    def state_matrix(self, drive_rpm: float | None) -> FloatArray:
        """The (2m × 2m) modal state matrix with the drive at ``drive_rpm`` (None: at rest,
        every rotor still)."""
        m = self.m
        A = self._A.copy()
        D = self.Bq
        if drive_rpm is not None and self.G0q is not None and self.G1q is not None:
            D = D + self.G0q + drive_rpm * self.G1q
        A[m:, m:] = -D
        return A


def drive_rpm_of(machine: Machine, speeds_rpm: Mapping[str, float] | None) -> float | None:
    """The drive speed behind a {body: rpm} mapping (G is linear in it)."""
    if not speeds_rpm or not machine.rotors:
        return None
    return float(speeds_rpm[drive(machine).body])


@dataclass(frozen=True, eq=False)
class FrequencyModel:
    """M, C, D = B + G(Ω) of a machine at fixed spin speeds, in diagonal modal state form."""

    n: int
    V_free: FloatArray  # free rigid modes (mass-normalised), n × f
    Q: FloatArray  # kept modal basis, n × m
    p: ComplexArray  # 2m roots
    W: ComplexArray  # 2m × 2m right eigenvectors
    W_inv: ComplexArray

    @classmethod
    def build(
        cls,
        machine: Machine,
        speeds_rpm: Mapping[str, float] | None = None,
        spin: SpinModel | None = None,
    ) -> FrequencyModel:
        spin = spin or SpinModel(machine)
        p, W = sla.eig(spin.state_matrix(drive_rpm_of(machine, speeds_rpm)))
        m2 = W.shape[0]
        return cls(machine.n_dof, spin.V_free, spin.Q, p, W, np.linalg.solve(W, np.eye(m2)))

    def receptance(self, omega: FloatArray, force: FloatArray, outputs: FloatArray) -> ComplexArray:
        """outputs @ X(ω) for X = (C − ω²M + iωD)⁻¹ force, at each ω (rad/s > 0): (k × nω)."""
        m = self.Q.shape[1]
        b = np.concatenate([np.zeros(m), self.Q.T @ force])
        c = self.W_inv @ b
        iw = 1j * np.asarray(omega)[None, :]
        z = self.W[:m] @ (c[:, None] / (iw - self.p[:, None]))
        out = (outputs @ self.Q) @ z
        if self.V_free.shape[1]:
            free = (outputs @ self.V_free) @ (self.V_free.T @ force)
            out = out + free[:, None] / (-(np.asarray(omega)[None, :] ** 2))
        return np.asarray(out)


#: a root with ζ at most this is undamped: the eigen-solver's roots are exact to ~1e-15
#: relative, so a real damping ratio this small is indistinguishable from none
UNDAMPED = 1e-12


#: no FRF sample and no excitation within this relative distance of an undamped root: the
#: response is unbounded there (and dominated by round-off within it)
POLE_GAP = 1e-9


def natural_frequencies(
    machine: Machine,
    speeds_rpm: Mapping[str, float] | None = None,
    spin: SpinModel | None = None,
) -> tuple[FloatArray, FloatArray, ComplexArray]:
    """Natural frequencies |p|/2π (Hz) of the damped roots p, damping ratios −Re p/|p| and
    shapes (n × k) of the oscillatory roots at the given spin speeds, ascending; free rigid
    roots excluded."""
    spin = spin or SpinModel(machine)
    p, W = oscillatory_roots(spin.state_matrix(drive_rpm_of(machine, speeds_rpm)))
    return np.abs(p) / (2 * np.pi), -p.real / np.abs(p), spin.Q @ W[: spin.m]


def check_bounded(
    machine: Machine, spin: SpinModel, drive_rpm: float | None, omegas: Sequence[float]
) -> float | None:
    """The undamped natural frequency (Hz) that one of the excitation frequencies
    ``omegas`` (rad/s) hits at this drive speed, or None (the response is bounded)."""
    if spin.fully_damped or spin.m == 0:
        return None
    p, _ = oscillatory_roots(spin.state_matrix(drive_rpm))
    for root in p[np.abs(p.real) <= UNDAMPED * np.abs(p)]:
        for w in omegas:
            if abs(w - root.imag) <= POLE_GAP * abs(root):
                return float(abs(root) / (2 * np.pi))
    return None


def check_finite(values: Any, path: str) -> None:
    """Every number of a result is finite; a clear error naming the result field if not
    (the analyses avoid unbounded points by construction: this guards that promise)."""
    arr = np.asarray(values, dtype=float)
    if not np.isfinite(arr).all():
        raise ModelError.single(path, "the response is unbounded here (an undamped resonance)")


def natural_hz(p: ComplexArray) -> FloatArray:
    """f_n = |p|/2π, Hz."""
    return np.asarray(np.abs(p) / (2 * np.pi))


@dataclass(frozen=True)
class ExcitationLine:
    """An excitation frequency c·Ω + d (Hz) of one order of one rotor, Ω the drive rpm;
    the rotor turns at a + k·Ω rpm."""

    rotor: str
    order: float
    a: float
    k: float

    @property
    def c(self) -> float:
        return self.order * self.k / 60.0

    @property
    def d(self) -> float:
        return self.order * self.a / 60.0

    def rotor_rpm(self, drive_rpm: float) -> float:
        return self.a + self.k * drive_rpm


def excitation_lines(machine: Machine) -> list[ExcitationLine]:
    coef = speed_coefficients(machine)
    return [ExcitationLine(r.body, o, *coef[r.body]) for r in machine.rotors for o in r.orders]


def track_modes(
    machine: Machine, grid: FloatArray, progress: Progress | None = None
) -> tuple[SpinModel, Tracker]:
    """The modes followed over ``grid`` (drive rpm), each numbered as the modal analysis
    numbers the mode it starts as (:func:`mode_numbers`: the undamped mode of the same
    shape), in number order."""
    spin = SpinModel(machine)
    tr = Tracker(spin.state_matrix, spin.m, grid, scaled(progress, 0.0, 0.9))
    if tr.tracks:
        U = spin.Q @ np.column_stack([t.W[: spin.m, 0] for t in tr.tracks])
        wn = np.array([abs(t.p[0]) for t in tr.tracks])
        omega, V, rigid, M = spin.modes
        numbers = mode_numbers(V, rigid, omega, M, U, wn)
        tr.tracks = sorted(
            (replace(t, number=n) for t, n in zip(tr.tracks, numbers, strict=True)),
            key=lambda t: t.number,
        )
    return spin, tr
