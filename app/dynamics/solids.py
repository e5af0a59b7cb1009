"""Body helpers: the mass properties and mount points of uniform solids (SI units).

A body's frame has its origin at the centre of mass and its axes along the solid's edges
(box) or with one axis along the solid's axis (cylinder), so the inertia tensor is
diagonal: :func:`inertia_tensor` makes the definition's 3×3 ``inertia`` from the
principal moments. Every function refuses a bad input with a :class:`ModelError` naming
the argument, as the API's request fields are named.
"""

from __future__ import annotations

import math
from typing import Literal

from .issues import Issue, ModelError

Axis = Literal["x", "y", "z"]
Shape = Literal["box", "cylinder"]
#: The dimensions each shape takes (the arguments of :func:`solid_inertia`).
DIMENSIONS: dict[str, tuple[str, ...]] = {"box": ("a", "b", "c"), "cylinder": ("radius", "length")}
AXES: tuple[Axis, ...] = ("x", "y", "z")
Vector = tuple[float, float, float]


def _positive(**values: float) -> None:
    """ModelError listing each value that is not a finite number > 0."""
    bad = [Issue(k, "must be > 0") for k, v in values.items() if not (math.isfinite(v) and v > 0)]
    if bad:
        raise ModelError(bad)


def box_inertia(a: float, b: float, c: float, mass: float) -> Vector:
    """Principal moments (kg·m²) about x, y, z of a uniform solid box of edges a, b, c (m)
    along x, y, z and mass (kg): m(b²+c²)/12, m(a²+c²)/12, m(a²+b²)/12."""
    _positive(a=a, b=b, c=c, mass=mass)
    return (
        mass * (b * b + c * c) / 12.0,
        mass * (a * a + c * c) / 12.0,
        mass * (a * a + b * b) / 12.0,
    )


def cylinder_inertia(radius: float, length: float, mass: float, axis: Axis = "z") -> Vector:
    """Principal moments (kg·m²) about x, y, z of a uniform solid cylinder of radius and
    length (m) and mass (kg) whose axis is ``axis``: m r²/2 about its axis and
    m(3r² + L²)/12 about the two axes across it."""
    _positive(radius=radius, length=length, mass=mass)
    if axis not in AXES:
        raise ModelError.single("axis", "must be one of x, y, z")
    along = mass * radius * radius / 2.0
    across = mass * (3.0 * radius * radius + length * length) / 12.0
    moments = [across, across, across]
    moments[AXES.index(axis)] = along
    return (moments[0], moments[1], moments[2])


def solid_inertia(shape: Shape, mass: float, axis: Axis = "z", **dims: float | None) -> Vector:
    """Principal moments (kg·m²) of a uniform ``shape`` of ``mass`` (kg) from its dimensions
    (m): a, b, c for a box (:func:`box_inertia`), radius and length for a cylinder along
    ``axis`` (:func:`cylinder_inertia`). ModelError naming each dimension that is missing
    or belongs to the other shape."""
    if shape not in DIMENSIONS:
        raise ModelError.single("shape", "must be box or cylinder")
    wanted = DIMENSIONS[shape]
    issues = [Issue(k, f"required for a {shape}") for k in wanted if dims.get(k) is None]
    issues += [
        Issue(k, f"not a dimension of a {shape}")
        for k, v in dims.items()
        if v is not None and k not in wanted
    ]
    if issues:
        raise ModelError(issues)
    d = {k: float(dims[k]) for k in wanted}  # type: ignore[arg-type]
    if shape == "box":
        return box_inertia(d["a"], d["b"], d["c"], mass)
    return cylinder_inertia(d["radius"], d["length"], mass, axis)


def inertia_tensor(moments: Vector) -> list[list[float]]:
    """The definition's 3×3 ``inertia`` (kg·m²) of principal moments about x, y, z."""
    ix, iy, iz = moments
    return [[ix, 0.0, 0.0], [0.0, iy, 0.0], [0.0, 0.0, iz]]


def box_mount_points(
    a: float, b: float, c: float, inset: float = 0.0, face: Literal["bottom", "top"] = "bottom"
) -> list[Vector]:
    """The four corners (m, in the body's frame: origin at the centre of a uniform box of
    edges a, b, c along x, y, z) of its bottom (z = −c/2) or top (z = +c/2) face, moved
    ``inset`` (m) inwards along x and y: (+x, +y), (+x, −y), (−x, +y), (−x, −y)."""
    _positive(a=a, b=b, c=c)
    if not (math.isfinite(inset) and 0.0 <= inset < min(a, b) / 2.0):
        raise ModelError.single("inset", "must be ≥ 0 and less than half the shorter edge")
    if face not in ("bottom", "top"):
        raise ModelError.single("face", "must be bottom or top")
    x, y = a / 2.0 - inset, b / 2.0 - inset
    z = -c / 2.0 if face == "bottom" else c / 2.0
    return [(sx * x, sy * y, z) for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
