"""Requests and responses of the body helpers (:mod:`app.dynamics.solids`): a body's
mass-inertia from a uniform solid, and mount points from its size. The field names are
the core functions' argument names, so a rule the core checks names the same field."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from app.dynamics.definition import FiniteFloat, Matrix3, Vector3

#: Bounds that keep the products finite and the request a machine's (a 10 km box, 1e9 kg).
Length = Annotated[FiniteFloat, Field(gt=0, le=1e4, json_schema_extra={"unit": "m"})]
Mass = Annotated[FiniteFloat, Field(gt=0, le=1e9, json_schema_extra={"unit": "kg"})]


class _In(BaseModel):
    model_config = ConfigDict(extra="forbid")


class InertiaRequest(_In):
    """A uniform solid: a box (edges a, b, c along the body's x, y, z) or a cylinder
    (radius and length, its axis along the body's ``axis``)."""

    model_config = ConfigDict(
        json_schema_extra={
            "examples": [
                {"shape": "box", "mass": 250, "a": 0.8, "b": 0.6, "c": 0.5},
                {"shape": "cylinder", "mass": 150, "radius": 0.18, "length": 1.2, "axis": "x"},
            ]
        }
    )

    shape: Literal["box", "cylinder"] = Field(description="the solid")
    mass: Mass = Field(description="mass, kg (> 0)")
    a: Length | None = Field(None, description="box: edge along x, m (> 0)")
    b: Length | None = Field(None, description="box: edge along y, m (> 0)")
    c: Length | None = Field(None, description="box: edge along z, m (> 0)")
    radius: Length | None = Field(None, description="cylinder: radius, m (> 0)")
    length: Length | None = Field(None, description="cylinder: length along its axis, m (> 0)")
    axis: Literal["x", "y", "z"] = Field("z", description="cylinder: the body axis it lies along")


class InertiaOut(BaseModel):
    """The solid's mass properties, ready for a body's ``mass`` and ``inertia``."""

    mass: float = Field(description="the mass asked for, kg")
    principal_moments: Vector3 = Field(description="moments about the body's x, y, z, kg·m²")
    inertia: Matrix3 = Field(
        description="the body's 3×3 inertia tensor (diagonal: axes along the solid's), kg·m²"
    )


class MountPointsRequest(_In):
    """The corners of a box-shaped body's bottom or top face, moved inwards by inset."""

    model_config = ConfigDict(
        json_schema_extra={"examples": [{"a": 0.8, "b": 0.6, "c": 0.5, "inset": 0.05}]}
    )

    a: Length = Field(description="edge along x, m (> 0)")
    b: Length = Field(description="edge along y, m (> 0)")
    c: Length = Field(description="edge along z, m (> 0)")
    inset: Annotated[FiniteFloat, Field(ge=0, le=1e4)] = Field(
        0.0,
        description="distance in from the edges along x and y, m (≥ 0, under half the "
        "shorter of a and b)",
    )
    face: Literal["bottom", "top"] = Field("bottom", description="z = −c/2 or z = +c/2")


class MountPointsOut(BaseModel):
    """Four points in the body's frame (origin at its centre of mass), m."""

    points: list[Vector3] = Field(
        description="(+x, +y), (+x, −y), (−x, +y), (−x, −y) corners, m, body frame"
    )
