"""Drawing a mode shape: each rigid body as its equivalent uniform box, and the automatic
displacement scale. SI units: m, kg, kg·m²."""

from __future__ import annotations

from typing import Any

import numpy as np

FloatArray = np.ndarray[Any, np.dtype[np.float64]]

#: A box's smallest half-side as a fraction of its largest: a rod or a plate (degenerate
#: inertia, I1 = I2 + I3) is still drawn as a visible solid.
MIN_ASPECT = 0.05

#: The automatic scale makes the largest point displacement this fraction of the machine's
#: size (the largest extent of its bounding box).
AUTO_FRACTION = 0.12

#: The 12 triangles of a box whose corners are numbered by the bits (x, y, z) of 0…7.
BOX_TRIANGLES = np.array(
    [
        [0, 1, 3], [0, 3, 2],  # x = −a
        [4, 6, 7], [4, 7, 5],  # x = +a
        [0, 4, 5], [0, 5, 1],  # y = −b
        [2, 3, 7], [2, 7, 6],  # y = +b
        [0, 2, 6], [0, 6, 4],  # z = −c
        [1, 5, 7], [1, 7, 3],  # z = +c
    ]
)  # fmt: skip

#: The 12 edges of such a box, as pairs of corners.
BOX_EDGES = np.array(
    [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]]
)


def equivalent_box(mass: float, inertia: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The uniform box of ``mass`` (kg) with the inertia tensor ``inertia`` (kg·m², about
    the centre of mass): its half-sides (m) along the principal axes, and those axes as the
    columns of a rotation matrix (body frame). A box of half-sides a, b, c has
    I1 = m(b² + c²)/3 …, so a² = (3/2)(I2 + I3 − I1)/m; a half-side the triangle
    inequality leaves at (or, by rounding, below) zero is clamped to MIN_ASPECT of the
    largest."""
    sym = 0.5 * (np.asarray(inertia, dtype=float) + np.asarray(inertia, dtype=float).T)
    moments, axes = np.linalg.eigh(sym)
    total = float(moments.sum())
    squares = 1.5 * (total - 2.0 * moments) / mass
    half = np.sqrt(np.clip(squares, 0.0, None))
    half = np.maximum(half, MIN_ASPECT * float(half.max()))
    if np.linalg.det(axes) < 0:  # a proper rotation
        axes[:, 2] = -axes[:, 2]
    return half, axes


def box_corners(half: FloatArray, axes: FloatArray) -> FloatArray:
    """The 8 corners (8, 3) of a box with ``half``-sides along ``axes``' columns, numbered by
    the bits (x, y, z) of 0…7, relative to its centre (body frame, m)."""
    signs = np.array([[(k >> 2) & 1, (k >> 1) & 1, k & 1] for k in range(8)]) * 2.0 - 1.0
    result: FloatArray = (signs * half) @ axes.T
    return result


def move_rigidly(points: FloatArray, centre: FloatArray, q: FloatArray, f: float) -> FloatArray:
    """``points`` (n, 3, relative to ``centre``) of a body moved by f × its 6 DOF ``q``
    (u, θ): translated by f·u and turned by the finite rotation f·θ, so the body stays
    rigid at any scale (the small-motion u + θ × r is its first-order form)."""
    from scipy.spatial.transform import Rotation

    turned = Rotation.from_rotvec(f * q[3:]).apply(points)
    result: FloatArray = centre + f * q[:3] + turned
    return result


#: The largest rotation the automatic scale gives a body, rad: beyond it a small body's spin
#: (a free rotor's rigid-body mode) would whirl round instead of showing the shape.
MAX_ANGLE = 0.6


def auto_scale(
    size: float, peak: float, peak_angle: float = 0.0, fraction: float = AUTO_FRACTION
) -> float:
    """The displacement scale at which the largest point displacement ``peak`` (m per unit
    modal amplitude) is ``fraction`` of the machine's ``size`` (m), unless a body would
    then turn by more than MAX_ANGLE (``peak_angle``: its largest rotation, rad per unit
    amplitude); 1 for a mode that moves nothing."""
    scale = fraction * size / peak if peak > 0 else 1.0
    return min(scale, MAX_ANGLE / peak_angle) if peak_angle > 0 else scale
