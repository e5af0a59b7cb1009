"""Sparse assembly and shift-invert eigensolvers against dense LAPACK."""

import numpy as np

from app.dynamics import modal_analysis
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
