"""Sparse assembly and shift-invert eigensolvers against dense LAPACK."""

import numpy as np
import pytest

from app.dynamics import modal, modal_analysis
from app.dynamics.examples import chain


def _largest_backward_error(D, lam, p, Z) -> float:
    """The largest ‖Q(p)z‖ / ((|p|² + |p|‖D‖ + max Λ)‖z‖) of the projected quadratic
    Q(p) = p² I + p D + diag(lam) over the roots p and columns z of Z."""
    m = lam.size
    Q = p[:, None, None] ** 2 * np.eye(m) + p[:, None, None] * D + np.diag(lam)
    residual = np.linalg.norm(np.einsum("kij,jk->ik", Q, Z), axis=0)
    scale = (np.abs(p) ** 2 + np.abs(p) * np.linalg.norm(D, 2) + lam.max()) * np.linalg.norm(
        Z, axis=0
    )
    return float(np.max(residual / scale))


def test_chain_sparse_matches_dense():
    machine = chain(40)  # 240 DOF: dense is still cheap
    dense = modal_analysis(machine, modes=20, solver="dense")
    sparse = modal_analysis(machine, modes=20, solver="sparse")
    assert (dense.solver, sparse.solver) == ("dense", "sparse")
    assert sparse.rigid_body_modes == 0
    np.testing.assert_allclose(sparse.omega, dense.omega, rtol=1e-9)
    np.testing.assert_allclose(sparse.eigenvalues, dense.eigenvalues, rtol=1e-8)
    # shapes agree up to sign
    dots = np.abs(
        np.sum(sparse.shapes * dense.shapes, axis=0) / np.linalg.norm(dense.shapes, axis=0) ** 2
    )
    np.testing.assert_allclose(dots, 1.0, rtol=1e-6)
    paper = modal_analysis(machine, modes=20, solver="sparse", method="paper")
    assert paper.eigenvalues.size == 20


def test_auto_picks_sparse_for_large_machines():
    machine = chain(120)  # 720 DOF > DENSE_MAX_DOF
    r = modal_analysis(machine, modes=10)
    assert r.solver == "sparse" and r.omega.size == 10 and r.eigenvalues.size == 10
    assert np.all(np.diff(r.omega) >= 0)


def _agree_with_dense(machine, modes: int = 20):
    """The sparse exact roots and the dense exact solver's, both lowest ``modes``."""
    sparse = modal_analysis(machine, modes=modes, solver="sparse")
    dense = modal_analysis(machine, modes=modes, solver="dense")
    assert sparse.solver == "sparse" and sparse.check is not None
    # 1e-9 relative, as the FD-3 dense/sparse test: the dense roots are eig of the balanced
    # modal state matrix (error ~eps·ω_max/|p| ≈ 1e-12 here); ROOT_TOL is 1e-9 on the change
    # of an enrichment, the root kept is the enriched one
    np.testing.assert_allclose(sparse.eigenvalues, dense.eigenvalues, rtol=1e-9)
    # normwise backward error: the solver refines until ≤ RESIDUAL_TOL (1e-10; observed
    # ≤ 3e-12 on these chains); a shape wrong by δ in its stiff directions gives ~δ
    assert sparse.check.max_residual <= modal.RESIDUAL_TOL
    return sparse.check


@pytest.mark.parametrize("bodies", [30, 60])
def test_sparse_damped_roots_equal_the_dense_exact_solver(bodies: int):
    check = _agree_with_dense(chain(bodies))
    assert check.path in ("projection", "refined")


def test_heavily_damped_chain_triggers_the_refinement_and_still_agrees():
    """Bearings damped 2000× more (b = 1e5 N·s/m against k = 1e6 N/m): the first-order
    correction (C + sM)⁻¹BV and one residual enrichment leave roots moving by more than
    ROOT_TOL, so inverse iteration at those roots must run; the roots still equal dense."""
    check = _agree_with_dense(chain(40, damping=1e5))
    assert check.path == "refined" and check.refined > 0


