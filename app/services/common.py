"""Shared service steps: limits, validation through the core, canonical hashing."""

from __future__ import annotations

import hashlib
import json
from typing import Any

from app.config import Settings
from app.dynamics import Machine, ModelError

from .compute import dumps
from .errors import LimitExceeded

__all__ = ["canonical_json", "check_size", "content_hash", "dumps", "validated"]

#: Bump when the numerical results of the core change, so cached results are recomputed.
CORE_RESULTS_VERSION = "2"  # 2: exact resonance zones, tracked Campbell modes


def canonical_json(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def content_hash(data: Any) -> str:
    """SHA-256 of the canonical JSON of ``data``."""
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()


def check_size(definition: dict[str, Any], settings: Settings, prefix: str = "") -> None:
    """Bodies and elements per machine within the configured limits."""
    n_bodies = len(definition.get("bodies") or [])
    n_elements = len(definition.get("elements") or [])
    if n_bodies > settings.max_bodies:
        raise LimitExceeded(
            f"{n_bodies} bodies exceed the limit of {settings.max_bodies} (MAX_BODIES)",
            f"{prefix}bodies",
        )
    if n_elements > settings.max_elements:
        raise LimitExceeded(
            f"{n_elements} elements exceed the limit of {settings.max_elements} (MAX_ELEMENTS)",
            f"{prefix}elements",
        )


def validated(definition: dict[str, Any], settings: Settings | None, prefix: str = "") -> Machine:
    """A core Machine from a definition, within the limits of ``settings`` (None: trusted
    data such as a preset, no limits); ModelError paths get ``prefix``."""
    if settings is not None:
        check_size(definition, settings, prefix)
    try:
        return Machine.from_dict(definition)
    except ModelError as err:
        raise err.prefixed(prefix) from None
