"""/api/presets: the bundled machine definitions."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app.dynamics import ModelError, preset_dict, preset_names
from app.errors import NotFound
from app.schemas import MachineDefinition, PresetSummary

from .common import errors
from .deps import VIEWER

router = APIRouter(prefix="/api/presets", tags=["presets"])


@router.get(
    "", response_model=list[PresetSummary], summary="Bundled presets", dependencies=[VIEWER]
)
def list_presets() -> list[PresetSummary]:
    out = []
    for name in preset_names():
        d = preset_dict(name)
        out.append(
            PresetSummary(name=name, machine=d["name"], description=d.get("description", ""))
        )
    return out


@router.get(
    "/{name}",
    response_model=MachineDefinition,
    response_model_exclude_unset=True,
    responses=errors(404),
    summary="A preset's machine definition",
    dependencies=[VIEWER],
)
def get_preset(name: str) -> dict[str, Any]:
    try:
        return preset_dict(name)
    except ModelError:
        raise NotFound(
            f"unknown preset {name!r} (known: {', '.join(preset_names())})", "name"
        ) from None