def test_arnoldi_fallback_agrees_with_dense(monkeypatch):
    """With the refinement switched off and an unreachable tolerance the projection is
    refused and shift-invert Arnoldi answers; the same roots (light damping: Arnoldi's
    roots nearest its shift are then the lowest by |p|)."""
    monkeypatch.setattr(modal, "REFINE_ROUNDS", 0)
    monkeypatch.setattr(modal, "ROOT_TOL", 0.0)
    check = _agree_with_dense(chain(40))
    assert check.path == "arnoldi"


def test_an_inaccurate_arnoldi_answer_is_replaced_by_the_dense_solver():
    """A 60-body chain damped 2000x: the projection is refused, and Arnoldi's roots (its
    shift orders them by |p - sigma|, not |p|) were 0.7 % off with a backward error of
    9e-5, returned as they were; below DENSE_FALLBACK_DOF the dense exact solver answers."""
    check = _agree_with_dense(chain(60, damping=1e5))
    assert check.path == "dense"


def test_above_the_dense_fallback_an_inaccurate_arnoldi_answer_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(modal, "DENSE_FALLBACK_DOF", 100)
    with pytest.raises(ArithmeticError, match=r"360-DOF machine did not converge.*backward"):
        modal_analysis(chain(60, damping=1e5), modes=20, solver="sparse")


def test_wanted_roots_and_vectors_of_the_projected_problem_equal_dgeev():
    """The projected quadratic (p² I + p D + Λ) z = 0: the lowest roots by eigenvalues
    alone and their vectors by inverse iteration equal the dense exact solver's (dgeev
    with vectors), Λ spanning ten decades as on the chains."""
    rng = np.random.default_rng(3)
    m = 30
    lam = np.sort(np.logspace(-4, 6, m) * (1 + 0.1 * rng.random(m)))
    F = rng.standard_normal((m, m))
    D = 0.01 * (F @ F.T) / m
    found = modal._lowest_elastic(D, lam, 20, True)
    assert found is not None
    p, _, Z = found
    ref_p, _, ref_Z = modal.exact_dense(D, lam, np.eye(m), np.zeros(m, dtype=bool))
    ref_p, _, ref_Z = modal._lowest_roots(ref_p, np.abs(ref_p), ref_Z, 20)
    np.testing.assert_allclose(p, ref_p, rtol=1e-12)
    assert _largest_backward_error(D, lam, p, Z) < 1e-14
    # the same directions as dgeev's (both scaled to a largest component 1)
    overlap = np.abs(np.sum(np.conj(ref_Z) * Z, axis=0))
    np.testing.assert_allclose(overlap, np.sum(np.abs(ref_Z) ** 2, axis=0), rtol=1e-8)


def test_close_roots_take_dgeev_vectors():
    """Two equal undamped frequencies with proportional damping give a double root: inverse
    iteration would give both one vector, so the caller is told to use dgeev's."""
    lam = np.array([1.0, 4.0, 4.0, 9.0])
    assert modal._lowest_elastic(0.01 * np.diag(lam), lam, 6, True) is None
    assert modal._lowest_elastic(0.01 * np.diag(lam), lam, 6, False) is not None


def test_householder_t_and_q_equal_lapack():
    """T by one triangular inverse and Q [I; 0] by one product equal LAPACK's Q from the
    same reflectors (dorgqr, which needs no T), also with a zero column (its reflector is
    the identity, τ = 0); T applied by dgemqrt gives Q's transpose times Y = R."""
    from scipy.linalg.lapack import dgemqrt, dgeqrf, dorgqr

    rng = np.random.default_rng(4)
    middle_zero = np.hstack(
        [rng.standard_normal((40, 3)), np.zeros((40, 1)), rng.standard_normal((40, 2))]
    )
    for Y in (rng.standard_normal((500, 12)), middle_zero):
        qr, T = modal._qrt(Y)
        qr_ref, tau = dgeqrf(Y)[:2]
        Q_ref = dorgqr(qr_ref, tau)[0]
        Q = modal._q_of(qr, T)
        R = dgemqrt(qr, T, np.array(Y, order="F"), trans="T")[0][: Y.shape[1]]
        np.testing.assert_allclose(R, np.triu(qr[: Y.shape[1]]), atol=1e-13)
        np.testing.assert_allclose(Q, Q_ref, atol=1e-14)
        np.testing.assert_allclose(Q.T @ Q, np.eye(Y.shape[1]), atol=1e-14)
        np.testing.assert_allclose(Q @ np.triu(qr[: Y.shape[1]]), Y, atol=1e-13)


