"""Raw measurements of a snapshot (uploaded files) and the modal estimate from them.

An upload is one or more files; each is parsed by the core (:mod:`app.dynamics.uff_io`):
FRFs (UFF58 type 4 or CSV), force and response time records (turned into H1 FRFs with
their coherence) or running records (time records without a force: kind ``running``).
Every channel must be at one of the revision's measurement points. All files are parsed
and checked first, then stored in one transaction: a bad file stores nothing.

The modal estimate (EMA, in a worker process) fits the snapshot's FRFs, and its modes
become the snapshot's measured data, so identification runs on them directly.
"""

from __future__ import annotations

import io
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import MeasurementRow
from app.db.session import SessionFactory, json_text
from app.dynamics import Issue, Machine, ModelError
from app.dynamics.ema import EmaSettings
from app.dynamics.identify import Measured
from app.dynamics.measurement import Channel, parse_channel
from app.dynamics.uff_io import DataError, FrfSet, TimeRecord, merge_frfs
from app.errors import NotFound, QuotaFull
from app.figures.ema import stabilisation_figure
from app.store import measurements as store
from app.store.machines import machine_of
from app.store.snapshots import get_snapshot as snapshot_row
from app.store.snapshots import snapshot_title

from . import limits, workers
from .offer import Accepted, Offer
from .parsing import Kind, ParsedFile, encode, parse_upload
from .snapshots import get_snapshot
from .status import update_status


@dataclass(frozen=True, eq=False)
class RunningSet:
    """A snapshot's uploaded running records (one file): the time records (SI units of
    their quantity) and the drive speed given with the upload, rpm (None: not given)."""

    measurement_id: int
    filename: str
    records: list[TimeRecord]
    speed_rpm: float | None


def _check_channels(
    filename: str, channels: Sequence[Channel], machine: Machine, what: str
) -> list[Issue]:
    nodes = {p.node for p in machine.measurement_points}
    bad = sorted({c.node for c in channels if c.node not in nodes})
    if not bad:
        return []
    known = ", ".join(str(n) for n in sorted(nodes)) or "none defined"
    return [
        Issue(
            filename,
            f"{what} node{'s' if len(bad) > 1 else ''} {', '.join(map(str, bad))} "
            f"not among the machine's measurement_points (nodes: {known})",
        )
    ]


def parse_files(
    files: Sequence[tuple[str, str | Path]],
    machine: Machine,
    settings: Settings,
    speed_rpm: float | None = None,
) -> list[ParsedFile]:
    """Parse and encode every file (``(name, path)``: the name it was uploaded under and
    where it is spooled; ``speed_rpm`` goes with running records), each in a worker
    process; ModelError (422) lists each bad file's problems,
    the path naming the file and its dataset or line (at most MAX_VALIDATION_ERRORS bad
    lines a file, the rest counted)."""
    issues: list[Issue] = []
    out: list[ParsedFile] = []
    if not files:
        raise ModelError.single("files", "at least one file is required")
    for name, path in files:
        got = workers.call(
            f"parsing {name}",
            parse_upload,
            (str(path), name, settings.max_validation_errors, speed_rpm),
            settings,
        )
        if isinstance(got, list):
            issues += got
            continue
        out.append(got)
        issues += _file_checks(got, machine, settings)
    if issues:
        raise DataError(issues)
    return out


def _file_checks(parsed: ParsedFile, machine: Machine, settings: Settings) -> list[Issue]:
    """A parsed file's channels against the machine's measurement points, and its count of
    FRFs or records against MAX_MEASURED_CHANNELS."""
    name = parsed.filename
    if parsed.frfs is not None:
        n = len(parsed.frfs.responses) * len(parsed.frfs.references)
        found = _check_channels(name, parsed.frfs.responses, machine, "response")
        found += _check_channels(name, parsed.frfs.references, machine, "reference")
    else:
        n = len(parsed.records)
        vib = [r.channel for r in parsed.records if r.quantity != "speed"]  # tach: anywhere
        found = _check_channels(name, vib, machine, "channel")
    if n > settings.max_measured_channels:
        found.append(
            Issue(
                name,
                f"{n} FRFs or records exceed the limit of {settings.max_measured_channels} "
                "(MAX_MEASURED_CHANNELS)",
            )
        )
    return found


