"""/api/bodies: the body helpers of the editor (mass-inertia of a uniform solid, mount
points from a body's size), computed by the core (:mod:`app.dynamics.solids`)."""

from __future__ import annotations

from fastapi import APIRouter

from app.dynamics.solids import DIMENSIONS, box_mount_points, inertia_tensor, solid_inertia
from app.schemas.bodies import InertiaOut, InertiaRequest, MountPointsOut, MountPointsRequest

from .common import errors
from .deps import VIEWER

router = APIRouter(prefix="/api/bodies", tags=["bodies"])


@router.post(
    "/inertia",
    response_model=InertiaOut,
    responses=errors(422),
    summary="A body's mass and inertia tensor from a uniform solid box or cylinder",
    dependencies=[VIEWER],
)
def inertia(request: InertiaRequest) -> InertiaOut:
    """Principal moments and the 3×3 inertia tensor (kg·m²) of a uniform solid box
    (m(b²+c²)/12, …) or cylinder (m r²/2 about its axis, m(3r²+L²)/12 across); 422 naming
    a dimension the shape needs and lacks, or one it does not take."""
    dims = {k: getattr(request, k) for k in sorted({k for v in DIMENSIONS.values() for k in v})}
    moments = solid_inertia(request.shape, request.mass, request.axis, **dims)
    return InertiaOut(
        mass=request.mass, principal_moments=list(moments), inertia=inertia_tensor(moments)
    )


@router.post(
    "/mount-points",
    response_model=MountPointsOut,
    responses=errors(422),
    summary="The four corners of a box-shaped body's bottom or top face, inset",
    dependencies=[VIEWER],
)
def mount_points(request: MountPointsRequest) -> MountPointsOut:
    """Attachment points (m, body frame) for four isolators or feet; 422 at ``inset`` when
    it is not under half the shorter edge."""
    points = box_mount_points(request.a, request.b, request.c, request.inset, request.face)
    return MountPointsOut(points=[list(p) for p in points])
