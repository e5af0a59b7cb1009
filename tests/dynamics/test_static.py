"""Static deflection under gravity against closed forms: a body on four equal isolators,
a stacked pair, a bushing carrying a moment; free motions recognised as in the modal
analysis; sag limits flagged when (and only when) exceeded."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from app.dynamics import Machine, ModelError, assemble, modal_analysis
from app.dynamics.static import STANDARD_GRAVITY, gravity_load, static_deflection
from tests.strategies import machines

G = 9.80665
INERTIA = [[10.0, 0, 0], [0, 12.0, 0], [0, 0, 15.0]]
CORNERS = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
# Solves of a well-conditioned 6-DOF system, refined once: relative error ~1e-15; 1e-12
# leaves room for the condition numbers (~1e3) of these examples
REL = 1e-12


def _block(kz: float, kxy: float = 0.0, m: float = 120.0, **element: object) -> Machine:
    """A body at (1, 2, 3) on four equal isolators at its corners, in its centre's plane."""
    elements = [
        {
            "name": f"iso-{i + 1}",
            "body_a": "frame",
            "point_a": [0.4 * sx, 0.3 * sy, 0.0],
            "stiffness": [kxy, kxy, kz],
            "damping": [0.0, 0.0, 0.0],
            **element,
        }
        for i, (sx, sy) in enumerate(CORNERS)
    ]
    body = {"name": "frame", "mass": m, "inertia": INERTIA, "position": [1.0, 2.0, 3.0]}
    return Machine.from_dict({"name": "block", "bodies": [body], "elements": elements})


def test_four_equal_isolators_sag_mg_over_4k_and_carry_mg_over_4():
    m, kz = 120.0, 2.5e5
    r = static_deflection(_block(kz, kxy=1e5, m=m))
    sag = m * G / (4 * kz)
    assert r.bodies[0].displacement[2] == pytest.approx(-sag, rel=REL)
    np.testing.assert_allclose(r.bodies[0].displacement[3:], 0.0, atol=1e-15)
    for e in r.elements:
        assert e.deflection_m[2] == pytest.approx(-sag, rel=REL)
        # compressed: the isolator pushes the floor down with a quarter of the weight
        assert e.force_n[2] == pytest.approx(-m * G / 4, rel=REL)
        assert e.sag_m == pytest.approx(sag, rel=REL)
    np.testing.assert_allclose(r.floor_total_n, [0.0, 0.0, -m * G], rtol=REL, atol=1e-9)
    assert r.free_motions == 0


def test_stacked_pair_closed_form():
    """ground —k1— lower —k2— upper on one vertical line: the lower sags (m1 + m2) g / k1,
    the upper m2 g / k2 more; the base carries both weights, the link the upper's."""
    k1, k2, m1, m2 = 4e5, 1e5, 30.0, 7.0
    inertia = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
    machine = Machine.from_dict(
        {
            "name": "pair",
            "bodies": [
                {"name": "lower", "mass": m1, "inertia": inertia},
                {"name": "upper", "mass": m2, "inertia": inertia, "position": [0, 0, 1]},
            ],
            "elements": [
                {"name": "base", "body_a": "lower", "point_a": [0, 0, -0.5],
                 "stiffness": [k1, k1, k1], "damping": [0, 0, 0],
                 "rotational_stiffness": [50.0, 50.0, 50.0]},
                {"name": "link", "body_a": "upper", "point_a": [0, 0, -0.5], "body_b": "lower",
                 "point_b": [0, 0, 0.5], "stiffness": [k2, k2, k2], "damping": [0, 0, 0],
                 "rotational_stiffness": [20.0, 20.0, 20.0]},
            ],
        }
    )  # fmt: skip
    r = static_deflection(machine)
    lower, upper = (b.displacement[2] for b in r.bodies)
    assert lower == pytest.approx(-(m1 + m2) * G / k1, rel=REL)
    assert upper - lower == pytest.approx(-m2 * G / k2, rel=REL)
    base, link = r.elements
    assert base.force_n[2] == pytest.approx(-(m1 + m2) * G, rel=REL)
    # the link's point a is on the upper body: δ = upper − lower, force on the lower body
    assert link.deflection_m[2] == pytest.approx(-m2 * G / k2, rel=REL)
    assert link.force_n[2] == pytest.approx(-m2 * G, rel=REL)
    np.testing.assert_allclose(r.floor_total_n, [0, 0, -(m1 + m2) * G], rtol=REL, atol=1e-9)


