"""The analyses as they run in a worker process: plain data in (a definition dict and the
request's parameters), JSON text out. Imports only the numerical core: no database, no web
framework, so a spawned worker starts quickly and shares nothing with the parent."""

from __future__ import annotations

import math
import os
import time
from typing import Any

import numpy as np
import orjson

from app.dynamics import Machine, ModelError, free_response, modal_analysis
from app.dynamics.campbell import campbell
from app.dynamics.ema import EmaSettings, estimate_modes, measured_dict
from app.dynamics.frf import frf
from app.dynamics.harmonic import harmonic
from app.dynamics.identify import Measured, identify
from app.dynamics.isolators import design_isolators
from app.dynamics.measurement import Channel, parse_channel
from app.dynamics.progress import Progress
from app.dynamics.results import Result
from app.dynamics.static import static_deflection
from app.dynamics.tolerance import tolerance_study
from app.dynamics.transmitted import transmitted_forces
from app.dynamics.uff_io import FrfSet
from app.dynamics.unbalance import unbalance_response
from app.dynamics.zones import resonance_zones

#: A worker's answer: ("ok", JSON text) | ("model_error", [(path, rule), …]) |
#: ("value_error", message). Errors travel as data: exceptions need not pickle.
Outcome = tuple[str, Any]


def dumps(data: Any) -> str:
    """The JSON text sent to clients (orjson: ~20× the standard library on result documents;
    the core's documents hold finite numbers only)."""
    return orjson.dumps(data).decode()


def operating(
    machine: Machine, kind: str, req: dict[str, Any], progress: Progress | None = None
) -> dict[str, Any]:
    """Run one operating-condition analysis of the core on a validated machine; its JSON
    document (``req``: the request's JSON, as it crosses to the worker process; the sweeps
    report ``progress`` by speed)."""
    return _operating(machine, kind, req, progress).to_dict()


def _operating(
    machine: Machine, kind: str, req: dict[str, Any], progress: Progress | None = None
) -> Result:
    if kind == "harmonic":
        return harmonic(
            machine, req["frequency_hz"], req["loads"], req["outputs"], req.get("speed_rpm")
        )
    if kind == "frf":
        return frf(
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
        return unbalance_response(
            machine,
            req.get("points"),
            req["speeds"],
            req["standard"],
            progress,
            req.get("context") or "service",
        )
    if kind == "transmitted":
        return transmitted_forces(machine, req["speeds"], progress)
    if kind == "resonance-zones":
        return resonance_zones(
            machine,
            req.get("margin_percent"),
            req["speeds"],
            req.get("nominal_rpm"),
            progress,
            req.get("context") or "service",
        )
    return campbell(machine, req["speeds"], req.get("max_frequency_hz"), progress)


def _tolerance(machine: Machine, p: dict[str, Any], progress: Progress | None) -> Result:
    return tolerance_study(
        machine,
        p["tolerances"],
        p["correlated"],
        p["samples"],
        p.get("seed"),
        p.get("margin_percent"),
        p["standard"],
        progress,
    )


def _isolators(machine: Machine, p: dict[str, Any], progress: Progress | None) -> Result:
    return design_isolators(
        machine,
        p.get("groups"),
        p["stiffness_factor_range"],
        p["tune_damping"],
        p["margin"],
        p["scope"],
        p.get("max_static_deflection_m"),
        p["objective"],
        progress,
    )


#: The design studies (:mod:`app.dynamics.tolerance`, :mod:`app.dynamics.isolators`).
DESIGN = {"tolerance": _tolerance, "isolator-design": _isolators}


def analyse(
    kind: str, definition: dict[str, Any], params: dict[str, Any], progress: Progress | None = None
) -> str:
    """The JSON text of analysis ``kind`` of the machine ``definition``."""
    machine = Machine.from_dict(definition)
    if kind == "modal":
        result = modal_analysis(
            machine, method=params["method"], modes=params.get("modes"), progress=progress
        )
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
        report = identify(
            machine, measured, params["groups"], damping=params.get("damping"), progress=progress
        )
        return dumps(report.to_dict())
    if kind == "ema":
        return dumps(modal_estimate(machine, params, progress))
    if kind in DESIGN:
        return dumps(DESIGN[kind](machine, params, progress).to_dict())
    if kind == "static":
        return dumps(static_deflection(machine, params["gravity_m_s2"]).to_dict())
    return dumps(operating(machine, kind, params, progress))


def modal_estimate(
    machine: Machine, params: dict[str, Any], progress: Progress | None = None
) -> dict[str, Any]:
    """EMA of FRFs given as plain data (``frequency_hz``, complex ``H`` responses ×
    references × lines, optional ``coherence`` of the same shape, channel texts, ``kind``,
    band and highest order): the estimate's JSON with the MAC matrix against the model and
    the measured data it gives; ``progress`` hears each band and model order."""
    coherence = params.get("coherence")
    frfs = FrfSet(
        np.asarray(params["frequency_hz"], float),
        np.asarray(params["H"], complex),
        tuple(_channels(params["references"])),
        tuple(_channels(params["responses"])),
        params["kind"],
        None if coherence is None else np.asarray(coherence, float),
    )
    settings = EmaSettings(
        f_min=params["f_min_hz"], f_max=params["f_max_hz"], max_order=params["max_order"]
    )
    points = machine.measurement_points
    result = estimate_modes(frfs, machine, points, settings, progress=progress)
    out = result.to_dict()
    out["measured"] = measured_dict(result, shapes=params.get("shapes", True))
    return out


def _channels(texts: list[str]) -> list[Channel]:
    out = [parse_channel(t) for t in texts]
    return [c for c in out if c is not None]


def run(
    kind: str, definition: dict[str, Any], params: dict[str, Any], progress: Progress | None = None
) -> Outcome:
    """:func:`analyse`, with the core's refusals returned as data (the worker's entry)."""
    try:
        return ("ok", analyse(kind, definition, params, progress))
    except ModelError as err:
        return ("model_error", [(i.path, i.rule, i.hint) for i in err.issues])
    except (ValueError, ArithmeticError) as err:  # numpy/scipy on a degenerate system
        return ("value_error", str(err)[:500])


#: In a pool worker: the queue its progress reports go to (set by :func:`warm_up`).
_reports: Any = None
#: Least time between two progress reports sent from a worker, s.
REPORT_EVERY_S = 0.1


def warm_up(reports: Any = None, blas_threads: int = 1) -> None:
    """Worker initializer: ``blas_threads`` BLAS threads per worker (ANALYSIS_BLAS_THREADS,
    1 by default: the pool is the parallelism), the core and the parts of scipy it imports
    on use loaded before the first request, and the queue for progress reports."""
    global _reports
    # the core defers these to first use (a server or the CLI may never need them); a
    # worker runs analyses, so it imports them now rather than on the first request
    import scipy.optimize
    import scipy.signal  # noqa: F401

    from app.blas import limit

    limit(blas_threads)
    if reports is not None:
        _reports = reports


def run_reporting(
    token: int, kind: str, definition: dict[str, Any], params: dict[str, Any]
) -> Outcome:
    """:func:`run` in a pool worker, its progress sent as (token, pid, fraction, message) to
    the parent's queue (at most every REPORT_EVERY_S), the first report at once."""
    pid = os.getpid()
    last = [-math.inf]

    def progress(fraction: float, message: str) -> None:
        now = time.monotonic()
        if _reports is not None and now - last[0] >= REPORT_EVERY_S:
            last[0] = now
            _reports.put((token, pid, fraction, message))

    progress(0.0, f"{kind} started")
    return run(kind, definition, params, progress)
