"""Shared service steps: the JSON text sent to clients, and the validation and hashing the
stores define (named here for the services that import them from this module)."""

from __future__ import annotations

from app.store.cache import CORE_RESULTS_VERSION, canonical_json, content_hash, request_hash
from app.store.machines import check_size, validated

from .compute import dumps

__all__ = [
    "CORE_RESULTS_VERSION",
    "canonical_json",
    "check_size",
    "content_hash",
    "dumps",
    "request_hash",
    "validated",
]
