"""Running vibration with a snapshot: parse the uploaded records, compute the measured
severity, order peaks and unbalance estimate (app.dynamics.vibration), store both as one
measurement of kind ``running`` (the records, the files as received, the result), then
re-judge the machine's status.

Records come as UFF 58 (function type 1, ASCII or binary, in the units their records 8–9
or dataset 164 state) or CSV time records (``time_s`` then ``acc(<node><dir>)``,
``vel(…)`` or a tachometer's ``rpm(…)`` columns), all read by
:func:`app.dynamics.uff_io.read_measurement_file`. Channels name a node and a direction; the
nodes map to body points through :func:`measurement_points` (the one place to change when
machine definitions carry their own ``measurement_points``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import MeasurementRow, SnapshotRow
from app.db.session import SessionFactory
from app.dynamics import Machine, ModelError
from app.dynamics.measurement import (
    MeasurementPoint,
    parse_points,
    parse_record_label,
)
from app.dynamics.model import Issue
from app.dynamics.running import running_document
from app.dynamics.uff_io import DataError, TimeRecord
from app.dynamics.vibration import analyse_running
from app.errors import LimitExceeded, NotFound
from app.figures.running import spectrum_figure, waterfall_figure
from app.store import measurements as store
from app.store.machines import definition_of, get_machine, machine_of
from app.store.snapshots import get_snapshot, snapshot_title

from . import limits, workers
from .measurements import check_quota, stored_size
from .parsing import ParsedFile, encode, read_upload
from .status import update_status

#: Welch segments of the stored spectrum, s (0.5 Hz lines: 2000 per channel to 1000 Hz)
SPECTRUM_SEGMENT_S = 2.0
#: shortest record, s: 10 periods of the ISO band's lowest frequency (10 Hz), and 1 Hz
#: resolution to tell a rotor's orders apart in the spectrum
MIN_DURATION_S = 1.0
#: largest file whose text is kept with its running measurement, bytes (a larger one's
#: records are stored, its text is not: every read of the row would decode it)
KEPT_TEXT_BYTES = 1_000_000
#: largest |sample| accepted, m/s² or m/s (1e5 g): beyond, a file's units are wrong
MAX_ABS_VALUE = 1e6


@dataclass(frozen=True)
class Upload:
    """One uploaded file: its name and where it is spooled (a temporary file)."""

    name: str
    path: Path


@dataclass(frozen=True)
class RunningOptions:
    """How an upload is analysed: the drive speed (rpm; None: from a tachometer or the
    estimate), the severity standard, the phase reference channel and the measurement
    points (the request's JSON; None: the definition's, else the bodies' centres)."""

    speed_rpm: float | None
    standard: str
    reference: str | None
    points: Any | None


def measurement_points(
    definition: Mapping[str, Any], machine: Machine, given: Any | None
) -> tuple[MeasurementPoint, ...]:
    """The points the channels' nodes refer to: ``given`` (a list of {node, body, point,
    label?}) when sent, else the definition's ``measurement_points`` when it has them,
    else one point per body at its centre of mass, node = the body's 1-based position
    (so ``3+X`` reads as the third body's x, i.e. its DOF label ``body.x``)."""
    if given is not None:
        return parse_points(given, machine, "points")
    if definition.get("measurement_points"):
        return parse_points(definition["measurement_points"], machine)
    return tuple(
        MeasurementPoint(k + 1, b.name, (0.0, 0.0, 0.0), f"{b.name} centre")
        for k, b in enumerate(machine.bodies)
    )


def read_records(files: Sequence[Upload], settings: Settings) -> tuple[str, list[TimeRecord]]:
    """The first file's format (uff or csv) and every file's time records through the one
    reader (:func:`read_measurement_file`, in a worker process): acceleration or velocity,
    and tachometer (rpm) records; a channel recorded more than once is kept, one result per
    record. DataError names the file and its dataset or line."""
    if not files:
        raise ModelError.single("files", "upload at least one UFF 58 or CSV file")
    issues: list[Issue] = []
    records: list[TimeRecord] = []
    formats: list[str] = []
    for f in files:
        where = f"files[{f.name}]"
        got = workers.call(
            f"parsing {f.name}",
            read_upload,
            (str(f.path), where, settings.max_validation_errors, "."),
            settings,
        )
        if isinstance(got, list):
            issues += got
            continue
        fmt, frfs, recs = got
        formats.append(fmt)
        if frfs is not None:
            issues.append(
                Issue(
                    where,
                    "holds FRFs (function type 4): running vibration needs time "
                    "records (function type 1)",
                )
            )
            continue
        bad = [r for r in recs if r.quantity not in ("acceleration", "velocity", "speed")]
        if bad:
            issues.append(
                Issue(
                    where,
                    f"channel {bad[0].channel}: {bad[0].quantity} is not a running "
                    "record (acceleration, velocity or a tachometer's rpm)",
                )
            )
            continue
        if not recs:
            issues.append(Issue(where, "holds no time record"))
        for r in recs:
            peak = float(np.max(np.abs(r.data))) if len(r.data) else 0.0
            if r.quantity != "speed" and peak > MAX_ABS_VALUE:
                issues.append(
                    Issue(
                        where,
                        f"channel {r.channel}: |value| {peak:.3g} exceeds "
                        f"{MAX_ABS_VALUE:g} (m/s² or m/s): not a plausible vibration record",
                    )
                )
        records += recs
    if issues:
        raise DataError(issues)
    return formats[0], records


def analyse(
    machine: Machine,
    points: Sequence[MeasurementPoint],
    records: Sequence[TimeRecord],
    speed_rpm: float | None,
    standard: str,
    reference: str | None,
) -> dict[str, Any]:
    """Run the core's analysis on the records and shape its result (RunningResultOut)."""
    by_node = {p.node for p in points}
    missing = sorted({r.channel.node for r in records if r.quantity != "speed"} - by_node)
    if missing:
        raise ModelError.single(
            "points",
            f"node(s) {', '.join(map(str, missing))} of the records are not "
            "measurement points (send points, or use nodes 1..n for the bodies' centres)",
        )
    vib = [r for r in records if r.quantity != "speed"]
    if not vib:
        raise ModelError.single("files", "no acceleration or velocity record (only a tachometer)")
    duration = len(vib[0].data) * vib[0].dt
    if duration < MIN_DURATION_S:
        raise ModelError.single(
            "files",
            f"records of {duration:.3g} s: running records need at least {MIN_DURATION_S:g} s",
        )
    fs = 1 / vib[0].dt
    seg = min(len(vib[0].data), max(16, round(SPECTRUM_SEGMENT_S * fs)))
    res = analyse_running(
        records,
        machine,
        points,
        speed_rpm=speed_rpm,
        standard=standard,
        reference=reference,
        nperseg=seg,
    )
    return running_document(res, machine, points).to_dict()


def _stored_file(f: Upload) -> dict[str, Any]:
    """A file as stored with its result: its name, size and text (None for a binary
    universal file, which no text decoding keeps, and for a file over KEPT_TEXT_BYTES,
    whose records are stored anyway)."""
    size = f.path.stat().st_size
    text: str | None = None
    if size <= KEPT_TEXT_BYTES:
        with contextlib.suppress(UnicodeDecodeError):
            text = f.path.read_bytes().decode("utf-8")
    return {"name": f.name, "bytes": size, "text": text}


def create_running(
    session: Session,
    settings: Settings,
    snapshot_id: int,
    files: Sequence[Upload],
    options: RunningOptions,
    created_by: str,
) -> MeasurementRow:
    """Parse, analyse and store running records with a snapshot (the machine in the
    snapshot's condition is the model they are compared with); nothing is stored when
    any step fails."""
    fmt, records = read_records(files, settings)
    with session.begin():
        snap = get_snapshot(session, snapshot_id)
        definition = definition_of(session, snap.revision_id)
        machine = machine_of(session, snap, settings, snap.condition)
    pts = measurement_points(definition, machine, options.points)
    if len(records) > 3 * settings.max_output_points:
        raise LimitExceeded(
            f"{len(records)} channels exceed the limit of {3 * settings.max_output_points} "
            "(3 × MAX_OUTPUT_POINTS)",
            "files",
        )
    limits.check_budget(
        "harmonic", definition, {"loads": [None] * (2 * max(1, len(machine.rotors)))}, settings
    )
    ref = None
    if options.reference:
        ch, k = parse_record_label(options.reference, "reference")
        ref = f"{ch}#{k}" if k else str(ch)
    name = ", ".join(f.name for f in files)[:300]
    # the records are compressed (zlib, which releases the GIL) while they are analysed
    with ThreadPoolExecutor(1, thread_name_prefix="encode") as pool:
        encoded = pool.submit(
            encode, ParsedFile(name, fmt, "running", None, records), options.speed_rpm
        )
        result = analyse(machine, pts, records, options.speed_rpm, options.standard, ref)
        summary, data = encoded.result()
    row = MeasurementRow(
        snapshot_id=snapshot_id,
        kind="running",
        filename=name,
        file_format=fmt,
        summary=summary,
        data=data,
        files=[_stored_file(f) for f in files],
        points=[p.to_dict() for p in pts],
        result=result,
        created_by=created_by,
    )
    with session.begin():
        snap = get_snapshot(session, snapshot_id)  # not deleted meanwhile
        check_quota(session, settings, snap.machine_id, stored_size(row))
        return store.add_running(session, row)


def upload_running(
    session: Session,
    settings: Settings,
    factory: SessionFactory,
    snapshot_id: int,
    files: Sequence[Upload],
    options: RunningOptions,
    created_by: str,
) -> tuple[MeasurementRow, SnapshotRow]:
    """The use case of an upload: :func:`create_running`, then the machine's status
    re-judged (a new severity can change it; the webhooks hear of a change). Returns the
    stored running measurement and its snapshot."""
    row = create_running(session, settings, snapshot_id, files, options, created_by)
    with session.begin():
        snap = get_snapshot(session, row.snapshot_id)
    update_status(session, settings, factory, snap.machine_id)
    return row, snap


# ------------------------------------------------------- reads (SQL in app.store)


def get_running(session: Session, running_id: int) -> tuple[MeasurementRow, SnapshotRow]:
    """A running measurement (by the id the running endpoints name) with its snapshot
    (NotFound: none)."""
    with session.begin():
        return store.get_running(session, running_id)


def list_for_snapshot(
    session: Session, snapshot_id: int
) -> list[tuple[MeasurementRow, SnapshotRow]]:
    """A snapshot's running measurements with the snapshot (NotFound: no snapshot)."""
    with session.begin():
        snap = get_snapshot(session, snapshot_id)
        return [(r, snap) for r in store.running_of_snapshot(session, snapshot_id)]


def machine_runs(session: Session, machine_id: int) -> list[tuple[MeasurementRow, SnapshotRow]]:
    """A machine's running measurements with their snapshots (NotFound: no machine)."""
    with session.begin():
        get_machine(session, machine_id)
        return store.running_history(session, machine_id)


def spectrum_chart(session: Session, running_id: int, channel: str | None) -> go.Figure:
    """The velocity spectrum of a running measurement at ``channel`` (default: its worst),
    titled by its machine and snapshot."""
    row, snap = get_running(session, running_id)
    result = row.running_result
    name = channel.strip().upper() if channel else result["worst_channel"]
    if name not in result["spectrum"]["velocity_rms_mm_s"]:
        measured = ", ".join(c["channel"] for c in result["channels"])
        raise ModelError.single("channel", f"not measured here (one of {measured})")
    with session.begin():
        title = snapshot_title(session, snap)
    return spectrum_figure(result, name, title)


def waterfall_chart(session: Session, machine_id: int, channel: str | None) -> go.Figure:
    """The waterfall of a channel's spectra over the machine's snapshots, titled by the
    machine's name."""
    name, history = waterfall_history(session, machine_id, channel)
    with session.begin():
        title = get_machine(session, machine_id).name
    return waterfall_figure(history, name, title)


def waterfall_history(
    session: Session, machine_id: int, channel: str | None
) -> tuple[str, list[tuple[Any, str, dict[str, Any]]]]:
    """(channel, [(taken_at, label, result)]) of every snapshot that measured the channel
    (default: the latest measurement's worst), oldest first."""
    rows = machine_runs(session, machine_id)
    if not rows:
        raise NotFound(f"machine {machine_id} has no running measurements", "machine_id")
    if channel:
        ch, k = parse_record_label(channel, "channel")
        text = f"{ch}#{k}" if k else str(ch)
    else:
        text = str(rows[-1][0].running_result["worst_channel"])
    history = [
        (s.taken_at, s.label, r.running_result)
        for r, s in rows
        if text in r.running_result["spectrum"]["velocity_rms_mm_s"]
    ]
    if not history:
        raise ModelError.single("channel", f"{text} is not measured in any snapshot")
    return text, history