@pytest.mark.parametrize(("bodies", "damping", "modes"), [(40, 50.0, 4), (60, 1e3, 6)])
def test_roots_that_narrowly_miss_are_refined_alone_and_equal_dense(
    monkeypatch, bodies: int, damping: float, modes: int
):
    """After the second projection some roots miss the check but moved by at most NEAR_TOL:
    only they are refined, in the span of their own and their neighbours' shapes and their
    preconditioned residuals (_near_refined), the others kept; every root still equals the
    dense exact solver's."""
    used = []
    real = modal._near_refined

    def spy(*args):
        out = real(*args)
        used.append(out is not None)
        return out

    monkeypatch.setattr(modal, "_near_refined", spy)
    check = _agree_with_dense(chain(bodies, damping=damping), modes=modes)
    assert used and all(used) and check.path == "projection" and check.refined == 0


def test_refined_roots_equal_dgeev_from_nearby_starts():
    """Inverse iteration and the two-sided Rayleigh functional, from roots 1e-8 off and
    random start vectors, give the projected quadratic's roots (dgeev's) and vectors at
    the rounding of Q(p)."""
    rng = np.random.default_rng(5)
    m = 30
    lam = np.sort(np.logspace(-4, 6, m) * (1 + 0.1 * rng.random(m)))
    F = rng.standard_normal((m, m))
    D = 0.01 * (F @ F.T) / m
    ref_p, _, _ = modal.exact_dense(D, lam, np.eye(m), np.zeros(m, dtype=bool))
    ref_p, _, _ = modal._lowest_roots(ref_p, np.abs(ref_p), np.zeros((m, ref_p.size)), 20)
    start = ref_p * (1 + 1e-8 * np.exp(2j * np.pi * rng.random(ref_p.size)))
    z0 = rng.standard_normal((m, ref_p.size)) + 1j * rng.standard_normal((m, ref_p.size))
    G = np.diag(np.sqrt(lam)) + 0j  # the stiffness Λ = GᵀG through its factor
    p, Z = modal._refined_roots(np.eye(m) + 0j, D + 0j, G, start, z0)
    np.testing.assert_allclose(p, ref_p, rtol=1e-12)
    assert _largest_backward_error(D, lam, p, Z) < 1e-14


