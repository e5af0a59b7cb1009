"""Property tests over random valid machines (hypothesis)."""

import numpy as np
from hypothesis import HealthCheck, given, settings

from app.dynamics import Machine, assemble, free_response, modal_analysis
from app.dynamics.response import mechanical_energy
from tests.strategies import machines

SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _min_eig(A: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(A)[0])


@SETTINGS
@given(machines())
def test_matrices_symmetric_and_semidefinite(machine: Machine):
    m = assemble(machine)
    for A in (m.M, m.C, m.B):
        np.testing.assert_array_equal(A, A.T)
    assert _min_eig(m.M) > 0
    # PSD up to rounding of the Gram products (relative to the largest entry)
    assert _min_eig(m.C) >= -1e-12 * max(np.abs(m.C).max(), 1.0)
    assert _min_eig(m.B) >= -1e-12 * max(np.abs(m.B).max(), 1.0)


@SETTINGS
@given(machines())
def test_sparse_assembly_equals_dense(machine: Machine):
    d, s = assemble(machine, sparse=False), assemble(machine, sparse=True)
    for a, b in ((d.M, s.M), (d.C, s.C), (d.B, s.B)):
        np.testing.assert_allclose(b.toarray(), a, rtol=1e-13, atol=1e-9)


@SETTINGS
@given(machines())
def test_modes_are_mass_normalised_eigenvectors(machine: Machine):
    m = assemble(machine)
    r = modal_analysis(machine)
    V = r.shapes
    np.testing.assert_allclose(V.T @ m.M @ V, np.eye(V.shape[1]), atol=1e-9)
    lam = r.omega**2
    scale = max(float(np.abs(m.C).max()), 1.0)
    resid = m.C @ V - m.M @ V * lam
    assert np.abs(resid).max() <= 1e-7 * scale
    assert np.all(np.diff(r.omega) >= 0)
    assert np.all(r.omega[r.rigid] == 0)


@SETTINGS
@given(machines())
def test_exact_damped_roots_solve_the_quadratic_problem(machine: Machine):
    m = assemble(machine)
    r = modal_analysis(machine)
    assert np.all(r.eigenvalues.imag >= 0)
    assert np.all(r.eigenvalues.real <= 1e-9 * np.maximum(np.abs(r.eigenvalues), 1.0))
    norm = max(np.linalg.norm(m.C, 2), np.linalg.norm(m.M, 2), np.linalg.norm(m.B, 2), 1.0)
    for p, u in zip(r.eigenvalues, r.damped_shapes.T, strict=True):
        res = (p * p * m.M + p * m.B + m.C) @ u
        lhs = (abs(p) ** 2 + abs(p) + 1) * norm * np.linalg.norm(u)
        assert np.linalg.norm(res) <= 1e-9 * lhs


@SETTINGS
@given(machines())
def test_energy_never_increases(machine: Machine):
    rng = np.random.default_rng(0)
    n = machine.n_dof
    q0 = dict(zip(machine.dof_labels, rng.normal(0, 1e-3, n), strict=True))
    v0 = dict(zip(machine.dof_labels, rng.normal(0, 1e-2, n), strict=True))
    r = free_response(machine, q0, v0, t_end=0.5, samples=400)
    e = mechanical_energy(assemble(machine), r)
    assert np.all(np.diff(e) <= 1e-9 * e[0])
