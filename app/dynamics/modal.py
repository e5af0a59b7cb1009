"""Modal analysis: undamped modes, exact damped (complex) modes and the paper's approximation.

Frequencies are in Hz and rad/s, decay rates in 1/s, times in s. Undamped mode shapes are
mass-normalised (VᵀMV = I). A damped mode shape u is scaled so that its projection on its
dominant undamped mode is 1 (real), which makes it directly comparable to the paper's
V + iW (eqs. 15–17).

Undamped modes never come from eigenvalues of the assembled C: C = Gᵀ k G is handled through
its factor W = k^½ G L⁻ᵀ (M = L Lᵀ), whose singular values are the ω and whose numerical rank
gives the rigid-body count, without squaring the condition number (see
:func:`rigid_threshold`, :func:`_sparse_undamped`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, ClassVar, Literal

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg.lapack import dgeev, dgemqrt, dgeqrf, dpbtrf, dpbtrs, dtrtri

from .assembly import ElementOperator, SystemMatrices, assemble
from .model import FloatArray, Machine, ModelError
from .pairing import mode_numbers
from .progress import Progress, report
from .results import NUMBER, Result, about

Method = Literal["exact", "paper"]
Solver = Literal["auto", "dense", "sparse"]

#: Shift-invert shift of the sparse undamped solver, as a fraction of the largest diagonal
#: ratio C_ii/M_ii (rad²/s²): below the ω² of interest, so the wanted eigenvalues are well
#: separated after inversion. Rigid modes are not decided with it (see :func:`rigid_threshold`).
SHIFT_FRACTION = 1e-13
#: A rigid-body mode whose modal damping is below this fraction of the largest modal
#: damping is free (undamped, decoupled) and is removed exactly before the damped analysis.
FREE_RIGID_TOL = 1e-9
#: Two squared frequencies closer than this fraction of the largest count as equal in D (eq. 16).
EQUAL_FREQ_TOL = 1e-9
#: ``solver="auto"`` goes sparse from this many DOF when at most a third of the modes are
#: wanted (measured crossover on a chain: ~100 DOF for the lowest 20).
SPARSE_MIN_DOF = 120
#: A projected damped root is accepted when one more enrichment of the basis moves it by at
#: most this fraction of |p|; the root kept is the enriched one, whose error is a small
#: fraction of that change (the tests ask 1e-8…1e-9 of the dense and mpmath roots).
ROOT_TOL = 1e-9
#: ... and when its pair's normwise backward error (:func:`backward_errors`) is at most this:
#: rounding gives ~1e-15…1e-12 on the chains; a shape wrong by δ in its stiff directions ~δ.
RESIDUAL_TOL = 1e-10
#: Rounds of inverse iteration on the roots that still move, before the Arnoldi fallback.
REFINE_ROUNDS = 3
#: ... except that in the first NEAR_ROUNDS rounds a root that moved by at most this
#: fraction of |p| gets one more preconditioned residual instead (a solve with the factor at
#: hand, not an LU of Q(p)): one such step took the 300-body chain's last roots from 5e-10
#: to 6e-11 in backward error; the heavily damped 60-body chain's need two.
NEAR_TOL = 1e-8
NEAR_ROUNDS = 2
SETTLING_LN = math.log(100.0)  # settling to 1 % amplitude: t = ln(100) / α

ComplexArray = np.ndarray[Any, np.dtype[np.complex128]]
IntArray = np.ndarray[Any, np.dtype[np.intp]]


@dataclass(frozen=True, eq=False)
class ModalResult:
    """Undamped and damped modes of a machine, as arrays (see :meth:`to_dict` for JSON).

    omega: (K,) undamped circular frequencies, rad/s, ascending, exactly 0 for rigid modes.
    shapes: (n, K) mass-normalised shapes. energy: (n, K) kinetic-energy share per DOF.
    eigenvalues: (m,) damped roots p (1/s), one per conjugate pair (Im p ≥ 0), ascending by
    natural_omega (rad/s). damped_shapes: (n, m) complex shapes; damped_energy: (n, m) share
    of Re(ūᵢ (M u)ᵢ) per DOF.

    Mode numbers: undamped mode j (0-based) is mode j + 1 (ascending ω, rigid modes first,
    marked by ``rigid``); damped_numbers: (m,) the number of the undamped mode each damped
    root belongs to (:func:`app.dynamics.pairing.mode_numbers`). Every table and chart
    shows these numbers.

    The energy shares and the mode numbers are computed from ``mass`` (M, n × n, dense or
    sparse) when first read, so an analysis that needs only the roots and shapes skips
    them.
    """

    method: Method
    dof_labels: list[str]
    body_names: list[str]
    omega: FloatArray
    rigid: np.ndarray[Any, np.dtype[np.bool_]]
    shapes: FloatArray
    eigenvalues: ComplexArray
    natural_omega: FloatArray
    damped_shapes: ComplexArray
    solver: Literal["dense", "sparse"]
    mass: Any = field(repr=False)
    #: the sparse exact path's check of its damped roots (None on the other paths)
    check: DampedCheck | None = None

    @cached_property
    def energy(self) -> FloatArray:
        """(n, K) kinetic-energy share per DOF of each undamped mode, v_i (M v)_i."""
        return np.asarray(self.shapes * (self.mass @ self.shapes))

    @cached_property
    def damped_energy(self) -> FloatArray:
        """(n, m) share of Re(ūᵢ (M u)ᵢ) per DOF of each damped shape (columns sum to 1)."""
        U = self.damped_shapes
        e = np.real(np.conj(U) * (self.mass @ U))
        total = e.sum(axis=0)
        return np.asarray(e / np.where(total > 0, total, 1.0))

    @cached_property
    def damped_numbers(self) -> list[int]:
        """(m,) the mode number of each damped root (:func:`mode_numbers`)."""
        return mode_numbers(
            self.shapes, self.rigid, self.omega, self.mass, self.damped_shapes, self.natural_omega
        )

    @property
    def numbers(self) -> list[int]:
        """The mode number of each undamped mode: 1 … K."""
        return list(range(1, self.omega.size + 1))

    @property
    def frequencies_hz(self) -> FloatArray:
        return self.omega / (2.0 * math.pi)

    @property
    def rigid_body_modes(self) -> int:
        return int(np.count_nonzero(self.rigid))

    @property
    def decay_rates(self) -> FloatArray:
        """α = −Re p, 1/s."""
        return np.asarray(-self.eigenvalues.real)

    @property
    def damping_ratios(self) -> FloatArray:
        """ζ = α / ω_n (the paper's σ_r)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.natural_omega > 0, self.decay_rates / self.natural_omega, 1.0)

    @property
    def settling_times(self) -> FloatArray:
        """Time to decay to 1 % amplitude, ln(100)/α, s (inf when undamped)."""
        with np.errstate(divide="ignore"):
            return np.where(self.decay_rates > 0, SETTLING_LN / self.decay_rates, np.inf)

    def to_dict(self) -> dict[str, Any]:
        """The modal JSON document (:class:`ModalDocument`)."""
        return self.document().to_dict()

    def document(self) -> ModalDocument:
        """The modal document: every mode as a record (all numbers finite; an infinite
        settling time is None)."""
        labels = self.dof_labels
        nb = len(self.body_names)
        by_body = self.energy.reshape(nb, 6, -1).sum(axis=1)
        freq = self.frequencies_hz
        modes = []
        for j in range(self.omega.size):
            e = self.energy[:, j]
            modes.append(
                Mode(
                    number=j + 1,
                    index=j + 1,
                    frequency_hz=float(freq[j]),
                    omega_rad_s=float(self.omega[j]),
                    rigid_body=bool(self.rigid[j]),
                    shape=self.shapes[:, j].tolist(),
                    dominant_dof=labels[int(np.argmax(e))],
                    energy_by_body=dict(zip(self.body_names, by_body[:, j].tolist(), strict=True)),
                    energy_by_dof=dict(zip(labels, e.tolist(), strict=True)),
                    free_motion=free_motion(labels[int(np.argmax(e))]) if self.rigid[j] else None,
                )
            )
        return ModalDocument(
            method=self.method,
            solver=self.solver,
            dof_labels=labels,
            rigid_body_modes=self.rigid_body_modes,
            modes=modes,
            damped_modes=self._damped_modes(),
        )

    def _damped_modes(self) -> list[DampedMode]:
        labels = self.dof_labels
        damped = []
        zeta, alpha, settle = self.damping_ratios, self.decay_rates, self.settling_times
        dom = np.argmax(self.damped_energy, axis=0) if self.eigenvalues.size else []
        for j, p in enumerate(self.eigenvalues):
            u = self.damped_shapes[:, j]
            number = self.damped_numbers[j]
            damped.append(
                DampedMode(
                    number=number,
                    rigid_body=bool(number <= self.rigid.size and self.rigid[number - 1]),
                    index=j + 1,
                    kind="oscillatory" if p.imag > 0 else "overdamped",
                    eigenvalue_real=float(p.real),
                    eigenvalue_imag=float(p.imag),
                    natural_frequency_hz=float(self.natural_omega[j] / (2 * math.pi)),
                    damped_frequency_hz=float(p.imag / (2 * math.pi)),
                    damping_ratio=float(zeta[j]),
                    decay_rate_per_s=float(alpha[j]),
                    settling_time_s=float(settle[j]) if math.isfinite(settle[j]) else None,
                    dominant_dof=labels[int(dom[j])],
                    shape_real=u.real.tolist(),
                    shape_imag=u.imag.tolist(),
                )
            )
        return damped


def free_motion(dof_label: str) -> str:
    """Why a rigid-body mode is free, by the DOF that moves most ('motor.rz'): 'motor.rz:
    no element resists rotation about z'."""
    axis = dof_label.rsplit(".", 1)[1]
    motion = f"rotation about {axis[1]}" if axis.startswith("r") else f"translation along {axis}"
    return f"{dof_label}: no element resists {motion}"


@dataclass(frozen=True)
class Mode(Result):
    """One undamped mode in the modal document."""

    #: documents stored before free_motion existed lack it
    OPTIONAL_KEYS: ClassVar[tuple[str, ...]] = ("free_motion",)

    number: int = field(metadata=about(NUMBER))
    index: int = field(metadata=about("the same as number (kept for older clients)"))
    frequency_hz: float = field(metadata=about("natural frequency, Hz (exactly 0 if rigid-body)"))
    omega_rad_s: float = field(metadata=about("natural circular frequency, rad/s"))
    rigid_body: bool
    shape: list[float] = field(metadata=about("mass-normalised shape, by dof_labels (m, rad)"))
    dominant_dof: str
    energy_by_body: dict[str, float] = field(metadata=about("kinetic-energy share by body"))
    energy_by_dof: dict[str, float] = field(metadata=about("kinetic-energy share by DOF"))
    free_motion: str | None = field(
        default=None,
        metadata=about(
            "a rigid-body mode's cause, by the DOF that moves most: 'motor.rz: no element "
            "resists rotation about z' (elements are translational springs unless they "
            "carry rotational_stiffness); null for an elastic mode"
        ),
    )


@dataclass(frozen=True)
class DampedMode(Result):
    """One damped root p (one per conjugate pair, Im p ≥ 0) and its complex shape."""

    number: int = field(metadata=about(f"{NUMBER}; here the mode this damped root belongs to"))
    rigid_body: bool = field(metadata=about("the root belongs to a (damped) rigid-body mode"))
    index: int = field(metadata=about("position in damped_modes, 1-based (ascending |p|)"))
    kind: Literal["oscillatory", "overdamped"]
    eigenvalue_real: float = field(metadata=about("Re p, 1/s"))
    eigenvalue_imag: float = field(metadata=about("Im p, rad/s"))
    natural_frequency_hz: float = field(metadata=about("|p| / 2π, Hz"))
    damped_frequency_hz: float = field(metadata=about("Im p / 2π, Hz"))
    damping_ratio: float = field(metadata=about("−Re p / |p|"))
    decay_rate_per_s: float = field(metadata=about("α = −Re p, 1/s"))
    settling_time_s: float | None = field(metadata=about("ln(100)/α, s; null when undamped"))
    dominant_dof: str
    shape_real: list[float]
    shape_imag: list[float]


@dataclass(frozen=True)
class ModalDocument(Result):
    """The modal JSON document of a :class:`ModalResult`: its undamped and damped modes."""

    method: Method
    solver: Literal["dense", "sparse"]
    dof_labels: list[str]
    rigid_body_modes: int
    modes: list[Mode]
    damped_modes: list[DampedMode]


# ---------------------------------------------------------------------------


def _normalise_damped(z: ComplexArray) -> ComplexArray:
    """Scale each column so its largest (modal) component is exactly 1."""
    j = np.argmax(np.abs(z), axis=0)
    return np.asarray(z / z[j, np.arange(z.shape[1])])


def exact_dense(
    B: FloatArray, lam: FloatArray, V: FloatArray, rigid: np.ndarray[Any, np.dtype[np.bool_]]
) -> tuple[ComplexArray, FloatArray, ComplexArray]:
    """Exact damped roots and shapes, dense, in the (complete) undamped modal basis.

    In modal coordinates the problem is (p² I + p VᵀBV + Λ) z = 0, the same eigenproblem
    as eq. 12 because V is a complete basis. Free rigid-body modes (no stiffness and no
    damping act on them) decouple exactly (their roots are a defective double zero) and are
    removed; damped rigid-body modes stay and give simple zero roots, which are dropped.
    """
    Bm = V.T @ (B @ V)  # modal damping, all modes
    Bm = 0.5 * (Bm + Bm.T)
    elastic = np.flatnonzero(~rigid)
    basis, Bt, lam_k = V[:, elastic], Bm[np.ix_(elastic, elastic)], lam[elastic]
    n_zero = 0
    rig = np.flatnonzero(rigid)
    if rig.size:
        s, U = np.linalg.eigh(Bm[np.ix_(rig, rig)])
        damped_rigid = s > FREE_RIGID_TOL * max(float(np.max(np.abs(np.diag(Bm)))), 1e-300)
        n_zero = int(np.count_nonzero(damped_rigid))
        if n_zero:  # the damped rigid directions join the basis (modal coordinates T)
            T = np.zeros((V.shape[1], elastic.size + n_zero))
            T[elastic, np.arange(elastic.size)] = 1.0
            T[rig, elastic.size :] = U[:, damped_rigid]
            basis, Bt = V @ T, T.T @ Bm @ T
            lam_k = np.concatenate([lam_k, np.zeros(n_zero)])
    m = basis.shape[1]
    if m == 0:
        return np.zeros(0, complex), np.zeros(0), np.zeros((V.shape[0], 0), complex)
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -np.diag(lam_k)
    A[m:, m:] = -Bt
    p, Z = _upper_eig(A, m)
    if n_zero:
        keep = np.ones(p.size, dtype=bool)
        keep[np.argsort(np.abs(p))[:n_zero]] = False
        p, Z = p[keep], Z[:, keep]
    return p, np.abs(p), basis @ _normalise_damped(Z)


def _upper_eig(A: FloatArray, rows: int) -> tuple[ComplexArray, ComplexArray]:
    """Eigenvalues of real A with Im p ≥ 0 (one per conjugate pair, and the real ones) and
    the first ``rows`` rows of their eigenvectors, by LAPACK's dgeev (A is overwritten)."""
    wr, wi, _, vr, info = dgeev(A, compute_vl=0, overwrite_a=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeev did not converge (info {info})")
    # dgeev stores a pair p, p̄ (Im p > 0 first) as the columns Re v, Im v
    sel = np.flatnonzero(wi >= 0)
    Z = vr[:rows, sel].astype(complex)
    pair = wi[sel] > 0
    Z[:, pair] += 1j * vr[:rows, sel[pair] + 1]
    return wr[sel] + 1j * wi[sel], Z


def _paper_dense(
    M: FloatArray,
    B: FloatArray,
    lam: FloatArray,
    V: FloatArray,
    rigid: np.ndarray[Any, np.dtype[np.bool_]],
) -> tuple[ComplexArray, FloatArray, ComplexArray]:
    """The paper's approximation (eqs. 15–17): α_r = ½ k_rr, W = V D, p_r = −α_r ± iβ_r."""
    K = np.linalg.solve(V.T @ M @ V, V.T @ B @ V)
    w = np.sqrt(np.where(rigid, 0.0, np.maximum(lam, 0.0)))
    w2 = w * w
    diff = w2[None, :] - w2[:, None]  # (i, k): ω_k² − ω_i²
    equal = np.abs(diff) <= EQUAL_FREQ_TOL * max(float(np.max(w2)), 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        D = np.where(equal, 0.0, K * w[None, :] / np.where(equal, 1.0, diff))
    W = V @ D
    el = np.flatnonzero(~rigid)
    alpha = 0.5 * np.diag(K)[el]
    beta = np.sqrt(np.maximum(w2[el] - alpha**2, 0.0))
    return -alpha + 1j * beta, w[el], V[:, el] + 1j * W[:, el]


def rigid_threshold(op: ElementOperator) -> float:
    """Largest singular value of W = k^½ G L⁻ᵀ (rad/s) that is a rounding-level zero.

    A computed σ of an exact null vector is bounded by (i) the rounding of W's entries, each
    a sum of at most six products: ≤ 7 eps ‖ |k^½G| |L⁻ᵀ| ‖_F (row scaling by k^½ and the
    choice of L⁻ᵀ, a nonsingular right factor, leave the rank of G unchanged), plus (ii) the
    backward error of a Householder SVD (or of the Ritz vectors' residual on the sparse
    path), a modest multiple of n eps ‖W‖₂ ≤ n eps ‖ |k^½G| |L⁻ᵀ| ‖_F. So n eps times that
    norm (n ≥ 7) separates rounding from any real frequency: a real ω this small would be
    below 1e-12 of the highest for n up to a few thousand DOF, unresolvable in double
    precision from any formulation, and is reported as rigid.
    """
    return float(max(op.n_dof, 7) * np.finfo(float).eps * op.factor_error_scale)


def _dense_undamped(op: ElementOperator) -> tuple[FloatArray, FloatArray]:
    """All ω (rad/s, ascending) and mass-normalised shapes, from the SVD of the factor W."""
    n = op.n_dof
    W = op.stiffness_factor(sparse=False)
    if W.shape[0] < n:  # zero rows change no singular value and give a square SVD
        W = np.vstack([W, np.zeros((n - W.shape[0], n))])
    _, sig, Yt = np.linalg.svd(W, full_matrices=False)
    return sig[::-1].copy(), _apply_blocks(op.L_inv_T, Yt[::-1].T)


def _apply_blocks(blocks: FloatArray, X: FloatArray) -> FloatArray:
    """Block-diagonal (N, 6, 6) matrix times X (6N × m)."""
    nb = blocks.shape[0]
    out = np.matmul(blocks, X.reshape(nb, 6, -1))
    return np.asarray(out.reshape(6 * nb, -1), dtype=float)


def _orthonormal(Y: FloatArray) -> FloatArray:
    """An orthonormal basis of span(Y), by Householder QR of the unit-normalised columns in
    order; a column within 1e-10 of the span of those before it adds nothing and is
    dropped (:func:`_householder_basis`). Unpivoted: LAPACK's blocked dgeqrf, several
    times faster than the pivoted dgeqp3, which is kept for more columns than rows."""
    Y = _unit_columns(Y)
    if Y.shape[1] > Y.shape[0]:
        Q, R, _ = sla.qr(Y, mode="economic", pivoting=True)
        d = np.abs(np.diag(R))
        return np.asarray(Q[:, d > 1e-10 * d[0]])
    return _householder_basis(Y)[0]


def _unit_columns(Y: FloatArray) -> FloatArray:
    """The nonzero columns of Y, each scaled to norm 1."""
    norms = np.sqrt(np.einsum("ij,ij->j", Y, Y))
    if not np.all(norms > 0):
        Y, norms = Y[:, norms > 0], norms[norms > 0]
    return np.asarray(Y * (1.0 / norms))


#: Householder reflectors acting on rows o onwards, in LAPACK's compact WY form I − V T Vᵀ
#: (:func:`_qrt`): (row offset o, V below the diagonal, T).
Block = tuple[int, FloatArray, FloatArray]


def _householder_basis(Y: FloatArray) -> tuple[FloatArray, Block]:
    """Q of the Householder QR of Y (n × r, r ≤ n, columns of norm ≤ 1) without the
    columns whose |R_jj| ≤ 1e-10: the QR is redone without them (their Q column is
    rounding noise, and later columns may lean on it). Also its reflectors (row offset
    0), which apply as two matrix products, measured 2–3× faster than dormqr here."""
    if Y.shape[1] == 0:
        return Y, (0, Y, np.zeros((0, 0)))
    qr, T = _qrt(Y)
    for _ in range(2):
        keep = np.abs(np.diag(qr)) > 1e-10
        if keep.all():
            break
        if not keep.any():
            return Y[:, :0], (0, Y[:, :0], np.zeros((0, 0)))
        Y = Y[:, keep]
        qr, T = _qrt(Y)
    return _q_of(qr, T), (0, qr, T)


def _q_of(qr: FloatArray, T: FloatArray) -> FloatArray:
    """The first k columns of Q from :func:`_qrt`'s output (m × k): Q [I; 0] = [I; 0] −
    V T V₁ᵀ (V₁ the top k × k of V), one matrix product; dgemqrt applied to [I; 0] also
    multiplies its zero rows (twice the work)."""
    k = qr.shape[1]
    V = np.tril(qr, -1)
    V[np.arange(k), np.arange(k)] = 1.0
    Q = V @ (-(T @ V[:k].T))
    Q[np.arange(k), np.arange(k)] += 1.0
    return np.asarray(Q)


def _qrt(Y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Householder QR of Y (m × k, k ≤ m) in LAPACK's compact WY form: R on and above the
    diagonal, the reflectors V below it (unit diagonal implied), and T (k × k, upper
    triangular) with Q = I − V T Vᵀ. By dgeqrf and :func:`_t_factor`: measured faster
    than dgeqrt (36000 × 20: 4 ms against 7–10 ms)."""
    qr, tau = _qr_tau(Y)
    return qr, _t_factor(qr, tau)


def _qr_tau(Y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """dgeqrf of Y (m × k, k ≤ m): R and the reflectors V in one array, and their τ."""
    if Y.shape[1] == 0:
        return np.array(Y, order="F"), np.zeros(0)
    qr, tau, _, info = dgeqrf(Y)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeqrf failed (info {info})")
    return np.asarray(qr), np.asarray(tau)


def _t_factor(qr: FloatArray, tau: FloatArray) -> FloatArray:
    """T of Q = I − V T Vᵀ for dgeqrf's reflectors (k × k, upper triangular), from the
    inner products VᵀV (one matrix product): T⁻¹ = diag(1/τ) + the strict upper triangle
    of VᵀV (Joffrain et al., "Accumulating Householder transformations, revisited",
    2006), one triangular inverse; dlarft's recurrence when some τ = 0."""
    k = tau.size
    top = np.tril(qr[:k], -1) + np.eye(k)
    S = top.T @ top + qr[k:].T @ qr[k:]
    if np.all(tau != 0):
        T, info = dtrtri(np.triu(S, 1) + np.diag(1.0 / tau))
        if info == 0:
            return np.asarray(T)
    T = np.zeros((k, k))
    for i in range(k):  # a reflector with τ = 0 is the identity
        T[i, i] = tau[i]
        T[:i, i] = -tau[i] * (T[:i, :i] @ S[:i, i])
    return T


def _apply_q(blocks: tuple[Block, ...], X: FloatArray, transpose: bool) -> FloatArray:
    """Q X or Qᵀ X for Q = Q₁ Q₂ … kept as blocks of Householder reflectors, block j
    (row offset o, V, T) acting on rows o onwards (X is overwritten)."""
    order = blocks if transpose else blocks[::-1]
    for off, V, T in order:
        if T.size:
            X[off:] = dgemqrt(V, T, X[off:], trans="T" if transpose else "N")[0]
    return X


@dataclass(frozen=True)
class _Factored:
    """A projection basis and the QR of its stiffness image, kept for extension: Y (n × r)
    orthonormal in Lᵀ coordinates (not stored), Y = Q_Y [I; 0], and W Y = Q_W R (R: r × r,
    rad/s).
    Both Q are kept as Householder reflectors (``y_blocks``, ``w_blocks``), one block per
    extension, so that extending Y costs Qᵀ applied to the new columns only; a W block
    holds τ in place of T (:func:`_t_factor` forms T when an extension applies it). Without
    blocks (a basis not much taller than wide), R is W Y itself and nothing is reused.
    ``phys``: L⁻ᵀ Y, the basis in physical coordinates (n × r, M-orthonormal), as the
    column blocks of its extensions (joining them would copy it at each one);
    ``damping``: Yᵀ L⁻¹ B L⁻ᵀ Y (r × r, 1/s), when the basis is for the damped problem."""

    phys: tuple[FloatArray, ...]
    R: FloatArray
    y_blocks: tuple[Block, ...] | None
    w_blocks: tuple[Block, ...] | None
    damping: FloatArray | None = None


def _factored_basis(op: ElementOperator, X: FloatArray, B: Any = None) -> _Factored:
    """The orthonormal basis of span(LᵀX) (X: n × r, physical; :func:`_orthonormal`)
    with the QR of its image under W, and with B given its projected damping."""
    Z = _unit_columns(_apply_blocks(op.mass_factor_t, X))
    none = np.zeros((0, 0))
    empty = _Factored((), none, None, None, None if B is None else none)
    if Z.shape[1] > Z.shape[0] // 2:
        return _with_image(op, empty, _orthonormal(Z), B)
    Y, block = _householder_basis(Z)
    return _with_image(op, replace(empty, y_blocks=(block,), w_blocks=()), Y, B)


def _with_image(op: ElementOperator, f: _Factored, Y2: FloatArray, B: Any) -> _Factored:
    """f with the orthonormal columns Y2 appended (f.y_blocks already holding them): the R
    factor of W [Y, Y2] is [[R₁₁, R₁₂], [0, R₂₂]], [R₁₂; ·] = Q_Wᵀ W Y2 and R₂₂ the R of
    the rows below r₁, so R₁₁ and its reflectors are not recomputed; the damping likewise
    gains only its new rows and columns."""
    W = op.stiffness_factor(sparse=True)
    X2 = _apply_blocks(op.L_inv_T, Y2)
    phys = (*f.phys, X2)
    r1, r = f.R.shape[1], f.R.shape[1] + Y2.shape[1]
    damping = None if f.damping is None else _damping_extended(B, f.phys, X2, f.damping)
    P = np.asarray(W @ Y2)
    if f.w_blocks is None or W.shape[0] <= 2 * r:  # R is W Y itself
        return _Factored(phys, np.hstack([_plain_image(op, f), P]), None, None, damping)
    # the image's T only when a later extension applies its reflectors (often none does),
    # then kept in place of τ (a block holds τ, 1-D, until then)
    blocks = tuple((o, V, _t_factor(V, t) if t.ndim == 1 else t) for o, V, t in f.w_blocks)
    P = _apply_q(blocks, P, transpose=True)
    qr, tau = _qr_tau(P[r1:])
    R = np.zeros((r, r))
    R[:r1, :r1], R[:r1, r1:] = f.R, P[:r1]
    R[r1:, r1:] = np.triu(qr[: Y2.shape[1]])
    return _Factored(phys, R, f.y_blocks, (*blocks, (r1, qr, tau)), damping)


def _plain_image(op: ElementOperator, f: _Factored) -> FloatArray:
    """W Y of f (3E × r): f.R itself when f keeps no reflectors, else W L^T phys."""
    if f.w_blocks is None or not f.phys:
        return f.R if f.R.size else np.zeros((op.stiffness_factor(sparse=True).shape[0], 0))
    Y = _apply_blocks(op.mass_factor_t, np.hstack(f.phys))
    return np.asarray(op.stiffness_factor(sparse=True) @ Y)


def _damping_extended(
    B: Any, X: tuple[FloatArray, ...], X2: FloatArray, D: FloatArray
) -> FloatArray:
    """[X, X2]ᵀ B [X, X2] (1/s for M-orthonormal columns) from D = XᵀBX (X as column
    blocks): only the new rows and columns."""
    BX2 = np.asarray(B @ X2)
    D12 = np.vstack([Xb.T @ BX2 for Xb in X]) if X else np.zeros((0, X2.shape[1]))
    D22 = X2.T @ BX2
    return np.block([[D, D12], [D12.T, 0.5 * (D22 + D22.T)]])


def _extended(op: ElementOperator, f: _Factored, X: FloatArray, B: Any) -> _Factored:
    """f extended by span(LᵀX) (X: n × c, physical) as one Householder QR of
    [Y, unit-normalised LᵀX] would extend it, a column within 1e-10 of the span of those
    before it dropped: the new columns' Q_Yᵀ image, the QR of its rows below r and that Q
    mapped back. Block Gram–Schmidt against Y was measured to lose orthogonality (the
    remainder's R⁻¹ magnifies the rounding left along Y, 1e-7 on the 30-body chain)."""
    Z = _unit_columns(_apply_blocks(op.mass_factor_t, X))
    r, n = f.R.shape[1], Z.shape[0]
    if f.y_blocks is None or r + Z.shape[1] > n // 2:
        return _factored_basis(op, np.hstack([*f.phys, _apply_blocks(op.L_inv_T, Z)]), B)
    C = _apply_q(f.y_blocks, Z, transpose=True)[r:]
    # a column within 1e-10 of span(Y) alone would be dropped by the QR: leave it out
    # before, so that the QR is not redone for it
    C = C[:, np.sqrt(np.einsum("ij,ij->j", C, C)) > 1e-10]
    Q2, (_, V, T) = _householder_basis(C)
    Y2 = np.zeros((n, Q2.shape[1]), order="F")
    Y2[r:] = Q2
    Y2 = _apply_q(f.y_blocks, Y2, transpose=False)
    return _with_image(op, replace(f, y_blocks=(*f.y_blocks, (r, V, T))), Y2, B)


def _phys_times(f: _Factored, G: FloatArray) -> FloatArray:
    """L⁻ᵀ Y G (n × c) for G (r × c), block by block."""
    out, row = np.zeros((0, G.shape[1])), 0
    for Xb in f.phys:
        part = Xb @ G[row : row + Xb.shape[1]]
        out = part if row == 0 else out + part
        row += Xb.shape[1]
    return out


def _ritz(f: _Factored) -> tuple[FloatArray, FloatArray]:
    """Rayleigh–Ritz of the undamped problem on span(L⁻ᵀY): the Ritz ω (rad/s, descending)
    are the singular values of W Y, those of its R factor (a fraction of a full SVD's
    cost), and with their right singular vectors Z (r × r, columns) Φ = L⁻ᵀ Y Z are the
    M-orthonormal Ritz vectors."""
    P = f.R
    if P.shape[0] < P.shape[1]:  # zero rows: a square SVD with the same singular values
        P = np.vstack([P, np.zeros((P.shape[1] - P.shape[0], P.shape[1]))])
    _, sig, Zt = np.linalg.svd(P, full_matrices=False)
    return sig, Zt.T


@dataclass(frozen=True)
class _SparseBasis:
    """The sparse undamped solution and what the damped projection reuses: ``sig`` (k,) Ritz
    ω (rad/s), ``shapes`` (n × k, mass-normalised), ``lu`` the factor of C + sM (banded
    Cholesky or SuperLU, :func:`_factorised`)."""

    sig: FloatArray
    shapes: FloatArray
    lu: Any
    #: the factored basis of span(shapes) with its projected damping, when the Rayleigh–Ritz
    #: was on the Lanczos vectors alone: the damped projection extends it
    factored: _Factored | None = None


def _sparse_undamped(mats: SystemMatrices, k: int) -> _SparseBasis:
    """Lowest k ω (rad/s, ascending) and mass-normalised shapes of a sparse machine.

    1. Shift-invert Lanczos (ARPACK) at −s, s = SHIFT_FRACTION·max C_ii/M_ii, on the
       symmetric Lᵀ(C + sM)⁻¹L (coordinates y = Lᵀu, M = LLᵀ: ARPACK's standard mode,
       whose inner products need no M products, 2 ms less at 1800 DOF than its generalised
       mode on (C, M)), then one step of subspace iteration X = (C + sM)⁻¹M L⁻ᵀY, which
       takes out the ~eps of the stiffest modes that Lanczos vectors keep: a basis X of the
       lowest modes (rigid modes and soft modes alike map near 1/s).
    2. Completion: Lanczos from one start vector may miss copies of a multiple eigenvalue
       (a null space of several free spins). Random vectors, M-orthogonal to X, get two
       steps of subspace iteration with (C + sM)⁻¹M, which amplifies any missed direction
       below s by ≥ (λ_{k+1}/s)² ≫ 1/eps: first a probe of PROBE_VECTORS, which shows any
       missed direction (step 3's test); only then the full block of k, so that no
       multiplicity up to k is missed.
    3. Rayleigh–Ritz on the factor: with Y an orthonormal basis of LᵀX, the SVD of W Y
       (3E × k, dense and small) gives the Ritz ω directly and their vectors. ω² is never
       taken from C, so neither the ill-conditioned shifted solve nor squaring costs
       accuracy, and rigid modes are the singular values below :func:`rigid_threshold`,
       as on the dense path. When span(X₂) (the probe) holds a Ritz ω not above the
       largest of those (a direction X missed) or couples to span(X)
       (:func:`_completion_apart`), or X is not of full rank, the Rayleigh–Ritz is on
       Lᵀ[X, X₂] instead, X₂ the full block.
    """
    op = mats.operator
    n = op.n_dof
    C, M = mats.C, mats.M
    top = float(np.max(C.diagonal() / M.diagonal())) if n else 0.0
    shift = SHIFT_FRACTION * top if top > 0 else 1.0
    lu = _factorised(sp.csr_array(C + shift * M))
    L, Lt = op.mass_factor_csr
    # (C + sM)⁻¹ in the coordinates y = Lᵀu: symmetric, so Lanczos needs no M products
    opinv = spla.LinearOperator((n, n), matvec=lambda y: Lt @ lu.solve(L @ y), dtype=float)
    rng = np.random.default_rng(0)  # reproducible start vectors
    _, Y = spla.eigsh(opinv, k=k, which="LM", v0=rng.random(n))
    # one step of subspace iteration: Lanczos vectors keep ~eps of the stiffest modes, which
    # cost a stiff machine's Ritz ω digits (span 1.5e14: 8e-12 before the step, 1e-14 after)
    X = _lu_solve(lu, np.asarray(L @ Y))  # (C + sM)⁻¹M L⁻ᵀY, and M L⁻ᵀ = L
    extra = min(k, n - k)
    MX = np.asarray(M @ X)
    gram = X.T @ MX
    X2 = _completion(lu, mats, X, (MX, gram), rng, min(PROBE_VECTORS, extra))
    f = _factored_basis(op, X, mats.B)
    sig, Z = _ritz(f)
    reuse: _Factored | None = f
    top = float(np.max(sig, initial=0.0))
    if f.R.shape[1] < k or (X2.shape[1] and not _completion_apart(op, f, X2, top)):
        X2 = _completion(lu, mats, X, (MX, gram), rng, extra)
        f, reuse = _factored_basis(op, np.hstack([X, X2])), None
        sig, Z = _ritz(f)
    order = np.argsort(sig, kind="stable")[:k]
    return _SparseBasis(sig[order], _phys_times(f, Z[:, order]), lu, reuse)


#: Random vectors of the completion's first, probing block (:func:`_sparse_undamped`): a
#: direction the Lanczos vectors missed shows in any random block (its component is
#: amplified by (λ_{k+1}/s)² in two steps), so the full block of k is needed only when the
#: probe finds one
PROBE_VECTORS = 4


def _completion(
    lu: Any,
    mats: SystemMatrices,
    X: FloatArray,
    products: tuple[FloatArray, FloatArray],
    rng: np.random.Generator,
    c: int,
) -> FloatArray:
    """c random vectors M-orthogonal to X (n × k; ``products``: M X and XᵀM X) after two
    steps of subspace iteration with (C + sM)⁻¹M, orthonormalised between the steps (n × c;
    n × 0 for c = 0)."""
    n = X.shape[0]
    if c <= 0:
        return np.zeros((n, 0))
    MX, gram = products
    X2 = rng.standard_normal((n, c))
    for step in range(2):
        X2 = _lu_solve(lu, np.asarray(mats.M @ X2))
        X2 -= X @ np.linalg.solve(gram, MX.T @ X2)
        if step == 0:  # after the last step the Rayleigh–Ritz QR orthonormalises
            X2 = _q_of(*_qrt(X2))
    return X2


def _completion_apart(op: ElementOperator, f: _Factored, X2: FloatArray, top: float) -> bool:
    """Whether the Rayleigh–Ritz on span(f.phys) alone (the Lanczos vectors, M-orthonormal,
    largest Ritz ω ``top``, rad/s) gives the lowest Ritz pairs of span[f.phys, X2] (X2:
    n × c, the completion). With Y₂ an orthonormal basis of LᵀX₂ ⊥ span(Y) (Cholesky QR
    of the unit columns: a test needs no more), every Ritz ω² of span(X₂) (eigenvalues of
    (W Y₂)ᵀ W Y₂, from the factor as the Rayleigh–Ritz itself) must exceed top² by 2e-6
    of it beyond their rounding (20 eps of the largest; else X missed a direction), and
    the coupling ‖(W Y)ᵀ W Y₂‖₂, which would turn the Ritz vectors by about its ratio to
    the gap of ω², must be at most 1e-7 of that gap (their Rayleigh quotients then move
    by ~1e-14: X holds eigenvectors to rounding; a Lanczos run that resolved them less
    well fails this). Any doubt (Y₂ near rank-deficient) answers False: the caller then
    runs the Rayleigh–Ritz on both."""
    Y = _apply_blocks(op.mass_factor_t, np.hstack(f.phys))
    Z = _unit_columns(_apply_blocks(op.mass_factor_t, X2))
    Y2 = _unit_columns(Z - Y @ (Y.T @ Z))
    try:
        G = np.linalg.cholesky(Y2.T @ Y2)
    except np.linalg.LinAlgError:
        return False
    if not np.min(np.diag(G)) > 1e-4:
        return False
    W = op.stiffness_factor(sparse=True)
    P = np.asarray(W @ Y)
    P2 = sla.solve_triangular(G, np.asarray(W @ Y2).T, lower=True).T  # W Y₂ G⁻ᵀ
    q = np.linalg.eigvalsh(P2.T @ P2)
    gap = float(q[0]) - 20 * np.finfo(float).eps * float(q[-1]) - top * top * (1.0 + 2e-6)
    return bool(gap > 0 and np.linalg.norm(P.T @ P2, 2) <= 1e-7 * gap)


#: C + sM is factorised by banded Cholesky (LAPACK dpbtrf) when its band, stored as
#: (kd + 1) × n, holds at most this many times its nonzeros (a chain: 1.6), else by SuperLU
BAND_FILL = 4.0


@dataclass(frozen=True)
class _BandedCholesky:
    """Cholesky factor of a symmetric positive definite band matrix, LAPACK's upper band
    storage ((kd + 1) × n, from dpbtrf); ``solve`` as SuperLU's (dpbtrs). On a chain
    (kd = 11) it factorises ~10× and solves one vector ~4× faster than SuperLU, whose
    per-call cost dominated the shift-invert Lanczos."""

    factor: FloatArray

    def solve(self, b: FloatArray) -> FloatArray:
        """A⁻¹ b for b (n,) or (n × c)."""
        x, info = dpbtrs(self.factor, b)
        if info != 0:
            raise np.linalg.LinAlgError(f"dpbtrs failed (info {info})")
        return np.asarray(x)


def _factorised(A: Any) -> Any:
    """A factor of the symmetric positive definite A (CSR, n × n) with ``solve``: banded
    Cholesky when A is banded enough in its own order (:data:`BAND_FILL`) and dpbtrf
    succeeds, else SuperLU with its default column order (a symmetric minimum-degree order
    was measured 7 % faster at 1000 bodies but 4 % slower at 4000). Only A's upper
    triangle enters the banded factor (A is symmetric)."""
    n = A.shape[0]
    rows = np.repeat(np.arange(n), np.diff(A.indptr))
    upper = A.indices >= rows
    kd = int(np.max(A.indices[upper] - rows[upper], initial=0))
    if (kd + 1) * n <= BAND_FILL * A.nnz:
        band = np.zeros((kd + 1, n))
        band[kd + rows[upper] - A.indices[upper], A.indices[upper]] = A.data[upper]
        factor, info = dpbtrf(band, overwrite_ab=1)
        if info == 0:
            return _BandedCholesky(np.asarray(factor))
    return spla.splu(sp.csc_array(A))


def undamped_modes(
    mats: SystemMatrices, k: int | None = None
) -> tuple[FloatArray, FloatArray, np.ndarray[Any, np.dtype[np.bool_]]]:
    """Undamped ω (rad/s, ascending, exactly 0 for rigid modes), mass-normalised shapes
    (n × K) and the rigid mask, from the stiffness factor. Dense matrices give all n modes;
    sparse ones the lowest ``k`` (required)."""
    if not mats.sparse:
        return dense_undamped_modes(mats.operator)
    if k is None:
        raise ValueError("the sparse solver needs the number of modes k")
    basis = _sparse_undamped(mats, k)
    return _from_factor(mats.operator, basis.sig, basis.shapes)


def dense_undamped_modes(
    op: ElementOperator,
) -> tuple[FloatArray, FloatArray, np.ndarray[Any, np.dtype[np.bool_]]]:
    """All undamped modes from the element operator alone (dense SVD of its factor): ω
    (rad/s, ascending, exactly 0 for rigid modes), mass-normalised shapes and the rigid
    mask. Identification calls it with scaled stiffnesses."""
    sig, V = _dense_undamped(op)
    return _from_factor(op, sig, V)


def _from_factor(
    op: ElementOperator, sig: FloatArray, V: FloatArray
) -> tuple[FloatArray, FloatArray, np.ndarray[Any, np.dtype[np.bool_]]]:
    rigid = sig <= rigid_threshold(op)
    # Rayleigh quotient on the factor, ω = ‖k^½ G v‖ (v mass-normalised): a singular value
    # carries an absolute error ~eps·ω_max, the quotient one quadratic in the shape's error
    # (G v takes differences of the stored shape, exact to rounding of each term)
    quotient = np.linalg.norm(op.stiff_displacements(V), axis=0)
    omega = np.where(rigid, 0.0, quotient)
    order = np.argsort(omega, kind="stable")
    return omega[order], V[:, order], rigid[order]


def _sparse_exact(
    mats: SystemMatrices,
    V: FloatArray,
    omega: FloatArray,
    rigid: np.ndarray[Any, np.dtype[np.bool_]],
) -> tuple[ComplexArray, FloatArray, ComplexArray]:
    """Lowest exact damped roots by shift-invert Arnoldi on the first-order pencil (the
    fallback of :func:`_sparse_projection`); shapes not yet scaled.

    A x = p E x with A = [[0, I], [−C, −B]], E = [[I, 0], [0, M]], x = [u, p u].
    """
    n = mats.M.shape[0]
    n_el = int(np.count_nonzero(~rigid))
    Vr = V[:, rigid]
    Brr = Vr.T @ (mats.B @ Vr)
    s = np.linalg.eigvalsh(0.5 * (Brr + Brr.T)) if Vr.shape[1] else np.zeros(0)
    scale = max(float(np.max(np.abs(np.einsum("ij,ij->j", V, mats.B @ V)))), 1e-300)
    n_free = int(np.count_nonzero(s <= FREE_RIGID_TOL * scale))
    n_drop = 2 * n_free + (Vr.shape[1] - n_free)
    k = min(2 * n_el + n_drop + 2, 2 * n - 2)
    eye = sp.identity(n, format="csc")
    A = sp.block_array([[None, eye], [-sp.csc_array(mats.C), -sp.csc_array(mats.B)]], format="csc")
    E = sp.block_array([[eye, None], [None, sp.csc_array(mats.M)]], format="csc")
    # real shift at the geometric mean of the lowest and highest wanted elastic ω: at least
    # that far from the (defective) zero roots of free rigid modes, which keeps A − σE well
    # conditioned; |p − σ|² ≈ |p|² + σ² orders roots by |p| as wanted; and the wanted 1/(p − σ)
    # span the square root of the range they span at a shift near the lowest, so ARPACK's
    # tolerance (relative to the largest) still resolves the highest wanted roots
    elastic = omega[~rigid]
    sigma = -math.sqrt(float(elastic.min() * elastic.max())) if elastic.size else -1.0
    v0 = np.random.default_rng(0).random(2 * n)  # reproducible start vector
    p, X = spla.eigs(A, k=k, M=E, sigma=sigma, which="LM", v0=v0, maxiter=ARNOLDI_MAXITER)
    order = np.argsort(np.abs(p))[n_drop:]
    p, X = p[order], X[:, order]
    p, X = _upper_half_plane(p, X)
    held = int(np.where(p.imag > 0, 2, 1).sum())
    p, _, U = _galerkin(mats, np.hstack([V, X[:n].real, X[:n].imag]))
    p, _, U = _lowest_roots(p, np.abs(p), U, held)
    return p, np.abs(p), U


def _sparse_damped(
    mats: SystemMatrices,
    basis: _SparseBasis,
    V: FloatArray,
    omega: FloatArray,
    rigid: np.ndarray[Any, np.dtype[np.bool_]],
) -> tuple[ComplexArray, FloatArray, ComplexArray, DampedCheck]:
    """Lowest exact damped roots of a sparse machine: the checked projection
    (:func:`_sparse_projection`), else :func:`_sparse_fallback`. Shapes scaled so that
    their projection on their dominant undamped mode is 1."""
    done = _sparse_projection(mats, basis, V, rigid)
    p, wn, U, check = _sparse_fallback(mats, V, omega, rigid) if done is None else done
    # projections on the undamped modes, (M V)ᵀU (M symmetric): one real sparse product
    z = np.asarray(mats.M @ V).T @ U
    j = np.argmax(np.abs(z), axis=0)
    return p, wn, np.asarray(U / z[j, np.arange(z.shape[1])]), check


#: ARPACK restarts before the Arnoldi fallback gives up (scipy's default, 10 n, ran 140 s
#: on a heavily damped 900-DOF chain before failing)
ARNOLDI_MAXITER = 1000
#: Up to this many DOF a failed Arnoldi fallback is answered by the dense exact solver
#: (about 7 s at 900 DOF, 43 s at 1500 on this machine); above it, a clear error.
DENSE_FALLBACK_DOF = 1000


def _sparse_fallback(
    mats: SystemMatrices,
    V: FloatArray,
    omega: FloatArray,
    rigid: np.ndarray[Any, np.dtype[np.bool_]],
) -> tuple[ComplexArray, FloatArray, ComplexArray, DampedCheck]:
    """The damped roots when the projection is refused: shift-invert Arnoldi when its pairs'
    backward errors pass RESIDUAL_TOL; else (it did not converge, or its roots are not
    accurate: heavily damped chains) the dense exact solver up to DENSE_FALLBACK_DOF, and
    above that a clear error, never inaccurate roots. Shapes not yet scaled."""
    n = mats.M.shape[0]
    try:
        p, wn, U = _sparse_exact(mats, V, omega, rigid)
        error = _max_error(mats, p, U)
        why = f"shift-invert Arnoldi's roots have a backward error of {error:.1e}"
    except spla.ArpackNoConvergence as err:
        error = math.inf
        why = (
            f"shift-invert Arnoldi stopped after {ARNOLDI_MAXITER} restarts with "
            f"{len(err.eigenvalues)} roots converged"
        )
    if error <= RESIDUAL_TOL:
        return p, wn, U, DampedCheck("arnoldi", error, 0.0, 0, 0)
    if n > DENSE_FALLBACK_DOF:
        raise ArithmeticError(
            f"the exact damped roots of this {n}-DOF machine did not converge (the "
            f"projection's check failed and {why}): ask for fewer modes, or method 'paper'"
        )
    dense = mats.dense()
    w, Vd, rig = undamped_modes(dense)
    p, wn, U = exact_dense(dense.B, w**2, Vd, rig)
    return p, wn, U, DampedCheck("dense", _max_error(mats, p, U), 0.0, 0, 0)


def _max_error(mats: SystemMatrices, p: ComplexArray, U: ComplexArray) -> float:
    """The largest normwise backward error of the pairs (dimensionless)."""
    return float(np.max(backward_errors(mats, p, U), initial=0.0))


@dataclass(frozen=True)
class DampedCheck:
    """How the sparse path's damped roots were obtained and checked.

    path: "projection" (the enlarged undamped basis and residual enrichments sufficed),
    "refined" (inverse iteration refined some roots), "arnoldi" (the shift-invert
    Arnoldi fallback) or "dense" (Arnoldi did not converge: the dense exact solver).
    max_residual: the largest normwise backward error of a returned pair,
    ‖(p²M + pB + C)u‖ / ((|p|²‖M‖₁ + |p|‖B‖₁ + ‖C‖₁)‖u‖) (dimensionless). max_change: the
    largest relative change |Δp|/|p| of a root on the last enrichment of the basis (the
    acceptance test, ≤ :data:`ROOT_TOL`). refined: inverse iterations run (one per root
    and round).
    basis: columns of the last projection basis.
    """

    path: Literal["projection", "refined", "arnoldi", "dense"]
    max_residual: float
    max_change: float
    refined: int
    basis: int


def backward_errors(
    mats: SystemMatrices,
    p: ComplexArray,
    U: ComplexArray,
    norms: tuple[float, float, float] | None = None,
) -> FloatArray:
    """Normwise backward error of each pair (p, u) of (p²M + pB + C)u = 0 (dimensionless):
    ‖Q(p)u‖₂ / ((|p|²‖M‖₁ + |p|‖B‖₁ + ‖C‖₁)‖u‖₂); ~eps for a pair exact to rounding.
    ``norms``: (‖M‖₁, ‖B‖₁, ‖C‖₁) when already known (:func:`pencil_norms`).

    Matrix norms, not ‖Cu‖: a low bending mode of a long chain has ‖Cu‖ ≈ ω²‖Mu‖, far below
    the rounding of C u itself (~eps ‖C‖‖u‖), so a residual relative to ‖Cu‖ has a floor
    of ~eps (ω_max/ω)² whatever the solver.
    """
    if p.size == 0:
        return np.zeros(0)
    nm, nb, nc = pencil_norms(mats) if norms is None else norms
    r = np.linalg.norm(_pencil_times(mats, p, U), axis=0)
    a = np.abs(p)
    scale = (a**2 * nm + a * nb + nc) * np.linalg.norm(U, axis=0)
    return np.asarray(r / np.where(scale > 0, scale, 1.0))


def pencil_norms(mats: SystemMatrices) -> tuple[float, float, float]:
    """(‖M‖₁, ‖B‖₁, ‖C‖₁), the largest absolute column sums (kg, N·s/m, N/m …)."""
    return (_norm_1(mats.M), _norm_1(mats.B), _norm_1(mats.C))


def _norm_1(A: Any) -> float:
    """‖A‖₁ of a dense or sparse matrix; a CSR one by one weighted count of its column
    indices (spla.norm builds |A| and sums it, ~1 ms at 1800 DOF)."""
    if isinstance(A, (sp.csr_array, sp.csr_matrix)) and A.has_canonical_format:
        sums = np.bincount(A.indices, weights=np.abs(A.data), minlength=A.shape[1])
        return float(sums.max(initial=0.0))
    return float(spla.norm(A, 1)) if sp.issparse(A) else float(np.linalg.norm(A, 1))


def _pencil_times(mats: SystemMatrices, p: ComplexArray, U: ComplexArray) -> ComplexArray:
    """Q(p_j) u_j for each column: (p²M + pB + C) u, column by column (N, N·s … units).
    The real matrices act on the real and imaginary parts as one real block (a complex
    block makes scipy copy each matrix to complex: twice the time at 1800 DOF)."""
    s = U.shape[1]
    X = np.empty((U.shape[0], 2 * s))
    X[:, :s], X[:, s:] = U.real, U.imag

    def times(A: Any) -> ComplexArray:
        AX = np.asarray(A @ X)
        return AX[:, :s] + 1j * AX[:, s:]

    return np.asarray(p**2 * times(mats.M) + p * times(mats.B) + times(mats.C))


def _solve_real_lu(lu: Any, R: ComplexArray) -> ComplexArray:
    """A real SuperLU factor applied to complex right-hand sides (the real and imaginary
    parts as real blocks)."""
    return np.asarray(_lu_solve(lu, R.real) + 1j * _lu_solve(lu, R.imag))


def _lu_solve(lu: Any, X: FloatArray) -> FloatArray:
    """Solves of X (n × c) with the factor of C + sM: a banded Cholesky one at once, SuperLU
    in blocks of at most 20 columns (a wider block was measured slower than two of half
    its width, 4000-body chain: 21 ms against 2 × 8 ms)."""
    if isinstance(lu, _BandedCholesky):
        return lu.solve(X)
    if X.shape[1] <= 20:
        return np.asarray(lu.solve(np.ascontiguousarray(X)))
    return np.hstack(
        [lu.solve(np.ascontiguousarray(X[:, j : j + 20])) for j in range(0, X.shape[1], 20)]
    )


def _projected(
    mats: SystemMatrices, f: _Factored, X: FloatArray, want: int
) -> tuple[ComplexArray, FloatArray, ComplexArray, _Factored]:
    """The lowest ``want`` damped roots (counting conjugates) projected on span(f.Y)
    extended by span(X) (n × r, physical; :func:`_extended`), ascending by |p|, and
    the extended basis."""
    f = _extended(mats.operator, f, X, mats.B)
    p, wn, U = _galerkin_on(mats, f, want)
    return p, wn, U, f


def _relative_change(new: ComplexArray, old: ComplexArray) -> FloatArray:
    """|p − (nearest old root)| / |p| for each new root (inf when nothing to compare)."""
    if old.size == 0:
        return np.full(new.size, np.inf)
    d = np.min(np.abs(new[:, None] - old[None, :]), axis=1)
    return np.asarray(d / np.maximum(np.abs(new), 1e-300))


def _inverse_iteration(mats: SystemMatrices, p: complex, u: ComplexArray) -> ComplexArray:
    """Two steps of inverse iteration with an LU of the n × n Q(p) = p²M + pB + C at the
    root p (1/s): x ← Q(p)⁻¹ Q′(p) x, Q′ = 2pM + B; the columns [x₁, x₂] (n × 2)."""
    Q = sp.csc_array(p * p * mats.M + p * mats.B + mats.C, dtype=complex)
    lu = spla.splu(Q)
    dQ = sp.csr_array(2 * p * mats.M + mats.B, dtype=complex)
    out = []
    x = u
    for _ in range(2):
        x = lu.solve(np.asarray(dQ @ x))
        x = x / np.linalg.norm(x)
        out.append(x)
    return np.stack(out, axis=1)


def _sparse_projection(
    mats: SystemMatrices,
    basis: _SparseBasis,
    V: FloatArray,
    rigid: np.ndarray[Any, np.dtype[np.bool_]],
) -> tuple[ComplexArray, FloatArray, ComplexArray, DampedCheck] | None:
    """Lowest exact damped roots by projecting the quadratic pencil on an enlarged basis;
    None when the check fails (the caller then runs shift-invert Arnoldi).

    Basis: the k undamped modes V and (C + sM)⁻¹ B V (M-orthogonal to V), the first-order
    damping correction (the completion's Ritz vectors were measured to cost more time than
    they saved refinements, and are left out), with Y₁ = (C + sM)⁻¹ B V⊥. The basis is
    then enriched by (C + sM)⁻¹ M Y₁ and (C + sM)⁻¹ B Y₁, whose span holds every root's
    preconditioned residual (C + sM)⁻¹ Q(p)u (u in span(V, Y₁)), so the roots of the first
    projection need no shapes, nor their residuals, and the basis is projected again;
    a root is accepted when that moves it by ≤ ROOT_TOL·|p| (Ritz values converge
    faster than their vectors, so the change bounds the error left) and its pair's backward
    error is ≤ RESIDUAL_TOL. Other roots get inverse iteration at the root (an LU of the
    n × n Q(p)), up to REFINE_ROUNDS times; in the first NEAR_ROUNDS rounds those that
    moved by at most NEAR_TOL get their preconditioned residual again instead, and when
    they are the only ones, only they are refined, in the space of every root's shape and
    their residuals (:func:`_near_refined`), the others kept as accepted.
    """
    want = 2 * int(np.count_nonzero(~rigid))
    F = np.asarray(mats.B @ V)
    F -= mats.M @ (V @ (V.T @ F))  # no component along V (those are in the basis already)
    Y1 = _lu_solve(basis.lu, F)
    if basis.factored is not None:  # span(V) already factored: extend it by Y1
        f = _extended(mats.operator, basis.factored, Y1, mats.B)
    else:
        f = _factored_basis(mats.operator, np.hstack([V, Y1]), mats.B)
    old = _galerkin_on(mats, f, want, shapes=False)[0]
    K = _lu_solve(basis.lu, np.hstack([mats.M @ Y1, mats.B @ Y1]))
    p, wn, U, f = _projected(mats, f, K, want)
    norms = pencil_norms(mats)
    change, res = _relative_change(p, old), backward_errors(mats, p, U, norms)
    refined = 0
    for i in range(REFINE_ROUNDS):
        bad = np.flatnonzero((change > ROOT_TOL) | (res > RESIDUAL_TOL))
        if bad.size == 0:
            break
        near = bad[change[bad] <= NEAR_TOL] if i < NEAR_ROUNDS else bad[:0]
        bad = np.setdiff1d(bad, near)
        parts = [_inverse_iteration(mats, complex(p[j]), U[:, j]) for j in bad]
        parts.append(_solve_real_lu(basis.lu, _pencil_times(mats, p[near], U[:, near])))
        X = np.hstack(parts)
        refined += bad.size
        old = p
        step = _near_refined(mats, p, U, near, X) if bad.size == 0 else None
        if step is not None:  # only the near roots change; the others stay accepted
            q, Uq = step
            p, U = p.copy(), U.copy()
            p[near], U[:, near], wn = q, Uq, np.abs(p)
            change[near], res[near] = _relative_change(q, old), backward_errors(mats, q, Uq, norms)
            continue
        p, wn, U, f = _projected(mats, f, np.hstack([X.real, X.imag]), want)
        change, res = _relative_change(p, old), backward_errors(mats, p, U, norms)
    if p.size == 0 or np.any(change > ROOT_TOL) or np.any(res > RESIDUAL_TOL):
        return None
    path: Literal["projection", "refined"] = "refined" if refined else "projection"
    check = DampedCheck(path, float(np.max(res)), float(np.max(change)), refined, f.R.shape[1])
    return p, wn, U, check


def _galerkin(
    mats: SystemMatrices, basis: FloatArray
) -> tuple[ComplexArray, FloatArray, ComplexArray]:
    """Exact damped roots of (p²M + pB + C)u = 0 projected on span(basis) (n × r, real).

    Arnoldi's Ritz values of the shift-invert pencil carry the error of its ill-conditioned
    solves, relative to the largest wanted 1/(p − σ), and lose digits when the roots span
    many decades. Its vectors span the wanted invariant subspace well, so the pencil is
    projected on them (with the undamped modes): the stiffness from the factor
    (:func:`_ritz`), then the dense exact solver in that small modal basis.
    Dependent columns are dropped (the real and imaginary parts of a real root's shape are
    parallel).
    """
    return _galerkin_on(mats, _factored_basis(mats.operator, basis, mats.B), None)


def _galerkin_on(
    mats: SystemMatrices, f: _Factored, n_roots: int | None, shapes: bool = True
) -> tuple[ComplexArray, FloatArray, ComplexArray]:
    """:func:`_galerkin` on span(f.phys) (M-orthonormal, n × r); with ``n_roots`` only
    the entries holding the lowest n_roots roots, whose shapes alone are formed (n × m;
    with ``shapes=False`` none, n × 0)."""
    lam, D, Z, rigid = _ritz_quadratic(mats.operator, f)
    found = None
    if n_roots is not None and not rigid.any():
        found = _lowest_elastic(D, lam, n_roots, shapes)
    if found is None:
        p, wn, Zd = exact_dense(D, lam, np.eye(lam.size), rigid)
        p, wn, Zd = _lowest_roots(p, wn, Zd, n_roots)
    else:
        p, wn, Zd = found
    if not shapes:
        return p, wn, np.zeros((0, p.size), dtype=complex)
    G = Z @ Zd  # shapes L⁻ᵀ Y G, formed from the real and imaginary parts (real products)
    U = _phys_times(f, np.hstack([G.real, G.imag]))
    return p, wn, np.asarray(U[:, : G.shape[1]] + 1j * U[:, G.shape[1] :])


def _ritz_quadratic(
    op: ElementOperator, f: _Factored
) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray[Any, np.dtype[np.bool_]]]:
    """The projected quadratic (p² I + p D + Λ) z = 0 on span(f.phys) in its undamped Ritz
    coordinates: Λ = diag(lam) (rad²/s², 0 for a rigid Ritz value), D symmetric (1/s),
    the Ritz coordinates Z (r × r, :func:`_ritz`) and the rigid mask."""
    if f.damping is None:
        raise ValueError("the basis carries no projected damping")
    sig, Z = _ritz(f)
    rigid = sig <= rigid_threshold(op)
    lam = np.where(rigid, 0.0, sig) ** 2
    D = Z.T @ f.damping @ Z
    return lam, 0.5 * (D + D.T), Z, rigid


def _near_refined(
    mats: SystemMatrices, p: ComplexArray, U: ComplexArray, near: IntArray, R: ComplexArray
) -> tuple[ComplexArray, ComplexArray] | None:
    """The roots p[near] (1/s) alone, refined in the small space spanned by the shapes U of
    every root (n × m) and the near roots' preconditioned residuals R (n × len(near)):
    their errors lie mostly along R and along the neighbouring roots' shapes, which U
    holds, so this space serves as the whole basis extended by R did (300-body chain: 6e-11
    against 3e-11, for 3 ms less). The pencil is projected complex-symmetrically (Vᵀ, not
    Vᴴ: the left vector of a root is its right one transposed), the stiffness through the
    factor (:func:`_refined_roots`). Of U only the near roots' own shapes and those of
    the NEAR_NEIGHBOURS roots on each side of them (p ascending by |p|) enter: on the
    300-body chain they give the roots and backward errors of all 20 shapes to 1e-15 in
    a third of the time. The roots and their shapes (n × len(near)); None when a refined
    root comes within ISOLATED_TOL·|p| of another root (two may then have converged to
    one): the caller projects as a whole."""
    op = mats.operator
    reach = np.arange(-NEAR_NEIGHBOURS, NEAR_NEIGHBOURS + 1)
    cols = np.unique(np.clip((near[:, None] + reach[None, :]).ravel(), 0, p.size - 1))
    V = np.hstack([U[:, cols], R])
    V = V / np.linalg.norm(V, axis=0)
    Vr, Vi = np.ascontiguousarray(V.real), np.ascontiguousarray(V.imag)

    def projected(A: Any) -> ComplexArray:  # VᵀAV from real products
        Ar, Ai = np.asarray(A @ Vr), np.asarray(A @ Vi)
        return np.asarray((Vr.T @ Ar - Vi.T @ Ai) + 1j * (Vr.T @ Ai + Vi.T @ Ar))

    W, Lt = op.stiffness_factor(sparse=True), op.mass_factor_t
    G = np.asarray(W @ _apply_blocks(Lt, Vr)) + 1j * np.asarray(W @ _apply_blocks(Lt, Vi))
    start = np.zeros((V.shape[1], near.size), dtype=complex)
    start[np.searchsorted(cols, near), np.arange(near.size)] = 1.0  # each root's own shape
    try:
        q, z = _refined_roots(projected(mats.M), projected(mats.B), G, p[near], start)
    except np.linalg.LinAlgError:  # a root exact to the last bit: Q(p) singular
        return None
    others = np.concatenate([np.delete(p, near), q])
    gap = np.partition(np.abs(others[None, :] - q[:, None]), 1, axis=1)[:, 1]
    if not np.all(np.isfinite(q)) or np.any(gap <= ISOLATED_TOL * np.abs(q)):
        return None
    return q, np.asarray(V @ z)


def _refined_roots(
    Ms: ComplexArray, Bs: ComplexArray, G: ComplexArray, p0: ComplexArray, z0: ComplexArray
) -> tuple[ComplexArray, ComplexArray]:
    """The roots of the complex symmetric (p² Ms + p Bs + GᵀG) z = 0 (m × m; G: stiffness
    factor rows × m) nearest p0 (1/s, each close to an isolated root) and their z (m × s,
    unit columns), from the start vectors z0 (m × s): twice a step of inverse iteration
    z ← Q(p)⁻¹Q′(p)z at the current value, Q′ = 2pMs + Bs, then the root by the two-sided
    Rayleigh functional zᵀQ(p)z = 0 (zᵀ is the left vector, so the root's error is
    quadratic in the vector's), with zᵀGᵀGz = (Gz)ᵀ(Gz) from the factor: the root of that
    scalar quadratic nearest the current value."""
    p = p0
    z = z0.T[:, :, None]
    Cs = G.T @ G
    for _ in range(2):
        Q = (p * p)[:, None, None] * Ms + p[:, None, None] * Bs + Cs
        z = np.asarray(np.linalg.solve(Q, ((2 * p)[:, None, None] * Ms + Bs) @ z), dtype=complex)
        z = z / np.linalg.norm(z, axis=1, keepdims=True)
        zs = z[:, :, 0]
        Gz = zs @ G.T
        a = np.einsum("si,ij,sj->s", zs, Ms, zs)
        b = np.einsum("si,ij,sj->s", zs, Bs, zs)
        c = np.einsum("si,si->s", Gz, Gz)
        root = np.sqrt(b * b - 4 * a * c)
        root = np.where(np.abs(b + root) >= np.abs(b - root), root, -root)
        q = -0.5 * (b + root)  # the two roots q / a and c / q, without cancellation
        r1, r2 = q / a, c / q
        p = np.where(np.abs(r1 - p) <= np.abs(r2 - p), r1, r2)
    return p, np.asarray(z[:, :, 0].T)


#: :func:`_near_refined` refines a root in the span of its own shape, those of this many
#: roots on each side of it (ascending by |p|) and its preconditioned residual
NEAR_NEIGHBOURS = 2

#: :func:`_lowest_elastic` forms a root's vector by inverse iteration only when no other
#: root is within this fraction of |p| (else two close roots could get one vector)
ISOLATED_TOL = 1e-6


def _lowest_elastic(
    D: FloatArray, lam: FloatArray, n_roots: int, vectors: bool
) -> tuple[ComplexArray, FloatArray, ComplexArray] | None:
    """The entries holding the lowest n_roots roots of (p² I + p D + Λ) z = 0 (Λ = diag(lam)
    > 0, rad²/s²; D symmetric, 1/s), ascending by |p|, and with ``vectors`` their z (m × s,
    largest component 1). The roots by dgeev without vectors (half the time), each wanted
    z by inverse iteration at its root (:func:`_null_vectors`); None when a wanted root has
    another within ISOLATED_TOL (the caller then takes dgeev's vectors)."""
    m = lam.size
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -np.diag(lam)
    A[m:, m:] = -D
    wr, wi, _, _, info = dgeev(A, compute_vl=0, compute_vr=0, overwrite_a=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"dgeev did not converge (info {info})")
    roots = wr + 1j * wi
    upper = roots[wi >= 0]
    p, wn, _ = _lowest_roots(upper, np.abs(upper), np.zeros((0, upper.size)), n_roots)
    if not vectors:
        return p, wn, np.zeros((m, 0), dtype=complex)
    gap = np.partition(np.abs(roots[None, :] - p[:, None]), 1, axis=1)[:, 1]
    if np.any(gap <= ISOLATED_TOL * wn):
        return None
    try:
        return p, wn, _normalise_damped(_null_vectors(D, lam, p))
    except np.linalg.LinAlgError:  # a root exact to the last bit: Q(p) singular
        return None


def _null_vectors(D: FloatArray, lam: FloatArray, p: ComplexArray) -> ComplexArray:
    """z with (p² I + p D + Λ) z ≈ 0 for each (isolated, accurate) root p: one step of
    inverse iteration from a fixed random start, on Q(p) scaled two-sided by
    (λᵢ + |p|² + |p| Dᵢᵢ)^-½ so that every entry is at most ~1 (Λ spans many decades);
    the residual is then at the rounding of Q(p), as dgeev's vectors (m × s)."""
    m = lam.size
    a = np.abs(p)[:, None]
    s = 1.0 / np.sqrt(lam[None, :] + a * a + a * np.diag(D)[None, :])  # (s, m)
    Q = p[:, None, None] * D[None, :, :]
    idx = np.arange(m)
    Q[:, idx, idx] += lam[None, :] + (p * p)[:, None]
    Q *= s[:, :, None] * s[:, None, :]
    b = np.random.default_rng(0).standard_normal((p.size, m, 1)) + 0j
    return np.asarray((s[:, :, None] * np.linalg.solve(Q, b))[:, :, 0].T)


def _lowest_roots(
    p: ComplexArray, wn: FloatArray, U: ComplexArray, n_roots: int | None
) -> tuple[ComplexArray, FloatArray, ComplexArray]:
    """Entries ascending by natural frequency; with ``n_roots``, only as many as hold the
    lowest n_roots roots (an oscillatory entry holds a conjugate pair, a real one a root)."""
    order = np.argsort(wn, kind="stable")
    if n_roots is not None:
        held = np.cumsum(np.where(p[order].imag > 0, 2, 1))
        order = order[: int(np.searchsorted(held, n_roots, side="right"))]
    return p[order], wn[order], U[:, order]


def _upper_half_plane(p: ComplexArray, X: ComplexArray) -> tuple[ComplexArray, ComplexArray]:
    """One root per conjugate pair (Im p > 0) and the real roots, from Arnoldi output.

    Arnoldi returns pairs together, except that a pair may be cut at the end of the set: a
    root with Im p < 0 whose partner is missing is replaced by that partner.
    """
    tol = 1e-9 * np.abs(p)
    real = np.abs(p.imag) <= tol
    upper = list(np.flatnonzero(p.imag > tol))
    unmatched = set(upper)
    keep = list(np.flatnonzero(real)) + upper
    out_p = list(np.where(real, p.real + 0j, p)[keep])
    out_x = [X[:, j] for j in keep]
    for j in np.flatnonzero(p.imag < -tol):
        partner = next(
            (i for i in unmatched if abs(p[i] - np.conj(p[j])) <= 1e-6 * abs(p[j])), None
        )
        if partner is not None:
            unmatched.discard(partner)
        else:
            out_p.append(np.conj(p[j]))
            out_x.append(np.conj(X[:, j]))
    return np.array(out_p, dtype=complex), np.array(out_x, dtype=complex).T


def _solver_choice(n: int, method: str, solver: str, modes: int | None) -> tuple[int, bool]:
    """Check the options of :func:`modal_analysis` for a machine of ``n`` DOF; the number
    of modes to compute and whether the sparse solver computes them (``solver="sparse"``,
    or ``"auto"`` from :data:`SPARSE_MIN_DOF` DOF for at most a third of the modes; the
    dense one whenever k ≥ n − 1)."""
    if method not in ("exact", "paper"):
        raise ModelError.single("method", "must be 'exact' or 'paper'")
    if solver not in ("auto", "dense", "sparse"):
        raise ModelError.single("solver", "must be 'auto', 'dense' or 'sparse'")
    if modes is not None and (isinstance(modes, bool) or not isinstance(modes, int)):
        raise ModelError.single("modes", "must be an integer")
    if modes is not None and not 1 <= modes <= n:
        raise ModelError.single("modes", f"must be between 1 and {n} (the number of DOF)")
    k = n if modes is None else modes
    use_sparse = solver == "sparse" or (solver == "auto" and n >= SPARSE_MIN_DOF and 3 * k <= n)
    return k, use_sparse and k < n - 1


def modal_analysis(
    machine: Machine,
    *,
    method: Method = "exact",
    modes: int | None = None,
    solver: Solver = "auto",
    matrices: SystemMatrices | None = None,
    progress: Progress | None = None,
) -> ModalResult:
    """Natural frequencies and mode shapes, undamped and damped, lowest ``modes`` (all if None).
    ``progress`` is told each stage (assembly, undamped, damped eigenproblem).

    ``method="exact"`` solves (p²M + pB + C)V = 0 exactly through the first-order form;
    ``method="paper"`` uses the paper's approximation. ``solver="auto"`` uses dense LAPACK
    for small machines or when most modes are asked for, and sparse
    shift-invert Lanczos/Arnoldi from :data:`SPARSE_MIN_DOF` DOF when ``modes`` is at most a
    third of them.

    Undamped ω come from the singular values of the stiffness factor W = k^½ G L⁻ᵀ (never
    from eigenvalues of the assembled C, which square its condition number), and a mode is
    rigid when its σ is a rounding-level zero (:func:`rigid_threshold`): the rigid count is
    the numerical nullity of C among the returned modes, however many decades the
    frequencies span.
    """
    k, use_sparse = _solver_choice(machine.n_dof, method, solver, modes)
    if matrices is None:
        report(progress, 0.0, "assembling M, B, C")
        matrices = assemble(machine, sparse=use_sparse)
    report(progress, 0.1, "undamped eigenproblem")
    check = None
    if use_sparse:
        basis = _sparse_undamped(matrices, k)
        omega, V, rigid = _from_factor(matrices.operator, basis.sig, basis.shapes)
        lam = omega**2
        report(progress, 0.4, "damped eigenproblem")
        if method == "exact":
            p, wn, U, check = _sparse_damped(matrices, basis, V, omega, rigid)
        else:
            # the paper's method over the computed modes only: in their own coordinates the
            # basis is the identity, and the shapes map back through V
            Mk, Bk = V.T @ (matrices.M @ V), V.T @ (matrices.B @ V)
            p, wn, U = _paper_dense(Mk, Bk, lam, np.eye(k), rigid)
            U = V @ U
        M = matrices.M
    else:
        mats = matrices.dense()
        M = mats.M
        omega, V, rigid = undamped_modes(mats)
        lam = omega**2
        report(progress, 0.4, "damped eigenproblem")
        if method == "exact":
            p, wn, U = exact_dense(mats.B, lam, V, rigid)
        else:
            p, wn, U = _paper_dense(M, mats.B, lam, V, rigid)
        omega, V, rigid = omega[:k], V[:, :k], rigid[:k]
    p, wn, U = _lowest_roots(p, wn, U, None if modes is None else 2 * (k - int(rigid.sum())))
    report(progress, 0.95, "mode shapes")
    return ModalResult(
        method=method,
        dof_labels=machine.dof_labels,
        body_names=[b.name for b in machine.bodies],
        omega=omega,
        rigid=rigid,
        shapes=V,
        eigenvalues=p,
        natural_omega=wn,
        damped_shapes=U,
        solver="sparse" if use_sparse else "dense",
        mass=M,
        check=check,
    )
