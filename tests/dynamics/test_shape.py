"""Mode-shape drawing: equivalent boxes from inertia, rigid motion, the automatic scale."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from app import figures
from app.dynamics import load_preset, modal_analysis
from app.dynamics.shape import (
    AUTO_FRACTION,
    MAX_ANGLE,
    MIN_ASPECT,
    box_corners,
    equivalent_box,
    move_rigidly,
)


def box_inertia(mass: float, half: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """Closed form: a uniform box of half-sides a, b, c has I = m/3 diag(b²+c², a²+c², a²+b²)
    in its own axes; rotated into the reference axes by ``rot``."""
    a2, b2, c2 = half**2
    own = mass / 3.0 * np.diag([b2 + c2, a2 + c2, a2 + b2])
    return rot @ own @ rot.T


@settings(max_examples=60, deadline=None)
@given(
    mass=st.floats(0.1, 1e4),
    half=st.lists(st.floats(0.01, 3.0), min_size=3, max_size=3),
    quat=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
        lambda v: np.linalg.norm(v) > 0.1
    ),
)
def test_a_box_s_own_inertia_gives_its_sides_back(mass, half, quat):
    half = np.array(half)
    rot = Rotation.from_quat(quat).as_matrix()
    got, axes = equivalent_box(mass, box_inertia(mass, half, rot))
    if half.min() < MIN_ASPECT * half.max() * 1.01:
        return  # clamped by design: tested below
    # eigh's rounding: relative 1e-9 on moments whose spread is at most 900:1 here
    assert np.sort(got) == pytest.approx(np.sort(half), rel=1e-6)
    # the axes put the same box back: its inertia in reference axes is the given one
    assert box_inertia(mass, got, axes) == pytest.approx(
        box_inertia(mass, half, rot), abs=1e-9 * mass * 9
    )
    assert np.linalg.det(axes) == pytest.approx(1.0)


def test_a_degenerate_inertia_is_clamped_to_a_visible_solid():
    # a thin plate 2 × 1 m: I3 = I1 + I2 exactly, the thickness half-side is 0
    m = 10.0
    inertia = np.diag([m * 0.5**2 / 3, m * 1.0**2 / 3, m * (1.0 + 0.25) / 3])
    half, _ = equivalent_box(m, inertia)
    assert sorted(half) == pytest.approx([MIN_ASPECT * 1.0, 0.5, 1.0], rel=1e-6)


def test_corners_are_the_box_and_a_rigid_move_keeps_its_edges():
    half = np.array([0.3, 0.2, 0.1])
    c = box_corners(half, np.eye(3))
    assert c.min(axis=0) == pytest.approx(-half) and c.max(axis=0) == pytest.approx(half)
    q = np.array([0.01, -0.02, 0.03, 0.4, -0.2, 0.7])  # a large rotation: stays rigid
    moved = move_rigidly(c, np.zeros(3), q, 1.0)
    d0 = np.linalg.norm(c[:, None] - c[None], axis=2)
    d1 = np.linalg.norm(moved[:, None] - moved[None], axis=2)
    assert d1 == pytest.approx(d0, abs=1e-12)
    # small motion: the first-order u + θ × r
    small = move_rigidly(c, np.zeros(3), q, 1e-6) - c
    assert small / 1e-6 == pytest.approx(q[:3] + np.cross(q[3:], c), abs=1e-5)


@pytest.fixture(scope="module")
def fd3():
    machine = load_preset("fd3")
    return machine, json.loads(json.dumps(modal_analysis(machine).to_dict()))


@pytest.mark.parametrize("index", range(1, 19))
def test_auto_scale_shows_every_mode_s_largest_displacement_clearly(fd3, index):
    """Every FD-3 mode, local ones included: at the auto scale the largest displacement of a
    drawn point (box corners and element ends), measured on the figure itself (the frame at
    phase 0 against the rest picture), is 10–15 % of the machine's bounding size — or, for
    a small body that would have to whirl round for that (the free rotors' spin, the rotor's
    tilt at 119 Hz), the body turns by MAX_ANGLE: a plainly visible 34°."""
    machine, modal = fd3
    fig = json.loads(figures.mode_figure(machine, modal, index).to_json())

    def points(trace):
        return np.array(
            [
                [x, y, z]
                for x, y, z in zip(trace["x"], trace["y"], trace["z"], strict=True)
                if x is not None
            ]
        )

    rest = np.vstack([points(fig["data"][0]), points(fig["data"][1])])
    moved = np.vstack([points(fig["frames"][0]["data"][0]), points(fig["frames"][0]["data"][2])])
    size = np.ptp(rest, axis=0).max()
    ratio = np.linalg.norm(moved - rest, axis=1).max() / size
    # AUTO_FRACTION = 12 % to first order; the finite rotation moves points by at most a
    # few % less or more: the band asked for is 10–15 %
    q = np.array(modal["modes"][index - 1]["shape"]).reshape(-1, 6)
    angle = fig["layout"]["meta"]["scale"] * np.abs(q[:, 3:]).max()
    if ratio < 0.10:
        assert angle == pytest.approx(MAX_ANGLE, rel=1e-9)
    else:
        assert ratio <= 0.15 and angle <= MAX_ANGLE * (1 + 1e-9), (ratio, angle)
    meta = fig["layout"]["meta"]
    assert size == pytest.approx(meta["size_m"])  # the figure's size is the drawn one
    assert meta["scale"] == pytest.approx(
        min(AUTO_FRACTION * size / meta["peak_m"], MAX_ANGLE / np.abs(q[:, 3:]).max())
    )


def test_elastic_modes_of_fd3_mostly_reach_the_full_fraction(fd3):
    """The angle cap is the exception: 14 of FD-3's 16 elastic modes show at 12 %."""
    machine, modal = fd3
    full = 0
    for index, mode in enumerate(modal["modes"], start=1):
        if not mode["rigid_body"]:
            meta = json.loads(figures.mode_figure(machine, modal, index, frames=0).to_json())
            meta = meta["layout"]["meta"]
            full += meta["scale"] * meta["peak_m"] == pytest.approx(AUTO_FRACTION * meta["size_m"])
    assert full == 14


def test_an_explicit_scale_is_kept_and_boxes_have_the_bodies_inertia(fd3):
    machine, modal = fd3
    fig = json.loads(figures.mode_figure(machine, modal, 3, scale=5.0, frames=0).to_json())
    assert "× 5" in fig["layout"]["title"]["text"] and "frames" not in fig
    rest = fig["data"][0]
    pts = np.array([rest["x"], rest["y"], rest["z"]]).T.reshape(-1, 8, 3)
    for body, corners in zip(machine.bodies, pts, strict=True):
        # the box drawn has the body's mass centre and, as a uniform box, its inertia
        assert corners.mean(axis=0) == pytest.approx(body.position, abs=1e-12)
        rel = corners - body.position
        # a uniform box's inertia from its 8 corners: I = m/3 · (tr(S) 1 − S), S = Σ r rᵀ / 8
        s = rel.T @ rel / 8
        inertia = body.mass / 3 * (np.trace(s) * np.eye(3) - s)
        assert inertia == pytest.approx(
            body.inertia, rel=1e-6, abs=1e-9 * np.abs(body.inertia).max()
        )
