"""Closed-form references: an isolated block, a two-body chain, proportional damping."""

import math

import numpy as np
import pytest

from app.dynamics import Machine, assemble, load_preset, modal_analysis
from app.dynamics.examples import isolated_block

M_BLOCK, KX, KY, KZ = 100.0, 2e5, 3e5, 5e5
HX, HY, IZZ = 0.4, 0.3, 12.0


def _mode_with(result, label: str) -> int:
    """Index of the mode whose kinetic energy is (all but) entirely in DOF ``label``."""
    i = result.dof_labels.index(label)
    hits = [j for j in range(result.omega.size) if result.energy[i, j] > 1 - 1e-12]
    assert len(hits) == 1, f"no pure {label} mode"
    return hits[0]


def test_block_vertical_bounce_and_yaw_are_decoupled_closed_form():
    block = isolated_block(mass=M_BLOCK, stiffness=(KX, KY, KZ), half_x=HX, half_y=HY)
    r = modal_analysis(block)
    assert r.rigid_body_modes == 0
    bounce = _mode_with(r, "block.z")
    yaw = _mode_with(r, "block.rz")
    # symmetric isolators: bounce ω² = Σkz / m, yaw ω² = Σ(kx y² + ky x²) / Izz
    assert r.omega[bounce] == pytest.approx(math.sqrt(4 * KZ / M_BLOCK), rel=1e-12)
    yaw_k = 4 * (KX * HY**2 + KY * HX**2)
    assert r.omega[yaw] == pytest.approx(math.sqrt(yaw_k / IZZ), rel=1e-12)
    assert r.frequencies_hz[bounce] == pytest.approx(r.omega[bounce] / (2 * math.pi))


def test_mass_normalised_shapes(fd3: Machine):
    for machine in (fd3, isolated_block()):
        r = modal_analysis(machine)
        M = assemble(machine).M
        np.testing.assert_allclose(r.shapes.T @ M @ r.shapes, np.eye(r.omega.size), atol=1e-10)


def _stacked_pair(k1: float, k2: float, m1: float, m2: float) -> Machine:
    """ground —k1— body1 —k2— body2, all points on the vertical axis through both centres."""
    inertia = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
    return Machine.from_dict(
        {
            "name": "pair",
            "bodies": [
                {"name": "lower", "mass": m1, "inertia": inertia, "position": [0, 0, 0]},
                {"name": "upper", "mass": m2, "inertia": inertia, "position": [0, 0, 1]},
            ],
            "elements": [
                {"name": "base", "body_a": "lower", "point_a": [0, 0, -0.5],
                 "stiffness": [k1, k1, k1], "damping": [0, 0, 0]},
                {"name": "link", "body_a": "lower", "point_a": [0, 0, 0.5], "body_b": "upper",
                 "point_b": [0, 0, -0.5], "stiffness": [k2, k2, k2], "damping": [0, 0, 0]},
            ],
        }
    )  # fmt: skip


def test_two_body_chain_vertical_modes_closed_form():
    k1, k2, m1, m2 = 4e5, 1e5, 30.0, 10.0
    r = modal_analysis(_stacked_pair(k1, k2, m1, m2))
    # each body hangs on a single point: it can turn freely about that point
    assert r.rigid_body_modes == 6
    # det([[k1+k2 − ω²m1, −k2], [−k2, k2 − ω²m2]]) = 0
    a, b, c = m1 * m2, -(m1 * k2 + m2 * (k1 + k2)), k1 * k2
    disc = math.sqrt(b * b - 4 * a * c)
    expected = sorted([math.sqrt((-b - disc) / (2 * a)), math.sqrt((-b + disc) / (2 * a))])
    iz = [r.dof_labels.index("lower.z"), r.dof_labels.index("upper.z")]
    vertical = [j for j in range(r.omega.size) if r.energy[iz, j].sum() > 1 - 1e-12]
    np.testing.assert_allclose(sorted(r.omega[vertical]), expected, rtol=1e-12)


@pytest.mark.parametrize("method", ["exact", "paper"])
def test_proportional_damping_gives_the_textbook_roots(method):
    beta = 2e-3  # B = βC: ζ_r = β ω_r / 2, p = −ζω ± iω√(1−ζ²)
    k = (KX, KY, KZ)
    block = isolated_block(stiffness=k, damping=tuple(beta * x for x in k))
    r = modal_analysis(block, method=method)
    w = r.omega
    zeta = beta * w / 2
    expected = -zeta * w + 1j * w * np.sqrt(1 - zeta**2)
    np.testing.assert_allclose(r.eigenvalues, expected, rtol=1e-10)
    np.testing.assert_allclose(r.damping_ratios, zeta, rtol=1e-10)
    np.testing.assert_allclose(r.natural_omega, w, rtol=1e-10)
    np.testing.assert_allclose(r.settling_times, math.log(100) / (zeta * w), rtol=1e-10)
    # classical damping: the complex shapes are the real undamped shapes (no imaginary part)
    np.testing.assert_allclose(r.damped_shapes.imag, 0.0, atol=1e-9)


