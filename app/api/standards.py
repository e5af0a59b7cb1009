"""/api/standards: the vibration severity standards (app/dynamics/operating.py), read-only."""

from __future__ import annotations

from fastapi import APIRouter

from app.dynamics.operating import DEFAULT_STANDARD, SEVERITY_STANDARDS
from app.schemas import StandardOut

from .deps import VIEWER

router = APIRouter(prefix="/api/standards", tags=["presets"])


@router.get(
    "",
    response_model=list[StandardOut],
    summary="Vibration severity standards: key, label, zone boundaries (mm/s RMS), default first",
    dependencies=[VIEWER],
)
def list_standards() -> list[StandardOut]:
    """Every severity standard the API accepts as ``standard``, in the core's order (the
    default first), with its zone boundaries A/B, B/C, C/D in mm/s RMS."""
    return [
        StandardOut(
            key=s.key,
            label=s.label,
            default=s.key == DEFAULT_STANDARD,
            zone_limits_mm_s=s.limits_mm_s,
        )
        for s in SEVERITY_STANDARDS
    ]
