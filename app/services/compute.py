"""The analyses as they run in a worker process: plain data in (a definition dict and the
request's parameters), JSON text out. Imports only the numerical core: no database, no web
framework, so a spawned worker starts quickly and shares nothing with the parent."""

from __future__ import annotations

from typing import Any

import orjson

from app.dynamics import Machine, ModelError, free_response, modal_analysis
from app.dynamics import operating as op
from app.dynamics.identify import Measured, identify
from app.dynamics.results import Result

#: A worker's answer: ("ok", JSON text) | ("model_error", [(path, rule), …]) |
#: ("value_error", message). Errors travel as data: exceptions need not pickle.
Outcome = tuple[str, Any]


def dumps(data: Any) -> str:
    """The JSON text sent to clients (orjson: ~20× the standard library on result documents;
    the core's documents hold finite numbers only)."""
    return orjson.dumps(data).decode()


def operating(machine: Machine, kind: str, req: dict[str, Any]) -> dict[str, Any]:
    """Run one operating-condition analysis of the core on a validated machine; its JSON
    document (``req``: the request's JSON, as it crosses to the worker process)."""
    return _operating(machine, kind, req).to_dict()


def _operating(machine: Machine, kind: str, req: dict[str, Any]) -> Result:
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
        return op.resonance_zones(
            machine, req.get("margin_percent"), req["speeds"], req.get("nominal_rpm")
        )
    return op.campbell(machine, req["speeds"], req.get("max_frequency_hz"))


def analyse(kind: str, definition: dict[str, Any], params: dict[str, Any]) -> str:
    """The JSON text of analysis ``kind`` of the machine ``definition``."""
    machine = Machine.from_dict(definition)
    if kind == "modal":
        result = modal_analysis(machine, method=params["method"], modes=params.get("modes"))
        return dumps(result.to_dict())
    if kind == "response":
        response = free_response(
            machine,
            params["initial"],
            params["initial_velocity"],
            t_end=params["t_end"],
            samples=params["samples"],
        )
        return dumps(response.to_dict())
    if kind == "identify":
        measured = Measured.from_dict(params["measured"], machine)
        report = identify(machine, measured, params["groups"], damping=params.get("damping"))
        return dumps(report.to_dict())
    return dumps(operating(machine, kind, params))


def run(kind: str, definition: dict[str, Any], params: dict[str, Any]) -> Outcome:
    """:func:`analyse`, with the core's refusals returned as data (the worker's entry)."""
    try:
        return ("ok", analyse(kind, definition, params))
    except ModelError as err:
        return ("model_error", [(i.path, i.rule) for i in err.issues])
    except (ValueError, ArithmeticError) as err:  # numpy/scipy on a degenerate system
        return ("value_error", str(err)[:500])


def warm_up() -> None:
    """Worker initializer: one BLAS thread per worker (the pool is the parallelism), and the
    core imported before the first request."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
