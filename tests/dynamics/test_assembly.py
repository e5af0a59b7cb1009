"""Elements with rotational stiffness and damping (bushings) in the one assembly: closed
forms for the modes, the free rotation they remove, damping, identification groups."""

import math

import numpy as np
import pytest

from app.dynamics import Machine, apply_condition, assemble, modal_analysis
from app.dynamics.identify import Measured, identify

M, K = 50.0, 4e6
I_DIAG = (2.0, 3.0, 4.5)
KR = (6e4, 2e4, 9e4)
# dense SVD of a 6-column factor and Rayleigh quotients: ~1e-15 relative; 1e-11 leaves
# room for the spread of the stiffnesses (κ ≈ 1e3)
REL = 1e-11


def _on_bushing(kr=KR, br=(0.0, 0.0, 0.0), **extra: object) -> Machine:
    """One body on one bushing at its centre of mass (inertia principal along the axes)."""
    return Machine.from_dict(
        {
            "name": "bushed",
            "bodies": [{"name": "hub", "mass": M, "position": [0.1, -0.2, 0.3],
                        "inertia": [[I_DIAG[0], 0, 0], [0, I_DIAG[1], 0], [0, 0, I_DIAG[2]]]}],
            "elements": [{"name": "mount", "body_a": "hub", "point_a": [0, 0, 0],
                          "stiffness": [K, K, K], "damping": [0, 0, 0],
                          "rotational_stiffness": list(kr), "rotational_damping": list(br),
                          **extra}],
        }
    )  # fmt: skip


def test_a_body_on_one_bushing_rotates_at_sqrt_kr_over_i():
    r = modal_analysis(_on_bushing())
    assert r.rigid_body_modes == 0
    expected = sorted(
        [math.sqrt(K / M)] * 3 + [math.sqrt(k / i) for k, i in zip(KR, I_DIAG, strict=True)]
    )
    np.testing.assert_allclose(r.omega, expected, rtol=REL)
    for axis, (k, i) in zip(("rx", "ry", "rz"), zip(KR, I_DIAG, strict=True), strict=True):
        j = r.dof_labels.index(f"hub.{axis}")
        mode = int(np.argmax(r.energy[j]))
        assert r.energy[j, mode] == pytest.approx(1.0, abs=1e-12)  # a pure rotation
        assert r.frequencies_hz[mode] == pytest.approx(math.sqrt(k / i) / (2 * math.pi), rel=REL)


def test_without_rotational_stiffness_the_rotations_are_free():
    assert modal_analysis(_on_bushing(kr=(0.0, 0.0, 0.0))).rigid_body_modes == 3
    # a bushing stiff about z only leaves x and y free
    assert modal_analysis(_on_bushing(kr=(0.0, 0.0, 5e4))).rigid_body_modes == 2


def test_a_body_held_at_two_points_loses_its_free_rotation_to_a_bushing():
    def held(kr: float) -> Machine:
        return Machine.from_dict(
            {
                "name": "two points",
                "bodies": [{"name": "bar", "mass": M,
                            "inertia": [[1, 0, 0], [0, 2, 0], [0, 0, 2]]}],
                "elements": [
                    {"name": f"pin-{s}", "body_a": "bar", "point_a": [0.5 * s, 0, 0],
                     "stiffness": [K, K, K], "damping": [0, 0, 0],
                     "rotational_stiffness": [kr, 0.0, 0.0]}
                    for s in (-1, 1)
                ],
            }
        )  # fmt: skip

    assert modal_analysis(held(0.0)).rigid_body_modes == 1  # about the line of the pins
    r = modal_analysis(held(3e3))
    assert r.rigid_body_modes == 0
    j = r.dof_labels.index("bar.rx")
    mode = int(np.argmax(r.energy[j]))
    assert r.omega[mode] == pytest.approx(math.sqrt(2 * 3e3 / 1.0), rel=REL)  # two bushings


