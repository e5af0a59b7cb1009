"""The body helpers (app/dynamics/solids.py) against closed forms and against an
independent reference: the inertia tensor of a uniform solid by Monte-Carlo integration
over points drawn uniformly in it (seeded)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.dynamics import Machine, ModelError, modal_analysis
from app.dynamics.solids import (
    box_inertia,
    box_mount_points,
    cylinder_inertia,
    inertia_tensor,
    solid_inertia,
)

#: Monte-Carlo points per solid. A moment's estimate has a relative standard error of
#: about 1/sqrt(N) (x² + y² has a coefficient of variation under 1): 1.6e-3 here, so the
#: tolerance of 1 % is over 6 standard errors (a seeded run, not a flaky bound), and any
#: wrong factor in a formula (1/2 for 1/4, 3r² for r²) is off by far more than 1 %.
N = 400_000
MC_REL = 1e-2


def _tensor(points: np.ndarray, mass: float) -> np.ndarray:
    """Inertia tensor about the origin of ``mass`` spread evenly over ``points`` (N, 3):
    m/N · Σ (|r|² 1 − r rᵀ)."""
    r2 = np.einsum("ij,ij->i", points, points)
    return mass / len(points) * (np.eye(3) * r2.sum() - points.T @ points)


def _box_points(a: float, b: float, c: float, rng: np.random.Generator) -> np.ndarray:
    return (rng.random((N, 3)) - 0.5) * np.array([a, b, c])


def _cylinder_points(
    radius: float, length: float, axis: int, rng: np.random.Generator
) -> np.ndarray:
    """Uniform in the cylinder: rejection from its bounding box, the axis along ``axis``."""
    pts = (rng.random((2 * N, 3)) - 0.5) * np.array([2 * radius, 2 * radius, length])
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= radius][:N]
    assert len(pts) == N  # π/4 of 2N points are inside
    return np.roll(pts, axis - 2, axis=1)  # local z onto the wanted axis


def test_box_closed_form() -> None:
    a, b, c, m = 0.8, 0.6, 0.5, 250.0
    ix, iy, iz = box_inertia(a, b, c, m)
    assert ix == pytest.approx(m * (b**2 + c**2) / 12, rel=1e-15)
    assert iy == pytest.approx(m * (a**2 + c**2) / 12, rel=1e-15)
    assert iz == pytest.approx(m * (a**2 + b**2) / 12, rel=1e-15)
    # a cube: all three m a²/6
    assert box_inertia(1.0, 1.0, 1.0, 6.0) == pytest.approx((1.0, 1.0, 1.0), rel=1e-15)


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_cylinder_closed_form(axis: str) -> None:
    r, L, m = 0.18, 1.2, 150.0
    moments = cylinder_inertia(r, L, m, axis)  # type: ignore[arg-type]
    k = "xyz".index(axis)
    assert moments[k] == pytest.approx(m * r**2 / 2, rel=1e-15)
    for j in {0, 1, 2} - {k}:
        assert moments[j] == pytest.approx(m * (3 * r**2 + L**2) / 12, rel=1e-15)


def test_box_against_monte_carlo() -> None:
    rng = np.random.default_rng(20261224)
    a, b, c, m = 1.6, 0.7, 0.2, 320.0
    ref = _tensor(_box_points(a, b, c, rng), m)
    np.testing.assert_allclose(np.diag(ref), box_inertia(a, b, c, m), rtol=MC_REL)
    # the principal axes are the box's edges: the products of inertia are ~0
    assert np.max(np.abs(ref - np.diag(np.diag(ref)))) < MC_REL * np.min(np.diag(ref))


@pytest.mark.parametrize("axis", ["x", "y", "z"])
def test_cylinder_against_monte_carlo(axis: str) -> None:
    rng = np.random.default_rng(7 + "xyz".index(axis))
    r, L, m = 0.18, 1.2, 150.0
    ref = _tensor(_cylinder_points(r, L, "xyz".index(axis), rng), m)
    ours = cylinder_inertia(r, L, m, axis)  # type: ignore[arg-type]
    np.testing.assert_allclose(np.diag(ref), ours, rtol=MC_REL)


def test_the_monte_carlo_reference_tells_a_wrong_formula() -> None:
    """The reference can fail: a thin-rod moment (m L²/12, no 3r² term) or a thin-shell
    polar moment (m r²) are refused by it for a squat cylinder."""
    rng = np.random.default_rng(3)
    r, L, m = 0.3, 0.4, 10.0
    ref = np.diag(_tensor(_cylinder_points(r, L, 2, rng), m))
    assert abs(ref[0] / (m * L**2 / 12) - 1) > 10 * MC_REL
    assert abs(ref[2] / (m * r**2) - 1) > 10 * MC_REL
    assert ref == pytest.approx(cylinder_inertia(r, L, m, "z"), rel=MC_REL)


def test_inertia_tensor_is_diagonal_and_valid_in_a_machine() -> None:
    moments = cylinder_inertia(0.2, 0.1, 12.0, "y")
    tensor = inertia_tensor(moments)
    assert tensor == [[moments[0], 0, 0], [0, moments[1], 0], [0, 0, moments[2]]]
    Machine.from_dict({"name": "disc", "bodies": [{"name": "d", "mass": 12.0, "inertia": tensor}]})


def test_box_mount_points_are_the_bottom_corners_inset() -> None:
    pts = box_mount_points(0.8, 0.6, 0.5, inset=0.05)
    want = [(0.35, 0.25, -0.25), (0.35, -0.25, -0.25), (-0.35, 0.25, -0.25), (-0.35, -0.25, -0.25)]
    assert np.array(pts) == pytest.approx(np.array(want), abs=1e-15)
    assert box_mount_points(2.0, 1.0, 0.4, face="top") == [
        (1.0, 0.5, 0.2), (1.0, -0.5, 0.2), (-1.0, 0.5, 0.2), (-1.0, -0.5, 0.2)
    ]  # fmt: skip


def test_a_box_on_isolators_at_its_mount_points_bounces_at_the_closed_form() -> None:
    """Points from the helper are symmetric about the centre of mass, so the bounce is
    decoupled: f = sqrt(4 kz / m) / 2π, to 1e-9 (the eigen-solver's rounding is ~1e-14)."""
    a, b, c, m, kz = 0.9, 0.5, 0.4, 180.0, 2.2e5
    elements = [
        {"name": f"i{i}", "body_a": "box", "point_a": list(p), "stiffness": [8e4, 9e4, kz],
         "damping": [0, 0, 0]}
        for i, p in enumerate(box_mount_points(a, b, c, inset=0.04))
    ]  # fmt: skip
    body = {"name": "box", "mass": m, "inertia": inertia_tensor(box_inertia(a, b, c, m))}
    r = modal_analysis(Machine.from_dict({"name": "b", "bodies": [body], "elements": elements}))
    z = r.dof_labels.index("box.z")
    bounce = int(np.argmax(r.energy[z]))
    assert r.energy[z, bounce] > 1 - 1e-12
    assert r.frequencies_hz[bounce] == pytest.approx(
        math.sqrt(4 * kz / m) / (2 * math.pi), rel=1e-9
    )


@pytest.mark.parametrize(
    ("call", "paths"),
    [
        (lambda: box_inertia(0.0, 1.0, 1.0, 1.0), ["a"]),
        (lambda: box_inertia(1.0, -1.0, math.nan, 0.0), ["b", "c", "mass"]),
        (lambda: cylinder_inertia(0.1, 0.2, -3.0), ["mass"]),
        (lambda: cylinder_inertia(math.inf, 0.2, 3.0), ["radius"]),
        (lambda: cylinder_inertia(0.1, 0.2, 3.0, "w"), ["axis"]),  # type: ignore[arg-type]
        (lambda: box_mount_points(1.0, 0.4, 0.3, inset=0.2), ["inset"]),
        (lambda: box_mount_points(1.0, 0.4, 0.3, inset=-0.01), ["inset"]),
        (lambda: box_mount_points(1.0, 0.4, 0.3, face="side"), ["face"]),  # type: ignore[arg-type]
    ],
)
def test_bad_input_names_each_field(call, paths: list[str]) -> None:
    with pytest.raises(ModelError) as e:
        call()
    assert [i.path for i in e.value.issues] == paths


def test_the_inset_just_below_half_the_shorter_edge_is_accepted() -> None:
    pts = box_mount_points(1.0, 0.4, 0.3, inset=0.199)
    assert pts[0] == pytest.approx((0.301, 0.001, -0.15), abs=1e-15)


def test_solid_inertia_dispatches_by_shape() -> None:
    assert solid_inertia("box", 250.0, a=0.8, b=0.6, c=0.5) == box_inertia(0.8, 0.6, 0.5, 250.0)
    got = solid_inertia("cylinder", 9.0, "x", radius=0.1, length=0.3, a=None)
    assert got == cylinder_inertia(0.1, 0.3, 9.0, "x")


@pytest.mark.parametrize(
    ("shape", "dims", "issues"),
    [
        ("box", {"a": 1.0, "b": 1.0}, [("c", "required for a box")]),
        ("cylinder", {"radius": 0.1, "length": 1.0, "a": 1.0},
         [("a", "not a dimension of a cylinder")]),
        ("cylinder", {}, [("radius", "required for a cylinder"),
                          ("length", "required for a cylinder")]),
        ("sphere", {"radius": 1.0}, [("shape", "must be box or cylinder")]),
    ],
)  # fmt: skip
def test_solid_inertia_names_missing_and_foreign_dimensions(shape, dims, issues) -> None:
    with pytest.raises(ModelError) as e:
        solid_inertia(shape, 1.0, **dims)
    assert [(i.path, i.rule) for i in e.value.issues] == issues
