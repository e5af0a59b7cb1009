"""Validation figures of the seed paper, in one JSON file read by the tests, the
benchmarks and the validation tables of docs/validation.md (``bench/fd3_validation.py``)."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any


@cache
def _text() -> str:
    return (resources.files(__name__) / "fd3_paper.json").read_text(encoding="utf-8")


def fd3_paper() -> dict[str, Any]:
    """The FD-3 paper's figures (a fresh copy): ``natural_frequencies_hz`` (16, ascending,
    Hz), ``rigid_body_modes``, ``frequency_rtol``, ``table2_points_m``, ``quiet_within_s``."""
    data: dict[str, Any] = json.loads(_text())
    return data
