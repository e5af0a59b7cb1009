"""What a job does, the same on every backend: plain-data specs in, JSON text out.

A spec is one of

- ``{"task": "analysis", "kind", "definition", "params", "digest"?}``: one analysis of a
  validated definition (stored in the analysis cache under ``digest`` when given);
- ``{"task": "reanalyse"}``: the full exact modal analysis of every machine's current
  revision, into the cache (after a solver upgrade);
- ``{"task": "identify", "machine_id", "req", "actor"}``: one identification, as
  ``POST /api/machines/{id}/identify`` does it (stored reports and ``save_as`` included);
- ``{"task": "reidentify", "machine_id", "actor"}``: the identification of every snapshot
  of a machine that has measured data, each report stored with its snapshot;
- ``{"task": "chart", "machine_id", "kind", "req"}``: the Plotly chart of a stored
  machine's FRF, unbalance response or Campbell diagram, as its chart route draws it;
- ``{"task": "modal-estimate", "snapshot_id", "req", "actor"}``: the modal estimate (EMA)
  of a snapshot's FRFs, as ``POST /api/snapshots/{id}/modal-estimate`` does it (stored
  with the snapshot); its progress names the band and the model order in words
  ("band 2 of 3, model order 40").

The analyses go through :func:`app.services.workers.execute` inside the job's
:data:`~app.services.workers.JOB` context, which carries the progress callback and the
cancel event; a batch scales each item's progress onto its share of the whole.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from app.config import Settings
from app.db.session import SessionFactory
from app.dynamics.progress import scaled
from app.errors import Cancelled
from app.schemas import IdentifyRequest, ModalRequest
from app.store import cache
from app.store.machines import get_revision, machine_ids
from app.store.snapshots import measured_snapshot_ids

from . import measurements, operating, workers
from .analysis import machine_modal
from .compute import dumps
from .identification import identify

#: The modal request a re-analysis computes (the one the browser and the snapshots use).
REANALYSIS = ModalRequest(method="exact", modes=None)


def _items(
    items: list[Any], label: Callable[[Any], str], one: Callable[[Any], dict[str, Any]]
) -> str:
    """Run ``one`` on each item, each given its share of the job's progress; the summary
    ``{"items": [{"item", "ok", "error"?, …}], "done", "failed"}`` as JSON text."""
    job = workers.JOB.get()
    out: list[dict[str, Any]] = []
    n = max(1, len(items))
    for i, item in enumerate(items):
        if job is not None:
            if job.cancel.is_set():
                raise Cancelled("the job was cancelled")
            inner = scaled(job.progress, i / n, (i + 1) / n)
            assert inner is not None
            name = label(item)

            def report(f: float, m: str, inner: Any = inner, name: str = name, i: int = i) -> None:
                inner(f, f"{name} ({i + 1} of {len(items)}): {m}")

            token = workers.JOB.set(workers.JobContext(report, job.cancel, job.timeout_s, job.pid))
            report(0.0, "started")
        try:
            out.append({"item": label(item), "ok": True, **one(item)})
        except Cancelled:
            raise
        except Exception as err:  # one item's refusal does not end the batch
            out.append({"item": label(item), "ok": False, "error": str(err)[:500]})
        finally:
            if job is not None:
                workers.JOB.reset(token)
    done = sum(1 for r in out if r["ok"])
    return json.dumps({"items": out, "done": done, "failed": len(out) - done})


def _reanalyse(factory: SessionFactory, settings: Settings) -> str:
    with factory() as session, session.begin():
        ids = machine_ids(session)

    def one(machine_id: int) -> dict[str, Any]:
        with factory() as session:
            with session.begin():
                number = get_revision(session, machine_id, None).number
            req = REANALYSIS.model_copy(update={"revision": number})
            text = machine_modal(session, settings, machine_id, req)
        modes = len(json.loads(text)["modes"])
        return {"machine": machine_id, "revision": number, "modes": modes}

    return _items(ids, lambda m: f"machine {m}", one)


def _reidentify(factory: SessionFactory, settings: Settings, machine_id: int, actor: str) -> str:
    with factory() as session, session.begin():
        get_revision(session, machine_id, None)  # NotFound for an unknown machine
        ids = measured_snapshot_ids(session, machine_id)

    def one(snapshot_id: int) -> dict[str, Any]:
        with factory() as session:
            report = identify(
                session,
                settings,
                factory,
                machine_id,
                IdentifyRequest(snapshot=snapshot_id),
                actor,
            )
        return {"snapshot": snapshot_id, "identifiable": report["identifiable"]}

    return _items(ids, lambda s: f"snapshot {s}", one)


def run(spec: dict[str, Any], factory: SessionFactory, settings: Settings) -> str:
    """The JSON text a job's spec produces (its result)."""
    task = spec["task"]
    if task == "analysis":
        kind, params = spec["kind"], spec["params"]
        text = workers.execute(kind, spec["definition"], params, settings)
        if spec.get("digest"):
            with factory() as session:
                cache.store(
                    session, spec["digest"], cache.request_hash(kind, params), kind, text, settings
                )
        return text
    if task == "reanalyse":
        return _reanalyse(factory, settings)
    if task == "identify":
        with factory() as session:
            report = identify(
                session,
                settings,
                factory,
                int(spec["machine_id"]),
                IdentifyRequest.model_validate(spec["req"]),
                str(spec["actor"]),
            )
        return dumps(report)
    if task == "modal-estimate":
        with factory() as session:
            result = measurements.modal_estimate(
                session, settings, int(spec["snapshot_id"]), spec["req"], str(spec["actor"])
            )
        return dumps(result)
    if task == "reidentify":
        return _reidentify(factory, settings, int(spec["machine_id"]), str(spec["actor"]))
    if task == "chart":
        kind = spec["kind"]
        req = operating.CHART_REQUESTS[kind].model_validate(spec["req"])
        with factory() as session:
            return operating.chart_text(session, settings, int(spec["machine_id"]), kind, req)
    raise ValueError(f"unknown job task {task!r}")  # a programming error
