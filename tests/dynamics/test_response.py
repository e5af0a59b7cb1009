"""Free damped response against solve_ivp (DOP853, rtol 1e-10) and closed forms."""

import math

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from app.dynamics import Machine, ModelError, assemble, free_response
from app.dynamics.examples import isolated_block
from app.dynamics.response import mechanical_energy, state_matrix

T_END, SAMPLES = 2.0, 2001


def _reference(machine: Machine, result) -> np.ndarray:
    A = state_matrix(assemble(machine))
    x0 = np.concatenate([result.q[0], result.v[0]])
    sol = solve_ivp(
        lambda t, x: A @ x, (0.0, T_END), x0, method="DOP853", rtol=1e-10, atol=1e-14,
        t_eval=result.t,
    )  # fmt: skip
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize(
    ("initial", "velocity"),
    [({"frame.x": 1e-3}, {}), ({}, {"spindle.rz": 10.0}), ({"rotor.y": 2e-4}, {"frame.rz": 0.01})],
)
def test_fd3_agrees_with_solve_ivp(fd3: Machine, initial, velocity):
    r = free_response(fd3, initial, velocity, t_end=T_END, samples=SAMPLES)
    assert r.t.size == SAMPLES and r.t[-1] == T_END
    ref = _reference(fd3, r)
    n = fd3.n_dof
    ours = np.hstack([r.q, r.v])
    # 1e-6 of the peak amplitude of each quantity (q and v separately): DOP853 at rtol 1e-10
    # is itself accurate to ~1e-9 here, so this is what the issue asks, with margin
    for part in (slice(0, n), slice(n, 2 * n)):
        peak = np.max(np.abs(ref[:, part]))
        assert np.max(np.abs(ours[:, part] - ref[:, part])) <= 1e-6 * peak


def test_spin_rate_turns_at_a_constant_rate(fd3: Machine):
    """Free rigid-body mode: the state matrix is defective, the angle grows linearly."""
    r = free_response(fd3, {}, {"spindle.rz": 10.0}, t_end=T_END, samples=SAMPLES)
    i = fd3.dof_index("spindle.rz")
    np.testing.assert_allclose(r.q[:, i], 10.0 * r.t, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(r.v[:, i], 10.0, rtol=1e-12)
    others = np.delete(np.arange(fd3.n_dof), i)
    assert np.max(np.abs(r.q[:, others])) < 1e-12


def test_bounce_closed_form():
    beta = 1e-3
    k = (2e5, 3e5, 5e5)
    block = isolated_block(stiffness=k, damping=tuple(beta * x for x in k))
    z0 = 1e-3
    r = free_response(block, {"block.z": z0}, None, t_end=1.0, samples=1001)
    w = math.sqrt(4 * k[2] / 100.0)
    zeta = beta * w / 2
    wd = w * math.sqrt(1 - zeta**2)
    t = r.t
    expected = z0 * np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
    np.testing.assert_allclose(r.q[:, 2], expected, atol=1e-12 * z0 * 1e3)


def test_energy_decays(fd3: Machine):
    r = free_response(fd3, {"frame.z": 1e-3}, {"frame.rx": 0.01}, t_end=T_END, samples=SAMPLES)
    e = mechanical_energy(assemble(fd3), r)
    assert np.all(np.diff(e) <= 1e-12 * e[0])
    assert e[-1] < 1e-3 * e[0]


def test_to_dict_shape(fd3: Machine):
    d = free_response(fd3, {"frame.x": 1e-3}, None, t_end=0.1, samples=11).to_dict()
    assert set(d) == {"t", "dof_labels", "q", "v"}
    assert list(d["q"]) == d["dof_labels"] == fd3.dof_labels
    assert len(d["t"]) == 11 and all(len(v) == 11 for v in d["v"].values())
    assert d["q"]["frame.x"][0] == 1e-3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"initial": {"frame.q": 1.0}}, "initial[frame.q]: unknown DOF label"),
        ({"initial": {"nobody.x": 1.0}}, "initial[nobody.x]: unknown DOF label"),
        ({"initial_velocity": {"frame.x": "fast"}}, "initial_velocity[frame.x]: must be a number"),
        ({"initial": {"frame.x": math.nan}}, "initial[frame.x]: must be a finite number"),
        ({"initial": [1, 2]}, "initial: must be an object"),
        ({"t_end": 0.0}, "t_end: must be > 0"),
        ({"t_end": math.inf}, "t_end: must be a finite number"),
        ({"samples": 1}, "samples: must be >= 2"),
        ({"samples": 10.5}, "samples: must be an integer"),
    ],
)
def test_bad_response_input(fd3: Machine, kwargs, message):
    args = {"initial": None, "initial_velocity": None, "t_end": 1.0, "samples": 11} | kwargs
    with pytest.raises(ModelError) as err:
        free_response(fd3, args.pop("initial"), args.pop("initial_velocity"), **args)
    assert message in str(err.value)


def _expm_steps(machine: Machine, x0: np.ndarray, dt: float, samples: int) -> np.ndarray:
    """The reference: x_{k+1} = Φ x_k with Φ = expm(A Δt), one step at a time."""
    step = sla.expm(state_matrix(assemble(machine)) * dt)
    X = np.empty((samples, x0.size))
    X[0] = x0
    for k in range(1, samples):
        X[k] = step @ X[k - 1]
    return X


@pytest.mark.parametrize(
    ("initial", "velocity"),
    [({"frame.x": 1e-3}, {"spindle.rz": 10.0}), ({"rotor.y": 2e-4}, {"frame.rz": 0.01})],
)
def test_fd3_doubling_agrees_with_expm_stepping(fd3: Machine, initial, velocity):
    """The samples filled by doubling (log₂ N products of powers of Φ) against stepping
    x_{k+1} = Φ x_k 2000 times: within 1e-10 of the peak of q and of v (they agree to
    ~1e-14 here; the stepping's own rounding grows with the steps)."""
    r = free_response(fd3, initial, velocity, t_end=T_END, samples=SAMPLES)
    ref = _expm_steps(fd3, np.concatenate([r.q[0], r.v[0]]), r.t[1], SAMPLES)
    n = fd3.n_dof
    for ours, part in ((r.q, ref[:, :n]), (r.v, ref[:, n:])):
        assert np.max(np.abs(ours - part)) <= 1e-10 * np.max(np.abs(part))


@pytest.mark.parametrize("zeta", [1.0, 1.0 + 1e-9, 1.0 + 1e-4])
def test_critical_damping(zeta: float):
    """The bounce mode at and near critical damping, where the state matrix is (nearly)
    defective and an eigenvector expansion loses its accuracy: the exponential equals the
    closed form (a 2×2 exponential) to 1e-10 of z0."""
    k = (2e5, 3e5, 5e5)
    w = math.sqrt(4 * k[2] / 100.0)
    block = isolated_block(stiffness=k, damping=tuple(2 * zeta / w * x for x in k))
    z0 = 1e-3
    r = free_response(block, {"block.z": z0}, None, t_end=1.0, samples=1001)
    bounce = np.array([[0.0, 1.0], [-(w**2), -2 * zeta * w]])
    expected = [(sla.expm(bounce * t) @ [z0, 0.0])[0] for t in r.t]
    np.testing.assert_allclose(r.q[:, 2], expected, rtol=0, atol=1e-10 * z0)
