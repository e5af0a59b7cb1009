"""Bundled machine definitions (JSON files beside this module)."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from ..issues import ModelError


def preset_names() -> list[str]:
    """Names of the bundled presets (file stems), sorted."""
    files = resources.files(__name__).iterdir()
    return sorted(f.name.removesuffix(".json") for f in files if f.name.endswith(".json"))


@cache
def _load(name: str) -> str:
    return (resources.files(__name__) / f"{name}.json").read_text(encoding="utf-8")


def preset_dict(name: str) -> dict[str, Any]:
    """The JSON definition of a preset (a fresh copy); ModelError if unknown."""
    if name not in preset_names():
        raise ModelError.single(
            "preset", f"unknown preset {name!r} (known: {', '.join(preset_names())})"
        )
    data: dict[str, Any] = json.loads(_load(name))
    return data