def test_a_coupling_between_two_bodies_twists_at_the_two_inertia_formula():
    """Two bodies with one centre joined by a coupling stiff about z: the relative twist has
    ω² = k_r (1/I₁ + 1/I₂), the relative translation ω² = k (1/m₁ + 1/m₂); the rest is
    free (the pair as a whole, and the relative rx, ry no element resists)."""
    i1, i2, m1, m2, kr = 0.8, 2.4, 10.0, 30.0, 7e3
    machine = Machine.from_dict(
        {
            "name": "coupled",
            "bodies": [
                {"name": "motor", "mass": m1, "inertia": [[2, 0, 0], [0, 2, 0], [0, 0, i1]]},
                {"name": "pump", "mass": m2, "inertia": [[2, 0, 0], [0, 2, 0], [0, 0, i2]]},
            ],
            "elements": [{"name": "coupling", "body_a": "motor", "point_a": [0, 0, 0],
                          "body_b": "pump", "point_b": [0, 0, 0], "stiffness": [K, K, K],
                          "damping": [0, 0, 0], "rotational_stiffness": [0, 0, kr]}],
        }
    )  # fmt: skip
    r = modal_analysis(machine)
    assert r.rigid_body_modes == 8
    elastic = np.sort(r.omega[~r.rigid])
    expected = sorted([math.sqrt(kr * (1 / i1 + 1 / i2))] + [math.sqrt(K * (1 / m1 + 1 / m2))] * 3)
    np.testing.assert_allclose(elastic, expected, rtol=REL)


def test_rotational_damping_damps_the_rotation_mode():
    br = 40.0
    r = modal_analysis(_on_bushing(br=(0.0, 0.0, br))).to_dict()
    wz = math.sqrt(KR[2] / I_DIAG[2])
    rz = next(d for d in r["damped_modes"] if d["dominant_dof"] == "hub.rz")
    # one DOF: ζ = b_r / (2 √(k_r I)) exactly; the root from a 12 × 12 eigenproblem
    assert rz["damping_ratio"] == pytest.approx(br / (2 * math.sqrt(KR[2] * I_DIAG[2])), rel=1e-9)
    assert rz["natural_frequency_hz"] == pytest.approx(wz / (2 * math.pi), rel=1e-9)
    others = [d for d in r["damped_modes"] if d["dominant_dof"] != "hub.rz"]
    assert all(d["damping_ratio"] == 0.0 for d in others)
    B = assemble(_on_bushing(br=(0.0, 0.0, br))).B
    assert B[5, 5] == br and np.count_nonzero(B) == 1


def test_condition_factors_scale_the_bushing_and_identification_recovers_them():
    machine = _on_bushing()
    worn = apply_condition(machine, {"mount": {"stiffness": 0.7}})
    assert worn.elements[0].rotational_stiffness.tolist() == pytest.approx([0.7 * k for k in KR])
    r = modal_analysis(worn)
    rotations = [
        int(np.argmax(r.energy[r.dof_labels.index(f"hub.{a}")])) for a in ("rx", "ry", "rz")
    ]
    f = np.sort(r.frequencies_hz[rotations])
    # the three rotation frequencies alone (they move only with the bushing's rotational
    # rows), exact: the factor is fitted to the solver's tolerance
    report = identify(machine, Measured(f), {"mount": ["mount"]}).to_dict()
    assert report["groups"][0]["stiffness_factor"] == pytest.approx(0.7, rel=1e-4)


def test_the_definition_round_trips_and_leaves_unset_fields_out():
    d = _on_bushing(max_static_deflection_m=0.004).to_dict()["elements"][0]
    assert d["rotational_stiffness"] == list(KR) and d["max_static_deflection_m"] == 0.004
    bare = {"name": "m", "body_a": "hub", "point_a": [0, 0, 0], "stiffness": [1, 1, 1],
            "damping": [0, 0, 0]}  # fmt: skip
    plain = Machine.from_dict({**_on_bushing().to_dict(), "elements": [bare]}).to_dict()
    plain = plain["elements"][0]
    assert "rotational_stiffness" not in plain and "max_static_deflection_m" not in plain
    assert assemble(Machine.from_dict(_on_bushing().to_dict())).operator.n_rows == 6
