"""/api/schema: the machine format's JSON Schema (the editor builds its columns from it)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app.dynamics.definition import machine_json_schema
from app.schemas import JsonSchemaDocument

from .deps import VIEWER

router = APIRouter(prefix="/api/schema", tags=["presets"])


@router.get(
    "/machine",
    response_model=JsonSchemaDocument,
    response_model_by_alias=True,
    response_model_exclude_unset=True,
    summary="JSON Schema of a machine definition (fields with label, unit, description)",
    dependencies=[VIEWER],
)
def machine_schema() -> dict[str, Any]:
    return machine_json_schema()