def test_banded_cholesky_solves_as_superlu_and_falls_back():
    """A chain's C + sM (half-bandwidth 11) is factorised by dpbtrf; its solves are
    backward stable like SuperLU's, for one vector and a block. A matrix whose band is
    wide (one row and column coupled to all) or that is not positive definite gets
    SuperLU."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu

    from app.dynamics import assemble

    mats = assemble(chain(30), sparse=True)
    shift = modal.SHIFT_FRACTION * float(np.max(mats.C.diagonal() / mats.M.diagonal()))
    A = sp.csr_array(mats.C + shift * mats.M)
    lu = modal._factorised(A)
    assert isinstance(lu, modal._BandedCholesky)
    rng = np.random.default_rng(6)
    superlu = splu(sp.csc_array(A))
    for b in (rng.standard_normal(A.shape[0]), rng.standard_normal((A.shape[0], 7))):
        for x in (lu.solve(b), superlu.solve(b)):
            assert x.shape == b.shape
            r = np.linalg.norm(A @ x - b) / (modal._norm_1(A) * np.linalg.norm(x))
            assert r < 1e-15
        block = modal._lu_solve(lu, b.reshape(b.shape[0], -1))
        np.testing.assert_allclose(block.ravel(), lu.solve(b).ravel())
    n = 200
    arrow = sp.lil_array(sp.identity(n) * 4.0)
    arrow[0, 1:] = 0.01
    arrow[1:, 0] = 0.01
    assert not isinstance(modal._factorised(sp.csr_array(arrow)), modal._BandedCholesky)
    indefinite = sp.csr_array(sp.diags([np.r_[1.0, -1.0, np.ones(n - 2)]], [0]))
    assert not isinstance(modal._factorised(indefinite), modal._BandedCholesky)


def test_rayleigh_ritz_on_the_lanczos_vectors_alone_equals_the_whole(monkeypatch):
    """When the completion stays apart (_completion_apart), the Rayleigh–Ritz on the
    Lanczos vectors alone gives the same modes and damped roots as on both blocks."""
    from app.dynamics import assemble

    machine = chain(40)
    alone = modal_analysis(machine, modes=20, solver="sparse")
    assert modal._sparse_undamped(assemble(machine, sparse=True), 20).factored is not None
    monkeypatch.setattr(modal, "_completion_apart", lambda *args: False)
    whole = modal_analysis(machine, modes=20, solver="sparse")
    np.testing.assert_allclose(alone.omega, whole.omega, rtol=1e-12)
    dots = np.abs(np.sum(alone.shapes * (alone.mass @ whole.shapes), axis=0))
    np.testing.assert_allclose(dots, 1.0, rtol=1e-10)
    np.testing.assert_allclose(alone.eigenvalues, whole.eigenvalues, rtol=1e-10)


def test_a_missed_direction_fails_the_completion_test():
    """The Lanczos vectors without the 10th mode, and that mode in the completion: its
    Ritz ω lies below the largest of the others, so the whole Rayleigh–Ritz must run."""
    from app.dynamics import assemble

    mats = assemble(chain(30), sparse=True)
    _, V, _ = modal.dense_undamped_modes(mats.operator)
    op = mats.operator
    keep = [j for j in range(21) if j != 9]
    f = modal._factored_basis(op, V[:, keep], mats.B)
    top = float(np.max(modal._ritz(f)[0]))
    assert not modal._completion_apart(op, f, V[:, [9, *range(21, 30)]], top)
    assert modal._completion_apart(op, f, V[:, 21:30], top)


def test_more_missed_directions_than_the_probe_are_all_recovered(monkeypatch):
    """Lanczos vectors that miss all six free spins of a chain (a null space of dimension
    6, more than PROBE_VECTORS): the probing block finds a missed direction, the full
    completion block then brings all six back: exactly 6 rigid modes, and the other 14
    equal the dense SVD's."""
    from app.dynamics import assemble
    from tests.dynamics.test_conditioning import _spin_chain

    machine = _spin_chain(40, {5, 11, 17, 23, 29, 35}, k_iso=1e3, k_brg=1e7)
    mats = assemble(machine, sparse=True)
    op = mats.operator
    dense = modal_analysis(machine, solver="dense")
    assert dense.rigid_body_modes == 6
    Y = modal._apply_blocks(op.mass_factor_t, np.asarray(dense.shapes)[:, 6:26])

    def lanczos_missing_the_spins(*args, **kwargs):
        return np.zeros(20), Y

    assert modal.PROBE_VECTORS < 6
    monkeypatch.setattr(modal.spla, "eigsh", lanczos_missing_the_spins)
    sizes = []
    real = modal._completion

    def spy(*args):
        sizes.append(args[-1])
        return real(*args)

    monkeypatch.setattr(modal, "_completion", spy)
    basis = modal._sparse_undamped(mats, 20)
    omega, _, rigid = modal._from_factor(op, basis.sig, basis.shapes)
    assert sizes == [modal.PROBE_VECTORS, 20]
    assert int(rigid.sum()) == 6
    # Rayleigh quotients on the factor, each ~eps; 1e-12 as the other sparse/dense checks
    np.testing.assert_allclose(omega[6:], dense.omega[6:20], rtol=1e-12)