def test_bushing_carries_the_moment_of_an_overhung_body():
    """A body held by one bushing at L behind its centre: kr θy = m g L, and the centre
    drops m g / kz + m g L² / kr (the point's sag plus the rotation's lever)."""
    m, L, k, kr = 20.0, 0.5, 1e6, 4e4
    machine = Machine.from_dict(
        {
            "name": "overhung",
            "bodies": [{"name": "arm", "mass": m, "inertia": INERTIA}],
            "elements": [
                {"name": "mount", "body_a": "arm", "point_a": [-L, 0, 0],
                 "stiffness": [k, k, k], "damping": [0, 0, 0],
                 "rotational_stiffness": [kr, kr, kr]},
            ],
        }
    )  # fmt: skip
    r = static_deflection(machine)
    (mount,) = r.elements
    assert mount.rotation_rad[1] == pytest.approx(m * G * L / kr, rel=REL)
    assert mount.moment_nm[1] == pytest.approx(m * G * L, rel=REL)
    assert mount.force_n[2] == pytest.approx(-m * G, rel=REL)
    assert r.bodies[0].displacement[2] == pytest.approx(-m * G / k - m * G * L**2 / kr, rel=REL)
    # without the bushing the same body swings freely about y: no equilibrium
    bare = Machine.from_dict(
        {**machine.to_dict(), "elements": [{**machine.to_dict()["elements"][0],
                                             "rotational_stiffness": [0, 0, 0]}]}
    )  # fmt: skip
    with pytest.raises(ModelError) as err:
        static_deflection(bare)
    (issue,) = err.value.issues
    assert issue.path == "gravity_m_s2"
    assert "body 'arm' about y" in issue.rule


def test_weight_along_a_free_motion_is_refused_naming_body_and_direction():
    machine = _block(2.5e5)  # vertical springs only: x, y and yaw are free
    assert modal_analysis(machine).rigid_body_modes == 3
    r = static_deflection(machine)  # gravity straight down: none of them is loaded
    assert r.free_motions == 3
    assert r.bodies[0].displacement[0] == 0.0
    for gravity, axis in (((1.0, 0.0, -G), "x"), ((0.0, -2.0, -G), "y")):
        with pytest.raises(ModelError) as err:
            static_deflection(machine, gravity)
        (issue,) = err.value.issues
        assert issue.path == "gravity_m_s2"
        assert f"body 'frame' along {axis}" in issue.rule


@pytest.mark.parametrize("bad", [[0, 0], [0, 0, math.nan], "down", [0, 0, -1e5], None])
def test_bad_gravity_names_the_field(bad):
    with pytest.raises(ModelError) as err:
        static_deflection(_block(2.5e5, 1e5), bad)
    assert err.value.issues[0].path == "gravity_m_s2"


def test_sag_limit_flags_only_elements_beyond_it():
    m = 120.0
    soft = 4 * 0.012 / (m * G)  # compliance giving a 12 mm sag
    over = static_deflection(_block(1 / soft, 1e5, m))
    assert over.over_limit == ["iso-1", "iso-2", "iso-3", "iso-4"]  # default 10 mm
    assert all(e.limit_m == 0.010 for e in over.elements)
    assert "4 of 4 elements sag beyond" in over.verdict
    allowed = static_deflection(_block(1 / soft, 1e5, m, max_static_deflection_m=0.015))
    assert allowed.over_limit == []
    assert allowed.max_sag_m == pytest.approx(0.012, rel=REL)
    assert "within its limit" in allowed.verdict
    stiff = static_deflection(_block(1e7, 1e5, m))
    assert stiff.over_limit == [] and not any(e.over_limit for e in stiff.elements)


def test_fd3_stands_and_the_floor_carries_its_weight(fd3: Machine):
    r = static_deflection(fd3)
    weight = sum(b.mass for b in fd3.bodies) * G
    # the floor total sums four isolators' forces: rounding ~1e-16 of each
    np.testing.assert_allclose(r.floor_total_n, [0, 0, -weight], rtol=1e-12, atol=1e-9)
    assert r.free_motions == modal_analysis(fd3).rigid_body_modes


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(machines())
def test_equilibrium_on_random_machines(machine: Machine):
    """Whenever it answers, C q = f holds and the floor carries the whole weight."""
    try:
        r = static_deflection(machine)
    except ModelError as err:
        assert err.issues[0].path == "gravity_m_s2"
        return
    q = np.concatenate([b.displacement for b in r.bodies])
    f = gravity_load(machine, np.array(STANDARD_GRAVITY))
    C = assemble(machine, sparse=False).C
    # refined solve: the residual is rounding of C q, ~eps ‖C‖ ‖q‖
    scale = np.abs(C).max() * np.abs(q).max() + np.abs(f).max()
    assert np.abs(C @ q - f).max() <= 1e-9 * scale
    weight = sum(b.mass for b in machine.bodies) * G
    assert r.floor_total_n[2] == pytest.approx(-weight, rel=1e-8)
