"""Operating-condition analyses of stored or inline machines (cached for stored ones)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel
from sqlalchemy.orm import Session

from app.config import Settings
from app.dynamics import Machine
from app.dynamics import operating as op

from .analysis import cached
from .common import dumps, validated
from .errors import LimitExceeded
from .machines import machine_with_definition, read_revision

Kind = Literal["harmonic", "frf", "unbalance", "resonance-zones", "campbell"]


def _limits(kind: Kind, req: dict[str, Any], settings: Settings) -> None:
    points = len(req.get("outputs") or req.get("points") or [])
    if points > settings.max_output_points:
        field = "outputs" if "outputs" in req else "points"
        raise LimitExceeded(
            f"{points} points exceed the limit of {settings.max_output_points} (MAX_OUTPUT_POINTS)",
            field,
        )
    if kind == "frf":
        if req["points"] > settings.max_band_points:
            raise LimitExceeded(f"must be ≤ {settings.max_band_points} (MAX_BAND_POINTS)", "points")
        if req["f_max_hz"] <= req["f_min_hz"]:
            raise LimitExceeded("must be greater than f_min_hz", "f_max_hz")
    if req.get("speeds", 0) > settings.max_speeds:
        raise LimitExceeded(f"must be ≤ {settings.max_speeds} (MAX_SPEEDS)", "speeds")


def compute(machine: Machine, kind: Kind, req: dict[str, Any]) -> dict[str, Any]:
    """Run one analysis of the core on a validated machine."""
    if kind == "harmonic":
        return op.harmonic(
            machine, req["frequency_hz"], req["loads"], req["outputs"], req.get("speed_rpm")
        )
    if kind == "frf":
        return op.frf(
            machine,
            req["input"],
            req["outputs"],
            req["f_min_hz"],
            req["f_max_hz"],
            req["points"],
            req["kind"],
            req.get("speed_rpm"),
        )
    if kind == "unbalance":
        return op.unbalance_response(machine, req.get("points"), req["speeds"], req["standard"])
    if kind == "resonance-zones":
        return op.resonance_zones(machine, req.get("margin_percent"), req["speeds"])
    return op.campbell(machine, req["speeds"], req.get("max_frequency_hz"))


def _params(req: BaseModel) -> dict[str, Any]:
    return req.model_dump(exclude={"revision", "machine"}, exclude_none=False)


def stored(
    session: Session, settings: Settings, machine_id: int, kind: Kind, req: BaseModel
) -> str:
    """The analysis of a stored machine as JSON text, from the cache when repeated."""
    params = _params(req)
    _limits(kind, params, settings)
    revision = getattr(req, "revision", None)
    if revision is None:
        _, rev = machine_with_definition(session, machine_id)
    else:
        rev = read_revision(session, machine_id, revision)
    definition = rev.definition
    return cached(
        session,
        settings,
        kind,
        rev.content_hash,
        params,
        lambda: dumps(compute(validated(definition, settings), kind, params)),
    )


def stored_dict(
    session: Session, settings: Settings, machine_id: int, kind: Kind, req: BaseModel
) -> tuple[dict[str, Any], str]:
    """The analysis as a dict and the machine's name (for charts)."""
    import json

    text = stored(session, settings, machine_id, kind, req)
    _, rev = machine_with_definition(session, machine_id)
    result: dict[str, Any] = json.loads(text)
    return result, str(rev.definition["name"])


def inline(settings: Settings, kind: Kind, req: BaseModel) -> str:
    params = _params(req)
    _limits(kind, params, settings)
    machine = validated(req.machine.core_dict(), settings, prefix="machine.")  # type: ignore[attr-defined]
    return dumps(compute(machine, kind, params))
