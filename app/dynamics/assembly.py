"""Assembly of the mass M (kg, kg·m²), stiffness C (N/m …) and damping B (N·s/m …) matrices.

Each element contributes through its relative point displacement
δ = (u_a + θ_a × r_a) − (u_b + θ_b × r_b) = G_e q, with energy ½ δᵀ diag(k) δ and
Rayleigh dissipation ½ δ̇ᵀ diag(b) δ̇ (the paper's eqs. 1–10). Stacking all G_e into
one operator G (3E × n) gives C = Gᵀ diag(k) G and B = Gᵀ diag(b) G, dense or sparse
from the same entries.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from .model import FloatArray, Machine

#: Above this many DOF, ``assemble(..., sparse=None)`` returns sparse matrices.
DENSE_MAX_DOF = 600


@dataclass(frozen=True, eq=False)
class SystemMatrices:
    """M, C and B of a machine, all n × n, dense ``ndarray`` or ``scipy.sparse`` CSR."""

    M: Any
    C: Any
    B: Any

    @property
    def sparse(self) -> bool:
        return bool(sp.issparse(self.M))

    def dense(self) -> SystemMatrices:
        """The same matrices as dense arrays."""
        if not self.sparse:
            return self
        return SystemMatrices(self.M.toarray(), self.C.toarray(), self.B.toarray())


def point_operators(r: FloatArray) -> FloatArray:
    """Stack (E, 3, 6) of matrices T with T @ [u, θ] = u + θ × r for points r (E, 3), m."""
    t = np.zeros((len(r), 3, 6))
    t[:, [0, 1, 2], [0, 1, 2]] = 1.0
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    t[:, 0, 4], t[:, 0, 5] = z, -y
    t[:, 1, 3], t[:, 1, 5] = -z, x
    t[:, 2, 3], t[:, 2, 4] = y, -x
    return t


def _operator_entries(machine: Machine) -> tuple[Any, Any, Any]:
    """(rows, cols, values) of G, vectorised over elements."""
    n_el = len(machine.elements)
    if n_el == 0:
        empty = np.zeros(0)
        return empty.astype(int), empty.astype(int), empty
    idx = machine.body_index
    ra = np.array([e.point_a for e in machine.elements])
    rb = np.array([e.point_b for e in machine.elements])
    ia = np.array([idx[e.body_a] for e in machine.elements])
    ib = np.array([-1 if e.body_b is None else idx[e.body_b] for e in machine.elements])

    row = np.arange(3 * n_el).reshape(n_el, 3, 1).repeat(6, axis=2)
    col_a = (6 * ia)[:, None, None] + np.arange(6)[None, None, :] + np.zeros((1, 3, 1), int)
    rows, cols, vals = [row.ravel()], [col_a.ravel()], [point_operators(ra).ravel()]
    on_body = ib >= 0
    if np.any(on_body):
        col_b = (
            (6 * ib[on_body])[:, None, None]
            + np.arange(6)[None, None, :]
            + np.zeros((1, 3, 1), int)
        )
        rows.append(row[on_body].ravel())
        cols.append(col_b.ravel())
        vals.append(-point_operators(rb[on_body]).ravel())
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)


def assemble(machine: Machine, sparse: bool | None = None) -> SystemMatrices:
    """Build M, C, B. ``sparse=None`` chooses sparse above :data:`DENSE_MAX_DOF` DOF."""
    n = machine.n_dof
    if sparse is None:
        sparse = n > DENSE_MAX_DOF
    n_el = len(machine.elements)
    k = np.array([e.stiffness for e in machine.elements]).reshape(3 * n_el)
    b = np.array([e.damping for e in machine.elements]).reshape(3 * n_el)
    rows, cols, vals = _operator_entries(machine)

    mass_blocks = np.zeros((len(machine.bodies), 6, 6))
    for i, body in enumerate(machine.bodies):
        mass_blocks[i, :3, :3] = body.mass * np.eye(3)
        mass_blocks[i, 3:, 3:] = 0.5 * (body.inertia + body.inertia.T)

    if sparse:
        G = sp.csr_array((vals, (rows, cols)), shape=(3 * n_el, n))
        M = sp.block_diag(list(mass_blocks), format="csr")
        C = (G.T @ sp.diags_array(k) @ G).tocsr()
        B = (G.T @ sp.diags_array(b) @ G).tocsr()
        return SystemMatrices(sp.csr_array(M), C, B)
    G_d = np.zeros((3 * n_el, n))
    G_d[rows, cols] = vals  # no duplicates: an element never joins a body to itself
    M_d = np.zeros((n, n))
    for i in range(len(machine.bodies)):
        M_d[6 * i : 6 * i + 6, 6 * i : 6 * i + 6] = mass_blocks[i]
    C_d = G_d.T @ (k[:, None] * G_d)
    B_d = G_d.T @ (b[:, None] * G_d)
    # exact symmetry (the products are symmetric only up to rounding)
    return SystemMatrices(M_d, 0.5 * (C_d + C_d.T), 0.5 * (B_d + B_d.T))
