"""Assembly of the mass M (kg, kg·m²), stiffness C (N/m …) and damping B (N·s/m …) matrices.

Each element contributes through its relative point displacement
δ = (u_a + θ_a × r_a) − (u_b + θ_b × r_b) = G_e q, with energy ½ δᵀ diag(k) δ and
Rayleigh dissipation ½ δ̇ᵀ diag(b) δ̇ (the paper's eqs. 1–10). An element with rotational
stiffness or damping (a bushing) adds three rows for its relative rotation θ_a − θ_b, with
energy ½ (θ_a − θ_b)ᵀ diag(k_r) (θ_a − θ_b). Stacking all rows into one operator G
(R × n: the 3E translational rows, element by element, then the bushings' rotational
rows) gives C = Gᵀ diag(k) G and B = Gᵀ diag(b) G, dense or sparse from the same entries.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .model import FloatArray, Machine

#: Above this many DOF, ``assemble(..., sparse=None)`` returns sparse matrices.
DENSE_MAX_DOF = 600


@dataclass(frozen=True, eq=False)
class ElementOperator:
    """The factors every matrix is built from (the one source of truth for M, C and B).

    G (R × n, from the COO entries rows, cols, vals): the element operator, δ = G q (m, and
    rad on rotational rows). k, b: (R,) stiffness (N/m, N·m/rad) and damping (N·s/m,
    N·m·s/rad) of each row. mass_blocks: (N, 6, 6) body mass blocks (kg, kg·m²). L_inv_T:
    (N, 6, 6) blocks of L⁻ᵀ with M = L Lᵀ (Cholesky per body). row_element: (R,) the element
    of each row; rows 3i … 3i + 2 are element i's x, y, z, rotational rows follow (see
    :meth:`rotation_rows`). Small machines use dense forms, large ones sparse
    (:data:`DENSE_MAX_DOF`).
    """

    rows: np.ndarray[Any, np.dtype[np.intp]]
    cols: np.ndarray[Any, np.dtype[np.intp]]
    vals: FloatArray
    n_rows: int
    n_dof: int
    k: FloatArray
    b: FloatArray
    mass_blocks: FloatArray
    L_inv_T: FloatArray
    row_element: np.ndarray[Any, np.dtype[np.intp]]

    @property
    def n_elements(self) -> int:
        """E: the translational rows are the first 3E."""
        return int(self.row_element.max()) + 1 if self.row_element.size else 0

    def rotation_rows(self, element: int) -> np.ndarray[Any, np.dtype[np.intp]]:
        """The rows (rx, ry, rz) of an element's relative rotation; empty without any."""
        rows = np.flatnonzero(self.row_element == element)
        return rows[rows >= 3 * self.n_elements]

    @cached_property
    def g_csr(self) -> Any:
        """G as CSR (entries never repeat: an element never joins a body to itself)."""
        return sp.csr_array((self.vals, (self.rows, self.cols)), shape=(self.n_rows, self.n_dof))

    @cached_property
    def g_dense(self) -> FloatArray:
        """G as a dense array (read-only)."""
        G = np.zeros((self.n_rows, self.n_dof))
        G[self.rows, self.cols] = self.vals
        G.setflags(write=False)
        return G

    @cached_property
    def dense_matrices(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        """M, C = Gᵀ diag(k) G and B = Gᵀ diag(b) G, dense and read-only."""
        n = self.n_dof
        G = self.g_dense
        M = np.zeros((n, n))
        for i, block in enumerate(self.mass_blocks):
            M[6 * i : 6 * i + 6, 6 * i : 6 * i + 6] = block
        C = G.T @ (self.k[:, None] * G)
        B = G.T @ (self.b[:, None] * G)
        # exact symmetry (the products are symmetric only up to rounding)
        out = (M, 0.5 * (C + C.T), 0.5 * (B + B.T))
        for a in out:
            a.setflags(write=False)
        return out

    @cached_property
    def mass_factor_t(self) -> FloatArray:
        """Lᵀ of each body's mass block, M = L Lᵀ: (N, 6, 6), contiguous and read-only."""
        Lt = np.ascontiguousarray(np.linalg.cholesky(self.mass_blocks).transpose(0, 2, 1))
        Lt.setflags(write=False)
        return Lt

    @cached_property
    def mass_factor_csr(self) -> tuple[Any, Any]:
        """L and Lᵀ (M = L Lᵀ, block-diagonal Cholesky per body) as CSR, read-only."""
        nb = self.mass_blocks.shape[0]
        ptr = (self.mass_factor_t.transpose(0, 2, 1), np.arange(nb), np.arange(nb + 1))
        L = sp.csr_array(sp.bsr_array(ptr, shape=(6 * nb,) * 2))
        L.eliminate_zeros()
        out = (L, sp.csr_array(L.T))
        for a in out:
            for part in (a.data, a.indices, a.indptr):
                part.setflags(write=False)
        return out

    @cached_property
    def sparse_matrices(self) -> tuple[Any, Any, Any]:
        """M, C = Gᵀ diag(k) G and B = Gᵀ diag(b) G as CSR, read-only (built once: a
        modal analysis of a large machine would otherwise spend a tenth of its time here)."""
        G = self.g_csr
        nb = self.mass_blocks.shape[0]  # block-diagonal, built directly (block_diag is slow)
        M = sp.bsr_array((self.mass_blocks, np.arange(nb), np.arange(nb + 1)), shape=(6 * nb,) * 2)
        out = (
            sp.csr_array(M),
            (G.T @ sp.diags_array(self.k) @ G).tocsr(),
            (G.T @ sp.diags_array(self.b) @ G).tocsr(),
        )
        for a in out:
            for part in (a.data, a.indices, a.indptr):
                part.setflags(write=False)
        return out

    @cached_property
    def active_rows(self) -> np.ndarray[Any, np.dtype[np.intp]]:
        """Rows of G that carry stiffness (k > 0)."""
        return np.flatnonzero(self.k > 0.0)

    def _scaled(self, absolute: bool, sparse: bool) -> Any:
        """k^½ G L⁻ᵀ over the active rows, or its entrywise bound |k^½ G| |L⁻ᵀ|."""
        r = self.active_rows
        sk = np.sqrt(self.k[r])
        blocks = np.abs(self.L_inv_T) if absolute else self.L_inv_T
        if sparse:
            Gr = abs(self.g_csr[r]) if absolute else self.g_csr[r]
            Gk = sp.diags_array(sk) @ Gr
            return sp.csr_array(Gk @ sp.block_diag(list(blocks), format="csr"))
        Gr = np.abs(self.g_dense[r]) if absolute else self.g_dense[r]
        Gk = (sk[:, None] * Gr).reshape(r.size, self.n_dof // 6, 6).transpose(1, 0, 2)
        return np.matmul(Gk, blocks).transpose(1, 0, 2).reshape(r.size, self.n_dof)

    def stiffness_factor(self, *, sparse: bool) -> Any:
        """W = k^½ G L⁻ᵀ over the rows with k > 0 (WᵀW = L⁻¹ C L⁻ᵀ), rad/s per unit.

        Its singular values are the undamped ω (rad/s) and its right singular vectors Y give
        mass-normalised shapes V = L⁻ᵀ Y; its rank is the rank of C, without ever forming
        C, so the condition number is not squared. Built once per operator (read-only).
        """
        return self._w_sparse if sparse else self._w_dense

    @cached_property
    def _w_sparse(self) -> Any:
        return self._scaled(False, True)

    @cached_property
    def _w_dense(self) -> FloatArray:
        W = np.asarray(self._scaled(False, False))
        W.setflags(write=False)
        return W

    @cached_property
    def factor_error_scale(self) -> float:
        """‖ |k^½ G| |L⁻ᵀ| ‖_F, rad/s: bounds the rounding of W entry by entry (each entry is
        a sum of at most six products) and, being ≥ ‖W‖₂, the largest ω."""
        big = self.n_dof > DENSE_MAX_DOF
        bound = self._scaled(True, big)
        return float(spla.norm(bound) if big else np.linalg.norm(bound))

    @cached_property
    def _active_g(self) -> tuple[FloatArray, Any]:
        """(k^½, G) over the active rows: G dense, or CSR above DENSE_MAX_DOF."""
        r = self.active_rows
        G = self.g_csr[r] if self.n_dof > DENSE_MAX_DOF else self.g_dense[r]
        return np.sqrt(self.k[r]), G

    def stiff_displacements(self, V: FloatArray) -> FloatArray:
        """k^½ G V over the active rows (N^½ per unit of V): ‖·‖ of a column of
        mass-normalised V is that mode's Rayleigh-quotient ω (rad/s)."""
        sk, G = self._active_g
        return np.asarray(sk[:, None] * (G @ V))


@dataclass(frozen=True, eq=False)
class SystemMatrices:
    """M, C and B of a machine, all n × n, dense ``ndarray`` or ``scipy.sparse`` CSR, with the
    :class:`ElementOperator` they were built from."""

    M: Any
    C: Any
    B: Any
    operator: ElementOperator

    @property
    def sparse(self) -> bool:
        return bool(sp.issparse(self.M))

    def dense(self) -> SystemMatrices:
        """The same matrices as dense arrays."""
        if not self.sparse:
            return self
        return SystemMatrices(self.M.toarray(), self.C.toarray(), self.B.toarray(), self.operator)


def point_operators(r: FloatArray) -> FloatArray:
    """Stack (E, 3, 6) of matrices T with T @ [u, θ] = u + θ × r for points r (E, 3), m."""
    t = np.zeros((len(r), 3, 6))
    t[:, [0, 1, 2], [0, 1, 2]] = 1.0
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    t[:, 0, 4], t[:, 0, 5] = z, -y
    t[:, 1, 3], t[:, 1, 5] = -z, x
    t[:, 2, 3], t[:, 2, 4] = y, -x
    return t


def _block_entries(
    body_rows: Any, body_index: Any, t: FloatArray, sign: float
) -> tuple[Any, Any, Any]:
    """COO entries of the blocks sign·t (E, 3, 6) of the rows (E, 3) on the bodies (E,), in
    t's element order (e, row, column)."""
    per_row = t.shape[2]
    rows = np.repeat(body_rows.ravel(), per_row)
    cols = np.tile(np.arange(per_row), body_rows.size) + np.repeat(
        6 * body_index, body_rows.shape[1] * per_row
    )
    return rows, cols, (sign * t).ravel()


def _rotational(machine: Machine) -> np.ndarray[Any, np.dtype[np.intp]]:
    """The elements with rotational stiffness or damping (their rows follow the 3E), as
    indices."""
    els = machine.elements
    if not els:
        return np.zeros(0, dtype=np.intp)
    turning = np.array([(e.rotational_stiffness, e.rotational_damping) for e in els], float)
    return np.flatnonzero(np.any(turning != 0.0, axis=(1, 2)))


def _operator_entries(machine: Machine, rot: Any) -> tuple[Any, Any, Any]:
    """(rows, cols, values) of G, vectorised over elements: translational rows 3i … 3i + 2
    of element i (u + θ × r at its points), then three rows θ_a − θ_b per bushing (the
    elements ``rot``)."""
    n_el = len(machine.elements)
    if n_el == 0:
        empty = np.zeros(0)
        return empty.astype(int), empty.astype(int), empty
    idx = machine.body_index
    ra = np.array([e.point_a for e in machine.elements])
    rb = np.array([e.point_b for e in machine.elements])
    ia = np.array([idx[e.body_a] for e in machine.elements])
    ib = np.array([-1 if e.body_b is None else idx[e.body_b] for e in machine.elements])
    rows = np.arange(3 * n_el).reshape(n_el, 3)
    rot_rows = 3 * n_el + np.arange(3 * rot.size).reshape(rot.size, 3)
    turn = np.zeros((rot.size, 3, 6))
    turn[:, [0, 1, 2], [3, 4, 5]] = 1.0  # θ of the body
    parts = [
        _block_entries(rows, ia, point_operators(ra), 1.0),
        _block_entries(rot_rows, ia[rot], turn, 1.0),
    ]
    on_b, rot_b = ib >= 0, ib[rot] >= 0
    if np.any(on_b):
        parts.append(_block_entries(rows[on_b], ib[on_b], point_operators(rb[on_b]), -1.0))
    if np.any(rot_b):
        parts.append(_block_entries(rot_rows[rot_b], ib[rot][rot_b], turn[rot_b], -1.0))
    return tuple(np.concatenate([p[j] for p in parts]) for j in range(3))  # type: ignore[return-value]


#: The element operator of each machine alive (a Machine is immutable): the operator's
#: arrays are read-only, so a caller cannot change another's.
_OPERATORS: weakref.WeakKeyDictionary[Machine, ElementOperator] = weakref.WeakKeyDictionary()


def element_operator(machine: Machine) -> ElementOperator:
    """G, k, b and the mass blocks with their Cholesky factors, vectorised over elements;
    built once per machine (later calls return the same operator)."""
    op = _OPERATORS.get(machine)
    if op is None:
        op = _OPERATORS.setdefault(machine, _build_operator(machine))
    return op


def _build_operator(machine: Machine) -> ElementOperator:
    n_el = len(machine.elements)
    rot = _rotational(machine)
    els = machine.elements
    k = np.concatenate(
        [np.array([e.stiffness for e in els], float).reshape(3 * n_el)]
        + [els[i].rotational_stiffness for i in rot]
    )
    b = np.concatenate(
        [np.array([e.damping for e in els], float).reshape(3 * n_el)]
        + [els[i].rotational_damping for i in rot]
    )
    row_element = np.concatenate([np.repeat(np.arange(n_el), 3), np.repeat(rot, 3)]).astype(np.intp)
    rows, cols, vals = _operator_entries(machine, rot)
    mass_blocks = np.zeros((len(machine.bodies), 6, 6))
    for i, body in enumerate(machine.bodies):
        mass_blocks[i, :3, :3] = body.mass * np.eye(3)
        mass_blocks[i, 3:, 3:] = 0.5 * (body.inertia + body.inertia.T)
    # validated bodies have positive mass and a positive definite inertia tensor
    # contiguous: batched 6 × 6 products with a transposed view run at half speed
    L_inv_T = np.ascontiguousarray(
        np.linalg.inv(np.linalg.cholesky(mass_blocks)).transpose(0, 2, 1)
    )
    arrays = (rows, cols, vals, k, b, mass_blocks, L_inv_T, row_element)
    for a in arrays:
        a.setflags(write=False)
    return ElementOperator(
        rows, cols, vals, k.size, machine.n_dof, k, b, mass_blocks, L_inv_T, row_element
    )


def assemble(machine: Machine, sparse: bool | None = None) -> SystemMatrices:
    """Build M, C, B. ``sparse=None`` chooses sparse above :data:`DENSE_MAX_DOF` DOF. The
    matrices are built once per machine and are read-only (copy to change them)."""
    if sparse is None:
        sparse = machine.n_dof > DENSE_MAX_DOF
    op = element_operator(machine)
    if sparse:
        return SystemMatrices(*op.sparse_matrices, op)
    return SystemMatrices(*op.dense_matrices, op)
