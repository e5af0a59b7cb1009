"""Bundled machine definitions (JSON files beside this module): the FD-3 reference machine,
the design templates (``body-on-isolators``, ``motor-pump``, ``rotor-on-frame``) and the
``blank`` machine to start a design from scratch."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from ..issues import ModelError


def preset_names() -> list[str]:
    """Names of the bundled presets (file stems): FD-3 first (the machine every database is
    seeded with, the menu's default), then the others by name."""
    files = resources.files(__name__).iterdir()
    names = [f.name.removesuffix(".json") for f in files if f.name.endswith(".json")]
    return sorted(names, key=lambda n: (n != "fd3", n))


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