def _arrays(row: MeasurementRow) -> dict[str, Any]:
    with np.load(io.BytesIO(row.data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _channel(text: str) -> Channel:
    ch = parse_channel(text)
    assert ch is not None, text  # written by encode()
    return ch


def decode_frfs(row: MeasurementRow) -> FrfSet:
    """The FRFs of a stored ``frf`` measurement."""
    a, s = _arrays(row), row.summary
    coherence = a.get("coherence")
    return FrfSet(
        a["frequency_hz"],
        a["H"].astype(complex),
        tuple(_channel(c) for c in s["references"]),
        tuple(_channel(c) for c in s["responses"]),
        s["frf_kind"],
        None if coherence is None else coherence.astype(float),
    )


def decode_records(row: MeasurementRow) -> list[TimeRecord]:
    """The time records of a stored ``running`` measurement."""
    a = _arrays(row)
    return [
        TimeRecord(
            _channel(r["channel"]),
            r["quantity"],
            float(r["dt_s"]),
            a[f"r{k}"].astype(float),
            None if r["reference"] is None else _channel(r["reference"]),
            int(r["average"]),
        )
        for k, r in enumerate(row.summary["records"])
    ]


def store_measurements(
    session: Session,
    settings: Settings,
    factory: SessionFactory,
    snapshot_id: int,
    files: Sequence[tuple[str, str | Path]],
    actor: str,
    speed_rpm: float | None = None,
) -> list[MeasurementRow]:
    """Parse and check every file (``(name, spooled path)``) against the snapshot's
    revision, then store them all in one transaction, within the measurement quotas, and
    re-judge the machine's status; ``speed_rpm`` is the drive speed given with running
    records."""
    snap = get_snapshot(session, snapshot_id)
    machine = machine_of(session, snap, settings)
    parsed = parse_files(files, machine, settings, speed_rpm)
    rows = measurement_rows(snapshot_id, parsed, actor, speed_rpm)
    with session.begin():
        machine_id = snapshot_row(session, snapshot_id).machine_id  # not deleted meanwhile
        check_quota(session, settings, machine_id, sum(stored_size(r) for r in rows))
        stored = store.add_measurements(session, rows)
    update_status(session, settings, factory, snap.machine_id)
    return stored


def stored_size(row: MeasurementRow) -> int:
    """What a measurement row counts against the quotas, bytes: its stored arrays and the
    JSON text of the files kept with it, as the column stores it (:func:`json_text`;
    :func:`app.store.measurements.stored_bytes` sums the stored text's length)."""
    files = 0 if row.files is None else len(json_text(row.files))
    return len(row.data) + files


def _size(n: float) -> str:
    """A byte count for people: 1.9 GB, 12 MB, 300 kB, 12 bytes."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def check_quota(session: Session, settings: Settings, machine_id: int, adding: int) -> None:
    """QuotaFull (507) when ``adding`` bytes of measurements would take the machine past
    MEASUREMENT_QUOTA_MACHINE or the database past MEASUREMENT_QUOTA_TOTAL (the caller's
    transaction: nothing is stored)."""
    held = store.stored_bytes(session, machine_id)
    if held + adding > settings.measurement_quota_machine:
        raise QuotaFull(
            f"machine {machine_id} holds {_size(held)} of measurements and this upload "
            f"adds {_size(adding)}; the quota MEASUREMENT_QUOTA_MACHINE is "
            f"{_size(settings.measurement_quota_machine)}",
            "files",
        )
    total = store.stored_bytes(session)
    if total + adding > settings.measurement_quota_total:
        raise QuotaFull(
            f"the service holds {_size(total)} of measurements and this upload adds "
            f"{_size(adding)}; the quota MEASUREMENT_QUOTA_TOTAL is "
            f"{_size(settings.measurement_quota_total)}",
            "files",
        )


def measurement_rows(
    snapshot_id: int,
    parsed: Sequence[ParsedFile],
    actor: str,
    speed_rpm: float | None = None,
) -> list[MeasurementRow]:
    """The rows of parsed files of a snapshot (encoded, not yet added)."""
    rows = []
    for p in parsed:
        summary, data = p.encoded or encode(p, speed_rpm if p.kind == "running" else None)
        rows.append(
            MeasurementRow(
                snapshot_id=snapshot_id,
                kind=p.kind,
                filename=p.filename,
                file_format=p.file_format,
                summary=summary,
                data=data,
                created_by=actor,
            )
        )
    return rows


def insert_measurements(
    session: Session,
    snapshot_id: int,
    parsed: Sequence[ParsedFile],
    actor: str,
    speed_rpm: float | None = None,
) -> list[MeasurementRow]:
    """Add parsed files to a snapshot in the caller's transaction (no quota: the seeded
    demo history)."""
    return store.add_measurements(session, measurement_rows(snapshot_id, parsed, actor, speed_rpm))


def list_measurements(
    session: Session, snapshot_id: int, kind: Kind | None = None, *, arrays: bool = False
) -> list[MeasurementRow]:
    """A snapshot's stored measurements in upload order (NotFound: no such snapshot); the
    rows' arrays and files are read only with ``arrays``."""
    with session.begin():
        snapshot_row(session, snapshot_id)
        return store.measurements_of(session, snapshot_id, kind, arrays=arrays)


def running_records(session: Session, snapshot_id: int) -> list[RunningSet]:
    """A snapshot's running records, one set per uploaded file, oldest first: what the
    running-vibration analysis reads."""
    return [
        RunningSet(row.id, row.filename, decode_records(row), row.summary.get("speed_rpm"))
        for row in list_measurements(session, snapshot_id, "running", arrays=True)
    ]


def snapshot_frfs(session: Session, snapshot_id: int) -> FrfSet:
    """Every FRF file of a snapshot as one set (same axis, a full response × reference
    matrix); ModelError when there is none or they do not fit together."""
    rows = list_measurements(session, snapshot_id, "frf", arrays=True)
    if not rows:
        raise ModelError.single(
            "snapshot", f"snapshot {snapshot_id} has no uploaded FRFs (POST …/measurements)"
        )
    try:
        return merge_frfs([decode_frfs(r) for r in rows])
    except ModelError as err:
        names = [r.filename for r in rows]
        raise ModelError([Issue(_file_path(i.path, names), i.rule) for i in err.issues]) from None


def _file_path(path: str, names: Sequence[str]) -> str:
    """``files[k]`` → the file's name."""
    if path.startswith("files[") and path.endswith("]"):
        k = int(path[6:-1])
        return names[k]
    return path


def estimate_params(
    session: Session, settings: Settings, snapshot_id: int, req: dict[str, Any]
) -> tuple[Machine, dict[str, Any]]:
    """The snapshot's machine and the worker's parameters of its modal estimate: the FRFs
    (with their coherence when uploaded), the band (default max(2 Hz, first line) to
    min(150 Hz, 0.95 × last line)) and the highest order. ModelError (422) names the
    request field when the band is not within the data's lines."""
    snap = get_snapshot(session, snapshot_id)
    machine = machine_of(session, snap, settings)
    frfs = snapshot_frfs(session, snapshot_id)
    f = frfs.frequency_hz
    default = EmaSettings()
    f_max = req.get("f_max_hz") or float(min(default.f_max, 0.95 * f[-1]))
    f_min = req.get("f_min_hz") or float(max(default.f_min, f[0]))
    if not f[0] <= f_min < f_max <= f[-1]:
        raise ModelError.single(
            "f_max_hz" if f_max > f[-1] or f_max <= f_min else "f_min_hz",
            f"the band must satisfy {f[0]:g} ≤ f_min < f_max ≤ {f[-1]:g} Hz (the data's lines)",
        )
    params = {
        "frequency_hz": f,
        "H": frfs.H,
        "coherence": frfs.coherence,
        "references": [str(c) for c in frfs.references],
        "responses": [str(c) for c in frfs.responses],
        "kind": frfs.kind,
        "f_min_hz": f_min,
        "f_max_hz": f_max,
        "max_order": req.get("max_order") or default.max_order,
        "shapes": req.get("shapes", True),
        "frfs": len(frfs.responses) * len(frfs.references),
        "lines": int(np.count_nonzero(f <= f_max)),  # the cost model's: lines to f_max
    }
    return machine, params


def modal_estimate(
    session: Session,
    settings: Settings,
    snapshot_id: int,
    req: dict[str, Any],
    actor: str,
) -> dict[str, Any]:
    """EMA of the snapshot's FRFs (in a worker process, within MAX_COST_EMA; in a job it
    reports each band and model order); the result and its stabilisation chart are stored
    with the snapshot, and its modes become the snapshot's measured data (``shapes``: with
    the shapes at the measured channels; per-mode frequency_error, damping_error and
    mac_error, or one ``frequency_error`` when the request gives it)."""
    machine, params = estimate_params(session, settings, snapshot_id, req)
    result: dict[str, Any] = json.loads(workers.execute("ema", machine.to_dict(), params, settings))
    measured = result.pop("measured")
    if req.get("frequency_error") is not None:
        measured["frequency_error"] = req["frequency_error"]
    Measured.from_dict(measured, machine)  # the core's own check of what is stored
    with session.begin():
        title = (
            f"Stabilisation diagram: {snapshot_title(session, snapshot_row(session, snapshot_id))}"
        )
    result["chart"] = json.loads(stabilisation_figure(result, title).to_json())
    result["estimated_by"] = actor
    with session.begin():
        row = snapshot_row(session, snapshot_id)
        row.modal_estimate = result
        row.measured = measured
        row.measured_by = actor
    result["measured"] = measured
    return result


def estimate_or_submit(
    session: Session,
    settings: Settings,
    snapshot_id: int,
    req: dict[str, Any],
    actor: str,
    offer: Offer,
) -> dict[str, Any] | Accepted:
    """:func:`modal_estimate` now, or, with ``Prefer: respond-async``, the job that runs
    it (spec task ``modal-estimate``); the checks (FRFs present, band within the lines,
    MAX_COST_EMA) answer synchronously before the job is made."""
    if not offer.prefer_async:
        return modal_estimate(session, settings, snapshot_id, req, actor)
    machine, params = estimate_params(session, settings, snapshot_id, req)
    limits.check("ema", machine.to_dict(), params, settings)
    spec = {"task": "modal-estimate", "snapshot_id": snapshot_id, "req": req, "actor": actor}
    return offer.submit(spec, "ema")


def stored_estimate(session: Session, snapshot_id: int) -> dict[str, Any]:
    """The snapshot's stored modal estimate (NotFound when there is none)."""
    snap = get_snapshot(session, snapshot_id)
    if snap.modal_estimate is None:
        raise NotFound(f"snapshot {snapshot_id} has no modal estimate", "id")
    return dict(snap.modal_estimate, measured=snap.measured)
