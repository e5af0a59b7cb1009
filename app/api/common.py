"""Shared route pieces: path parameters, error documentation, strict JSON parsing."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Path

from app.schemas import ErrorBody

# ids fit a signed 64-bit integer in every database
MachineId = Annotated[int, Path(ge=1, le=2**62, description="machine id")]
SnapshotId = Annotated[int, Path(ge=1, le=2**62, description="snapshot id")]
RevisionNumber = Annotated[int, Path(ge=1, le=2**62, description="revision number")]


def errors(*codes: int) -> dict[int | str, dict[str, Any]]:
    """OpenAPI entries for the error answers of a route."""
    text = {
        404: "unknown id",
        409: "name taken",
        412: "stale If-Match",
        413: "body too large",
        422: "invalid input (field path and rule)",
        428: "If-Match missing",
        429: "a job cap reached (JOB_MAX_PER_KEY or JOB_MAX_TOTAL, named; see Retry-After)",
        503: "busy: every analysis worker is taken (see Retry-After), or the analysis ran "
        "past its time limit",
        507: "a measurement quota is full (MEASUREMENT_QUOTA_MACHINE, MEASUREMENT_QUOTA_TOTAL)",
    }
    return {c: {"model": ErrorBody, "description": text.get(c, "error")} for c in codes}


def no_constant(name: str) -> Any:
    """``json.loads(parse_constant=...)``: NaN and Infinity are no JSON, so refused."""
    raise ValueError(f"{name} is not JSON")
