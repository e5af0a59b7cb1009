"""Sparse assembly and shift-invert eigensolvers against dense LAPACK."""

import numpy as np
import pytest

from app.dynamics import modal, modal_analysis
from app.dynamics.examples import chain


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
