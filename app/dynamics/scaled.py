"""A machine at element stiffness (and damping) factors, evaluated many times without
re-validating or re-factorising it: the engine of the tolerance study and the isolator
search. SI units; frequencies in Hz, speeds in rpm.

Scaling an element's stiffness by a factor θ > 0 changes neither the null space of C nor
the free rigid modes (no stiffness, damping or gyroscopic coupling), so the modal basis of
:class:`app.dynamics.spin.SpinModel` built once at θ = 1 (Q, n × m, M-orthonormal, the free
modes split off exactly) serves every factor: with Gq = G Q,

- C(θ) projected is Gqᵀ diag(k θ) Gq, and the undamped ω are the singular values of its
  factor diag(√(kθ)) Gq (3E × m, as the modal analysis takes them from k^½ G L⁻ᵀ);
- B(φ) projected is Gqᵀ diag(b φ) Gq, the gyroscopic terms are unchanged;
- the damped roots at a drive speed are the eigenvalues of the 2m × 2m modal state matrix.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla

from .assembly import ElementOperator, assemble
from .model import FloatArray, Machine
from .points import default_points, point_row
from .spin import ComplexArray, SpinModel, drive, excitation_lines, rotor_speeds
from .static import gravity_load, solve_static
from .tracking import oscillatory_indices, oscillatory_roots
from .transmitted import floor_harmonics
from .unbalance import unbalance_at, unbalance_harmonics


@dataclass(frozen=True)
class Evaluation:
    """The machine at one set of factors: undamped ω of the elastic modes (rad/s,
    ascending), the oscillatory damped roots p (1/s, ascending |p|) at the nominal speed
    with their right and left state eigenvectors, and the row factors used."""

    omega: FloatArray
    p: ComplexArray
    right: ComplexArray
    left: ComplexArray
    k_rows: FloatArray
    b_rows: FloatArray


class ScaledModel:
    """The speed- and factor-independent parts of a machine, built once.

    ``element_index``: element name → its index (rows 3i…3i+2 of G)."""

    def __init__(self, machine: Machine) -> None:
        self.machine = machine
        mats = assemble(machine, sparse=False)
        self.M = mats.M
        self.op = mats.operator
        self.G = mats.operator.g_dense
        self.k = mats.operator.k
        self.b = mats.operator.b
        self.spin = SpinModel(machine)
        self.Q = self.spin.Q
        self.Gq = self.G @ self.Q
        omega, _, rigid, _ = self.spin.modes
        self.n_rigid = int(np.count_nonzero(rigid))
        self.n_elastic = int(omega.size - self.n_rigid)
        self.element_index = {e.name: i for i, e in enumerate(machine.elements)}
        self.has_rotors = bool(machine.rotors)
        self.nominal_rpm = drive(machine).speed_rpm_nominal if machine.rotors else 0.0
        self.lines = excitation_lines(machine) if machine.rotors else []
        pts: list[tuple[str, Any]] = [(p.body, p.point) for p in machine.measurement_points]
        if not pts:
            pts = [(p["body"], p["point"]) for p in default_points(machine)]
        self.point_rows = np.vstack([point_row(machine, b, pt) for b, pt in pts])

    def rows(self, factors: Mapping[str, float] | FloatArray) -> FloatArray:
        """Per-row (R,) factors of G's rows (an element's translational and rotational
        rows alike) from {element name: factor} (others 1) or (E,) factors."""
        if isinstance(factors, Mapping):
            per = np.ones(len(self.element_index))
            for name, f in factors.items():
                per[self.element_index[name]] = f
        else:
            per = np.asarray(factors, float)
        return np.asarray(per[self.op.row_element])

    def operator(self, k_rows: FloatArray, b_rows: FloatArray | None = None) -> ElementOperator:
        """The element operator with each row's stiffness (and damping) scaled."""
        b = self.b if b_rows is None else self.b * b_rows
        return dataclasses.replace(self.op, k=self.k * k_rows, b=b)

    def undamped_omega(self, k_rows: FloatArray) -> FloatArray:
        """The elastic modes' undamped ω (rad/s, ascending) at stiffness row factors."""
        sig = np.linalg.svd(np.sqrt(self.k * k_rows)[:, None] * self.Gq, compute_uv=False)
        return np.sort(sig)[self.Gq.shape[1] - self.n_elastic :]

    def state_matrix(self, k_rows: FloatArray, b_rows: FloatArray, drive_rpm: float) -> FloatArray:
        """The (2m × 2m) modal state matrix at the factors and drive speed (rpm)."""
        m = self.spin.m
        Kq = self.Gq.T @ ((self.k * k_rows)[:, None] * self.Gq)
        D = self.Gq.T @ ((self.b * b_rows)[:, None] * self.Gq)
        if self.has_rotors and self.spin.G0q is not None and self.spin.G1q is not None:
            D = D + self.spin.G0q + drive_rpm * self.spin.G1q
        A = np.zeros((2 * m, 2 * m))
        A[:m, m:] = np.eye(m)
        A[m:, :m] = -0.5 * (Kq + Kq.T)
        A[m:, m:] = -D
        return A

    def evaluate(
        self, k_rows: FloatArray, b_rows: FloatArray | None = None, left: bool = False
    ) -> Evaluation:
        """Undamped ω and the damped roots at the nominal speed, at the row factors (with
        the left eigenvectors when ``left``: for :meth:`root_sensitivity`)."""
        b_rows = np.ones_like(k_rows) if b_rows is None else b_rows
        A = self.state_matrix(k_rows, b_rows, self.nominal_rpm)
        if not left:
            p, W = oscillatory_roots(A)
            return Evaluation(self.undamped_omega(k_rows), p, W, W[:, :0], k_rows, b_rows)
        # left eigenvectors in the same solve: yᵀ A = p yᵀ with y = conj(vl), scaled so
        # that yᵀ x = 1 (first-order perturbation)
        roots, vl, vr = sla.eig(A, left=True, right=True)
        idx = oscillatory_indices(roots)
        p, W, Y = roots[idx], vr[:, idx], np.conj(vl[:, idx])
        Y = Y / np.einsum("ij,ij->j", Y, W)[None, :]
        return Evaluation(self.undamped_omega(k_rows), p, W, Y, k_rows, b_rows)

    def root_sensitivity(
        self, ev: Evaluation, row_groups: FloatArray, damping: bool = False
    ) -> ComplexArray:
        """∂p/∂ln θ_g (1/s, groups × roots) for stiffness groups (g × 3E row masks): ∂p =
        yᵀ ∂A x / yᵀ x with ∂A = [[0, 0], [−∂Kq, 0]], ∂Kq = Gqᵀ diag(k θ 1_g) Gq (the
        identification's ∂ω²/∂θ = vᵀ C_g v, for the damped gyroscopic roots); with
        ``damping``, ∂p/∂ln φ_g of the damping factors (∂A = [[0, 0], [0, −∂Dq]])."""
        m = self.spin.m
        x = ev.right[m:] if damping else ev.right[:m]
        y = ev.left[m:]
        scale = self.b * ev.b_rows if damping else self.k * ev.k_rows
        return np.asarray(-(row_groups * scale) @ ((self.Gq @ y) * (self.Gq @ x)))

    def severity(self, k_rows: FloatArray, b_rows: FloatArray | None = None) -> float:
        """The largest velocity RMS (mm/s, worst axis) at the measurement points (the
        bodies' centres when none) at the nominal speed, as the unbalance response."""
        if not self.has_rotors:
            return 0.0
        b_rows = np.ones_like(k_rows) if b_rows is None else b_rows
        K = self.G.T @ ((self.k * k_rows)[:, None] * self.G)
        B = self.G.T @ ((self.b * b_rows)[:, None] * self.G)
        _, vel2 = unbalance_at(self.machine, B, K, self.M, self.point_rows, self.nominal_rpm)
        rms = np.sqrt(vel2.reshape(-1, 3)) * 1e3
        return float(rms.max()) if rms.size else 0.0

    def floor_force(self, k_rows: FloatArray, b_rows: FloatArray | None = None) -> float:
        """The floor total at the nominal speed, N: the transmitted forces' convention
        (peak amplitude per axis, rotors summed in power; the root-sum-square of the axes,
        as ``nominal_floor_total_n``)."""
        if not self.has_rotors:
            return 0.0
        op = self.operator(k_rows, b_rows)
        K = self.G.T @ (op.k[:, None] * self.G)
        B = self.G.T @ (op.b[:, None] * self.G)
        harmonics = unbalance_harmonics(self.machine, B, K, self.M, self.nominal_rpm)
        totals = [h.force.sum(axis=0) for h in floor_harmonics(self.machine, op, harmonics)]
        return float(np.sqrt(sum(float(np.sum(np.abs(t) ** 2)) for t in totals)))

    def sag(self, k_rows: FloatArray, gravity: Sequence[float]) -> FloatArray:
        """Each element's static sag ‖δ‖ (m) under gravity (m/s²), as the static analysis
        takes it (ModelError when the weight drives a free motion)."""
        f = gravity_load(self.machine, np.asarray(gravity, float))
        q, _ = solve_static(self.machine, f, op=self.operator(k_rows))
        d = self.G @ q
        n = len(self.element_index)
        return np.asarray(np.linalg.norm(d[: 3 * n].reshape(n, 3), axis=1))

    def excitation_hz(self, drive_rpm: float) -> FloatArray:
        """Every order's excitation frequency (Hz) with the drive at ``drive_rpm``."""
        return np.array([ln.c * drive_rpm + ln.d for ln in self.lines])

    def rotor_speeds(self, drive_rpm: float) -> dict[str, float]:
        return rotor_speeds(self.machine, drive_rpm)


def hz(omega: FloatArray) -> FloatArray:
    return np.asarray(omega / (2 * math.pi))