def test_overdamped_roots_are_listed():
    beta = 0.1  # every mode has ζ = βω/2 > 1
    k = (KX, KY, KZ)
    r = modal_analysis(isolated_block(stiffness=k, damping=tuple(beta * x for x in k)))
    assert np.all(beta * r.omega / 2 > 1)
    assert r.eigenvalues.size == 12 and np.all(r.eigenvalues.imag == 0)
    d = r.to_dict()["damped_modes"]
    assert {m["kind"] for m in d} == {"overdamped"}
    assert all(m["damped_frequency_hz"] == 0 and m["damping_ratio"] == 1.0 for m in d)
    # each mode gives the pair p = ω(−ζ ± √(ζ²−1))
    w = r.omega
    z = beta * w / 2
    expected = np.concatenate([w * (-z + np.sqrt(z * z - 1)), w * (-z - np.sqrt(z * z - 1))])
    np.testing.assert_allclose(np.sort(r.eigenvalues.real), np.sort(expected), rtol=1e-9)


def test_damped_rigid_modes_give_real_roots_and_no_zero_root():
    """Isolators in the plane of the centre (depth 0) without vertical stiffness but with
    vertical damping: bounce and the two tilts are rigid-body modes, damped; their roots are
    0 (dropped) and −Σbz/m, −Σbz y²/Ixx, −Σbz x²/Iyy (listed)."""
    bz = 800.0
    block = isolated_block(stiffness=(KX, KY, 0.0), damping=(0.0, 0.0, bz), depth=0.0)
    r = modal_analysis(block)
    assert r.rigid_body_modes == 3
    real = np.sort(r.eigenvalues[r.eigenvalues.imag == 0].real)
    expected = np.sort([-4 * bz / M_BLOCK, -4 * bz * HY**2 / 8.0, -4 * bz * HX**2 / 10.0])
    np.testing.assert_allclose(real, expected, rtol=1e-10)
    assert np.all(np.abs(r.eigenvalues) > 1e-6)
    assert r.eigenvalues.size == 3 + 3  # three real roots, three oscillatory pairs


def test_undamped_machine_has_null_settling_time():
    d = modal_analysis(isolated_block()).to_dict()
    assert all(m["settling_time_s"] is None for m in d["damped_modes"])
    assert all(m["decay_rate_per_s"] == pytest.approx(0.0, abs=1e-9) for m in d["damped_modes"])


def test_free_body_is_valid_with_six_rigid_modes():
    free = Machine.from_dict(
        {"name": "free", "bodies": [{"name": "b", "mass": 2.0, "inertia": np.eye(3).tolist()}]}
    )
    r = modal_analysis(free)
    assert r.rigid_body_modes == 6 and np.all(r.omega == 0) and r.eigenvalues.size == 0


def _held_at_two_points(rotational: list[float] | None) -> Machine:
    """A body held at two points on the x axis by translational springs (with a bushing's
    rotational stiffness at each when ``rotational`` is given)."""
    extra = {} if rotational is None else {"rotational_stiffness": rotational}
    elements = [
        {"name": f"mount-{i}", "body_a": "block", "point_a": [sx * 0.5, 0.0, 0.0],
         "stiffness": [1e6, 1e6, 1e6], "damping": [0.0, 0.0, 0.0], **extra}
        for i, sx in enumerate((1, -1), start=1)
    ]  # fmt: skip
    body = {"name": "block", "mass": 50.0, "inertia": [[2.0, 0, 0], [0, 3.0, 0], [0, 0, 4.0]]}
    return Machine.from_dict({"name": "two points", "bodies": [body], "elements": elements})


def test_a_rigid_body_mode_names_its_cause():
    """Held at two points on x by translational springs, a body turns freely about x: one
    rigid-body mode, 'block.rx: no element resists rotation about x'; with bushings at the
    points, none (elastic modes name no cause). FD-3's two: the rotors' spins."""
    modes = modal_analysis(_held_at_two_points(None)).to_dict()["modes"]
    rigid = [m for m in modes if m["rigid_body"]]
    assert [m["free_motion"] for m in rigid] == ["block.rx: no element resists rotation about x"]
    assert all(m["free_motion"] is None for m in modes if not m["rigid_body"])
    bushed = modal_analysis(_held_at_two_points([1e3, 1e3, 1e3])).to_dict()["modes"]
    assert not any(m["rigid_body"] or m["free_motion"] for m in bushed)
    fd3 = modal_analysis(load_preset("fd3")).to_dict()["modes"]
    assert [m["free_motion"] for m in fd3 if m["rigid_body"]] == [
        "rotor.rz: no element resists rotation about z",
        "spindle.rz: no element resists rotation about z",
    ]
