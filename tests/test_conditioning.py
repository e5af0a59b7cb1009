"""Undamped modes of badly conditioned machines: the rigid count is the exact
nullity of C, and the lowest elastic frequency keeps its digits when ω² spans ≥ 1e14.

References are independent of the code under test: a closed-form two-mass chain, mpmath
eigenvalues at 50 digits of C and M built here from the definition δ = u + θ × r, mpmath
ranks of that element operator, and structural counts (free spins, free bodies).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import mpmath as mp
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from app.dynamics import Machine, modal_analysis
from app.dynamics.examples import chain, soft_under_stiff

from .strategies import machines

DPS = 50
EYE = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


# --------------------------------------------------------------------------- references


def _mp_operator(machine: Machine, field: str = "stiffness") -> tuple[Any, list[Any]]:
    """Element operator rows (δ = u_a + θ_a × r_a − u_b − θ_b × r_b) of the rows with k > 0
    (or b > 0 for ``field="damping"``), in mpmath, with those coefficients; written from the
    definition, not from assembly."""
    idx = {b.name: i for i, b in enumerate(machine.bodies)}
    n = machine.n_dof
    rows, ks = [], []
    for e in machine.elements:
        ends = [(idx[e.body_a], e.point_a, 1)]
        if e.body_b is not None:
            ends.append((idx[e.body_b], e.point_b, -1))
        coef = getattr(e, field)
        for axis in range(3):
            if coef[axis] <= 0:
                continue
            row = [mp.mpf(0)] * n
            for body, r, sign in ends:
                x, y, z = (mp.mpf(float(c)) for c in r)
                # (θ × r)_axis as coefficients of (θx, θy, θz)
                cross = [(0, z, -y), (-z, 0, x), (y, -x, 0)][axis]
                row[6 * body + axis] += sign
                for j in range(3):
                    row[6 * body + 3 + j] += sign * cross[j]
            rows.append(row)
            ks.append(mp.mpf(float(coef[axis])))
    return mp.matrix(rows) if rows else mp.zeros(0, n), ks


def _mp_nullity(machine: Machine) -> int:
    """n − rank of the active element operator, by an mpmath SVD: exact zeros come out near
    10⁻⁵⁰ of the largest singular value, real ones above 10⁻¹⁵ (random data)."""
    mp.mp.dps = DPS
    G, _ = _mp_operator(machine)
    if G.rows == 0:
        return machine.n_dof
    s = mp.svd_r(G, compute_uv=False)
    smax = max(abs(v) for v in s)
    return machine.n_dof - sum(1 for v in s if abs(v) > mp.mpf(10) ** -30 * smax)


def _mp_matrices(machine: Machine) -> tuple[Any, Any, Any]:
    """M, C = Gᵀ k G and B = Gᵀ b G in mpmath at 50 digits, from the definition."""
    mp.mp.dps = DPS
    n = machine.n_dof
    G, ks = _mp_operator(machine)
    C = G.T * mp.diag(ks) * G if ks else mp.zeros(n, n)
    Gb, bs = _mp_operator(machine, "damping")
    B = Gb.T * mp.diag(bs) * Gb if bs else mp.zeros(n, n)
    M = mp.zeros(n, n)
    for i, b in enumerate(machine.bodies):
        for a in range(3):
            M[6 * i + a, 6 * i + a] = mp.mpf(b.mass)
            for c in range(3):
                M[6 * i + 3 + a, 6 * i + 3 + c] = mp.mpf(float(b.inertia[a, c]))
    return M, C, B


def _mp_damped_roots(machine: Machine) -> list[complex]:
    """Nonzero roots with Im p ≥ 0 of det(p²M + pB + C) = 0, ascending by |p|: eigenvalues of
    the first-order companion matrix at 50 digits."""
    M, C, B = _mp_matrices(machine)
    n = machine.n_dof
    Mi = M**-1
    MC, MB = Mi * C, Mi * B
    A = mp.zeros(2 * n, 2 * n)
    for i in range(n):
        A[i, n + i] = 1
        for j in range(n):
            A[n + i, j], A[n + i, n + j] = -MC[i, j], -MB[i, j]
    roots = mp.eig(A, left=False, right=False)
    return sorted((complex(p) for p in roots if mp.im(p) >= 0 and abs(p) > 1e-30), key=abs)


def _mp_omega_squared(machine: Machine) -> list[Any]:
    """All ω² (rad²/s²) ascending: eigenvalues of L⁻¹ C L⁻ᵀ at 50 digits, C = Gᵀ k G."""
    M, C, _ = _mp_matrices(machine)
    n = machine.n_dof
    Li = mp.cholesky(M) ** -1
    A = Li * C * Li.T
    eig = mp.eigsy((A + A.T) / 2, eigvals_only=True)
    return sorted(eig[i] for i in range(n))


def _rel(x: float, ref: Any) -> float:
    return abs(float(mp.mpf(x) / ref - 1))


# --------------------------------------------------------------------------- machines


def _axial_pair(k1: float, k2: float, m1: float, m2: float) -> Machine:
    """ground —k1— m1 —k2— m2 in z only, every point on the z axis through both centres: x, y
    and the three rotations of each body are free (nullity 10 of 12), z is a closed form."""
    return Machine.from_dict(
        {
            "name": "axial pair",
            "bodies": [
                {"name": "lower", "mass": m1, "inertia": EYE, "position": [0, 0, 0]},
                {"name": "upper", "mass": m2, "inertia": EYE, "position": [0, 0, 1]},
            ],
            "elements": [
                {"name": "base", "body_a": "lower", "point_a": [0, 0, -0.5],
                 "stiffness": [0, 0, k1], "damping": [0, 0, 0]},
                {"name": "link", "body_a": "lower", "point_a": [0, 0, 0.5], "body_b": "upper",
                 "point_b": [0, 0, -0.5], "stiffness": [0, 0, k2], "damping": [0, 0, 0]},
            ],
        }
    )  # fmt: skip


def _spin_chain(n: int, spin_joints: set[int], k_iso: float, k_brg: float) -> Machine:
    """The examples' chain, but the joints after bodies in ``spin_joints`` are two bearings
    on the x axis (a free relative spin about x each): nullity = len(spin_joints)."""
    data = chain(n, stiffness=k_brg).to_dict()
    for e in data["elements"]:
        if e["name"].startswith("isolator"):
            e["stiffness"] = [k_iso, k_iso, 2 * k_iso]
    kept = []
    for e in data["elements"]:
        parts = e["name"].split("-")
        if parts[0] == "bearing" and int(parts[1]) in spin_joints:
            j = int(parts[2])
            if j == 3:
                continue
            dx = 0.05 if j == 1 else -0.05
            e["point_a"] = [0.125 + dx, 0.0, 0.0]
            e["point_b"] = [-0.125 + dx, 0.0, 0.0]
        kept.append(e)
    data["elements"] = kept
    return Machine.from_dict(data)


@functools.cache
def _references(k_soft: float, k_stiff: float, free_body: bool) -> tuple[list[Any], list[complex]]:
    """mpmath ω² and damped roots of :func:`_soft_under_stiff`, computed once per machine."""
    machine = soft_under_stiff(k_soft, k_stiff, free_body)
    return _mp_omega_squared(machine), _mp_damped_roots(machine)


# --------------------------------------------------------------------------- tests


def test_axial_pair_closed_form_with_omega_squared_span_above_1e15():
    k1, k2, m1, m2 = 1e-3, 1e12, 2.0, 3.0
    machine = _axial_pair(k1, k2, m1, m2)
    mp.mp.dps = DPS
    # m1 m2 ω⁴ − (k1 m2 + k2 m2 + k2 m1) ω² + k1 k2 = 0, roots without cancellation
    a, b, c = mp.mpf(m1) * m2, mp.mpf(k1) * m2 + mp.mpf(k2) * (m1 + m2), mp.mpf(k1) * k2
    hi = (b + mp.sqrt(b * b - 4 * a * c)) / (2 * a)
    lo = c / (a * hi)
    assert hi / lo > 1e15
    r = modal_analysis(machine)
    assert r.rigid_body_modes == 10 == _mp_nullity(machine)
    assert np.all(r.omega[:10] == 0.0)
    # 1e-12 (the issue asks 1e-9): ω is the Rayleigh quotient ‖k^½ G v‖ of the factor's
    # singular vector, whose error is quadratic in the shape's, ~eps²·span ≈ 1e-16 here
    assert _rel(r.omega[10], mp.sqrt(lo)) <= 1e-12
    assert _rel(r.omega[11], mp.sqrt(hi)) <= 1e-12


@pytest.mark.parametrize("solver", ["dense", "sparse"])
def test_soft_isolators_under_stiff_bearings_against_mpmath(solver: str):
    machine = soft_under_stiff(k_soft=1e-1, k_stiff=1e11)
    ref, ref_roots = _references(1e-1, 1e11, False)
    assert 1e14 < ref[-1] / ref[0] < 1e15 and ref[0] > 0
    assert _mp_nullity(machine) == 0
    r = modal_analysis(machine, solver=solver, modes=None if solver == "dense" else 8)
    assert r.solver == solver and r.rigid_body_modes == 0
    # every mode to 1e-12 (the issue asks 1e-9 of the lowest at span 1e14): a singular
    # value alone carries ~eps·ω_max, i.e. up to eps·√span ≈ 5e-9 relative on the isolation
    # modes (observed 2e-10); the Rayleigh quotient on the factor brings it to ~eps (observed
    # ≤ 1e-15 on both paths). Eigenvalues of the assembled C lose ~1e-2 here.
    for j in range(r.omega.size):
        assert _rel(r.omega[j], mp.sqrt(ref[j])) <= 1e-12
    # all elastic: the damped analysis keeps every mode, none dropped as rigid
    assert r.eigenvalues.size == r.omega.size
    # exact damped roots against the 50-digit companion matrix to 1e-9 (the dense state
    # matrix is balanced, its eig has error ~eps·ω_max in the modal state, ~1e-9·|p| on the
    # lowest at this span; the sparse roots come from a Galerkin projection on the Arnoldi
    # vectors, stiffness from the factor); observed ≤ 2e-10
    ref_p = np.array(ref_roots)[: r.eigenvalues.size]
    np.testing.assert_allclose(r.eigenvalues, ref_p, rtol=1e-9)


@pytest.mark.parametrize("solver", ["dense", "sparse"])
def test_micro_hertz_mode_is_not_rigid_and_a_free_body_is(solver: str):
    # isolators of 4e-8 N/m under a 500 kg base: modes of 2.6-7 µHz; bearings of 1e4 N/m:
    # ω² span ~1e14, where ω² ≤ 1e-13·ω²max called the µHz modes rigid
    machine = soft_under_stiff(k_soft=4e-8, k_stiff=1e4, free_body=True)
    ref, ref_roots = _references(4e-8, 1e4, True)
    assert _mp_nullity(machine) == 6  # the loose body, structurally: nothing touches it
    lowest = ref[6]
    assert 0 < mp.sqrt(lowest) / (2 * mp.pi) < 3e-6 and ref[-1] / lowest > 1e14
    r = modal_analysis(machine, solver=solver, modes=None if solver == "dense" else 12)
    assert r.rigid_body_modes == 6 and list(r.rigid[:7]) == [True] * 6 + [False]
    assert r.frequencies_hz[6] < 3e-6
    assert _rel(r.omega[6], mp.sqrt(lowest)) <= 1e-12  # as above
    rigid_dofs = {r.dof_labels[int(np.argmax(r.energy[:, j]))].split(".")[0] for j in range(6)}
    assert rigid_dofs == {"loose"}
    # damped analysis: the free body's 6 modes decouple (no damping acts on them) and are
    # removed; every elastic mode, the µHz ones included, has its own root
    n_el = int(np.count_nonzero(~r.rigid))
    assert r.eigenvalues.size == n_el
    # light damping (ζ ≤ 1e-3 on the isolation modes): |p| within 1e-3 of ω
    np.testing.assert_allclose(r.natural_omega[:6], r.omega[6:12], rtol=1e-3)
    # and those roots against the 50-digit companion matrix (1e-9 as above)
    ref_p = np.array(ref_roots)[: r.eigenvalues.size]
    np.testing.assert_allclose(r.eigenvalues, ref_p, rtol=1e-9)


def test_fd3_free_spins_on_both_paths(fd3: Machine):
    assert _mp_nullity(fd3) == 2
    dense = modal_analysis(fd3)
    sparse = modal_analysis(fd3, modes=6, solver="sparse")
    assert dense.rigid_body_modes == sparse.rigid_body_modes == 2
    np.testing.assert_allclose(sparse.omega, dense.omega[:6], rtol=1e-10)


@pytest.mark.parametrize("solver", ["dense", "sparse"])
def test_long_axial_chain_sparse_nullity_200(solver: str):
    """40 bodies in z only: 200 free DOF (x, y, rotations); the z chain is tridiagonal, its
    eigenvalues at 50 digits are the reference. Soft base, stiff links: ω² span > 1e14."""
    n = 40
    masses = [10.0 + (i % 7) for i in range(n)]
    data = {
        "name": "axial chain",
        "bodies": [
            {"name": f"b{i}", "mass": masses[i], "inertia": EYE, "position": [0, 0, float(i)]}
            for i in range(n)
        ],
        "elements": [
            {"name": "base", "body_a": "b0", "point_a": [0, 0, -0.5], "stiffness": [0, 0, 0.1],
             "damping": [0, 0, 0.01]},
        ]
        + [
            {"name": f"l{i}", "body_a": f"b{i}", "point_a": [0, 0, 0.5], "body_b": f"b{i + 1}",
             "point_b": [0, 0, -0.5], "stiffness": [0, 0, 1e11], "damping": [0, 0, 5.0]}
            for i in range(n - 1)
        ],
    }  # fmt: skip
    machine = Machine.from_dict(data)
    mp.mp.dps = DPS
    K = mp.zeros(n, n)
    K[0, 0] += mp.mpf("0.1")
    for i in range(n - 1):
        for a, b, s in ((i, i, 1), (i + 1, i + 1, 1), (i, i + 1, -1), (i + 1, i, -1)):
            K[a, b] += s * mp.mpf(10) ** 11
    D = mp.diag([1 / mp.sqrt(mp.mpf(m)) for m in masses])
    lam = sorted(mp.eigsy(D * K * D, eigvals_only=True))
    assert lam[-1] / lam[0] > 1e14
    r = modal_analysis(machine, modes=5 * n + 3, solver=solver)
    assert r.solver == solver and r.rigid_body_modes == 5 * n
    for j in range(3):
        # 1e-12 as above (span 1.6e14)
        assert _rel(r.omega[5 * n + j], mp.sqrt(lam[j])) <= 1e-12


def test_sparse_spin_chain_exact_nullity_and_agrees_with_dense():
    """60 bodies, four spin joints (structural nullity 4), 20 modes asked of the sparse path:
    exactly 4 rigid, and the other 16 agree with the dense SVD of the whole factor."""
    machine = _spin_chain(60, {10, 25, 40, 55}, k_iso=1e-1, k_brg=1e8)
    sparse = modal_analysis(machine, modes=20, solver="sparse")
    dense = modal_analysis(machine, solver="dense")
    assert sparse.rigid_body_modes == 4 and dense.rigid_body_modes == 4
    # span 1.5e14: both are Rayleigh quotients on the factor, each ~eps; 1e-12
    np.testing.assert_allclose(sparse.omega[4:], dense.omega[4:20], rtol=1e-12)
    assert dense.omega[-1] ** 2 / dense.omega[4] ** 2 > 1e14


def test_sparse_chain_without_rigid_modes_but_very_low_ones():
    machine = _spin_chain(60, set(), k_iso=1e-1, k_brg=1e8)
    sparse = modal_analysis(machine, modes=20, solver="sparse")
    dense = modal_analysis(machine, solver="dense")
    assert sparse.rigid_body_modes == 0 == dense.rigid_body_modes
    assert sparse.frequencies_hz[0] < 1e-3
    np.testing.assert_allclose(sparse.omega, dense.omega[:20], rtol=1e-12)  # as above
    # no root dropped as rigid: 40 roots (the heavily damped isolation modes are overdamped,
    # two real roots each; an oscillatory entry holds a conjugate pair)
    held = np.where(sparse.eigenvalues.imag > 0, 2, 1).sum()
    assert held == 40 and np.all(sparse.eigenvalues.real < 0)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines())
def test_rigid_count_is_the_nullity_of_the_element_operator(machine: Machine):
    """Random machines (zero stiffness in some directions, free bodies, collinear-prone
    topologies): the rigid count equals n − rank(G_active) computed in mpmath."""
    nullity = _mp_nullity(machine)
    n = machine.n_dof
    assert modal_analysis(machine, solver="dense").rigid_body_modes == nullity
    if n >= 12:
        k = n - 2  # the sparse path needs k < n − 1
        r = modal_analysis(machine, solver="sparse", modes=k)
        assert r.rigid_body_modes == min(nullity, k)


def test_rigid_threshold_is_far_below_every_real_frequency_in_the_examples(fd3: Machine):
    """The gap the count relies on: FD-3's zero singular values are ≤ 1e-13 of ω_max, its
    lowest real one 4e-2 of it; the threshold lies between with decades to spare."""
    from app.dynamics import assemble
    from app.dynamics.modal import _dense_undamped, rigid_threshold

    op = assemble(fd3).operator
    sig, _ = _dense_undamped(op)
    tau = rigid_threshold(op)
    assert sig[1] < 1e-2 * tau and sig[2] > 1e9 * tau
    assert math.isfinite(tau) and tau > 0


def test_identification_keeps_the_very_low_modes_of_a_badly_conditioned_machine():
    """Identification decides rigid modes as the modal analysis does (the factor's nullity):
    the 4 mHz isolation modes under 1e11 N/m bearings (ω² span 5e14, which the former
    relative rule on C called rigid) are paired and fitted like any other mode."""
    from app.dynamics import apply_condition
    from app.dynamics.identify import Measured, identify

    baseline = soft_under_stiff(0.1, 1e11)
    worn = apply_condition(baseline, {f"iso{i}": {"stiffness": 0.8} for i in range(4)})
    modes = modal_analysis(worn)
    assert modes.rigid_body_modes == 0
    f = modes.frequencies_hz[~modes.rigid]
    report = identify(
        baseline,
        Measured(frequencies_hz=f),
        {"isolators": [f"iso{i}" for i in range(4)], "bearings": [f"brg{i}" for i in range(3)]},
    ).to_dict()
    assert len(report["residuals"]) == f.size == 12  # all 12 modes paired, none dropped
    by = {g["group"]: g for g in report["groups"]}
    # exact data: the factors come back to the fit's tolerance (1e-6 relative)
    assert by["isolators"]["stiffness_factor"] == pytest.approx(0.8, rel=1e-6)
    assert by["bearings"]["stiffness_factor"] == pytest.approx(1.0, rel=1e-6)
