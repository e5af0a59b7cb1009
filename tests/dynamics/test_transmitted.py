"""Forces into the floor against closed forms: the single-degree-of-freedom
transmissibility, and Newton's second law (floor force = unbalance force + ω² Σ m x) at
every speed, on one body and on FD-3."""

import math

import numpy as np
import pytest

from app.dynamics import Machine, assemble
from app.dynamics.transmitted import floor_harmonics, transmitted_forces
from app.dynamics.unbalance import unbalance_harmonics, unbalance_response

M, K, C, U = 120.0, 2.5e5, 300.0, 0.01
INERTIA = [[10.0, 0, 0], [0, 12.0, 0], [0, 0, 15.0]]


def _body_on_springs(z: float = 0.0, rotors: list | None = None) -> Machine:
    """A body on four equal isotropic spring-dampers at height z (body frame), spinning."""
    elements = [
        {"name": f"iso-{i + 1}", "body_a": "frame", "point_a": [0.4 * sx, 0.3 * sy, z],
         "stiffness": [K, K, K], "damping": [C, C, C]}
        for i, (sx, sy) in enumerate([(1, 1), (1, -1), (-1, 1), (-1, -1)])
    ]  # fmt: skip
    rotor = {"body": "frame", "axis": [0, 0, 1], "unbalance_kg_m": U,
             "speed_rpm": {"min": 100, "max": 3000, "nominal": 1500}}  # fmt: skip
    return Machine.from_dict(
        {
            "name": "block",
            "bodies": [{"name": "frame", "mass": M, "inertia": INERTIA}],
            "elements": elements,
            "rotors": rotors if rotors is not None else [rotor],
        }
    )


def test_transmissibility_is_the_single_degree_of_freedom_closed_form():
    """Isolators in the centre's plane: the rotating force at the centre drives x and y
    alone, T = √(1 + (2ζr)²) / √((1 − r²)² + (2ζr)²), r = ω/ωn."""
    r = transmitted_forces(_body_on_springs(), speeds=41)
    wn = math.sqrt(4 * K / M)
    zeta = 4 * C / (2 * math.sqrt(4 * K * M))
    for rpm, t, fx, ux in zip(
        r.speed_rpm,
        r.transmissibility,
        r.floor_total_n["x"],
        r.unbalance_force_n["x"],
        strict=True,
    ):
        s = 2 * math.pi * rpm / 60 / wn
        closed = math.sqrt(1 + (2 * zeta * s) ** 2) / math.sqrt(
            (1 - s * s) ** 2 + (2 * zeta * s) ** 2
        )
        # a 6 × 6 complex solve and a few products: relative error ~1e-14
        assert t == pytest.approx(closed, rel=1e-10)
        assert fx == pytest.approx(closed * ux, rel=1e-10)
        assert ux == pytest.approx(U * (2 * math.pi * rpm / 60) ** 2, rel=1e-13)
    assert r.nominal_transmissibility == r.transmissibility[r.speed_rpm.index(1500.0)]
    # by symmetry the four isolators share the floor force equally
    for e in r.elements:
        np.testing.assert_allclose(np.array(e.force_n["x"]) * 4, r.floor_total_n["x"], rtol=1e-10)


def _newton_check(machine: Machine, speeds: int) -> int:
    """Σ floor forces = Σ unbalance forces + ω² Σ m x_cm for each harmonic at every speed of
    the sweep; returns the number of harmonics checked."""
    mats = assemble(machine, sparse=False)
    masses = np.array([b.mass for b in machine.bodies])
    checked = 0
    for rpm in transmitted_forces(machine, speeds=speeds).speed_rpm:
        hs = unbalance_harmonics(machine, mats.B, mats.C, mats.M, rpm)
        for h, fh in zip(hs, floor_harmonics(machine, mats.operator, hs), strict=True):
            x_cm = h.q.reshape(-1, 6)[:, :3]
            newton = h.force + h.omega**2 * (masses[:, None] * x_cm).sum(axis=0)
            floor = fh.force.sum(axis=0)
            # both sides are sums of terms of the size of the largest force: 1e-9 of it
            scale = max(np.abs(h.force).max(), np.abs(floor).max())
            assert np.abs(floor - newton).max() <= 1e-9 * scale, rpm
            checked += 1
    return checked


def test_newton_on_one_body_with_rocking_and_gyroscopic_coupling():
    """Isolators below the centre and an off-centre unbalance couple rocking in."""
    rotor = {"body": "frame", "axis": [0, 0, 1], "unbalance_kg_m": U,
             "unbalance_point": [0.1, 0.0, 0.2],
             "speed_rpm": {"min": 0, "max": 6000, "nominal": 2950}}  # fmt: skip
    assert _newton_check(_body_on_springs(z=-0.25, rotors=[rotor]), speeds=60) >= 60


def test_newton_on_fd3_with_two_rotors(fd3: Machine):
    assert _newton_check(fd3, speeds=30) >= 2 * 29  # the spindle's and the rotor's


def test_amplitudes_sum_the_rotors_in_power(fd3: Machine):
    r = transmitted_forces(fd3, speeds=12)
    mats = assemble(fd3, sparse=False)
    j = r.speed_rpm.index(r.nominal_rpm)
    hs = unbalance_harmonics(fd3, mats.B, mats.C, mats.M, r.nominal_rpm)
    floor = [fh.force.sum(axis=0) for fh in floor_harmonics(fd3, mats.operator, hs)]
    assert len(floor) == 2
    expected = np.sqrt(sum(np.abs(f) ** 2 for f in floor))
    got = [r.floor_total_n[a][j] for a in "xyz"]
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert r.nominal_floor_total_n == pytest.approx(float(np.linalg.norm(expected)), rel=1e-12)
    # the same speeds as the unbalance response: the two describe one sweep
    assert r.speed_rpm == unbalance_response(fd3, speeds=12).speed_rpm
    assert [e.name for e in r.elements] == [f"isolator-{i}" for i in range(1, 5)]


def test_no_unbalance_gives_no_force_and_zero_transmissibility():
    rotor = {"body": "frame", "axis": [0, 0, 1], "speed_rpm": {"min": 0, "max": 10, "nominal": 5}}
    r = transmitted_forces(_body_on_springs(rotors=[rotor]), speeds=5)
    assert r.transmissibility == [0.0] * len(r.speed_rpm)
    assert max(r.floor_total_n["z"]) == 0.0
