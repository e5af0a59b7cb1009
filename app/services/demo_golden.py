"""The demo history's golden file: the stored rows that its computation gives, shipped.

The demo history (:mod:`app.services.demo`) is computed by simulating impact tests and
running records and analysing them as an upload would be: seconds of work that a first
start would otherwise repeat. ``app/services/data/demo_history.zip`` holds what that
computation stores (each snapshot's results and its measurement rows: summaries, arrays,
analyses, the uploaded files' text), with the fingerprint of its inputs; start-up stores
those rows. The computation stays the one source of truth: the command below regenerates
the file from it (:func:`app.services.demo.compute_golden`), and
``tests/services/test_demo.py`` recomputes it and requires the file to be equal (arrays bit
for bit, JSON exactly), so the file cannot drift from the code.

Regenerate: ``python -m app.services.demo`` (``make demo-golden``).
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.orm import Session

from app.db.models import MeasurementRow
from app.db.session import json_value

GOLDEN = Path(__file__).with_name("data") / "demo_history.zip"
"""The golden file, beside this module (package data)."""
FORMAT = 1
#: the JSON columns of a stored measurement row that the golden file holds
COLUMNS = ("kind", "filename", "file_format", "summary", "result", "files", "points")
#: stands for the snapshot's day (``taken_at``) in file names
DAY = "{day}"


@dataclass(frozen=True)
class GoldenMeasurement:
    """One stored measurement row: its JSON columns (file names with :data:`DAY`) and its
    arrays as stored (.npz bytes)."""

    columns: dict[str, Any]
    data: bytes


@dataclass(frozen=True)
class GoldenSnapshot:
    """One demo snapshot's stored results and its measurement rows, in insertion order."""

    results: dict[str, Any]
    measurements: tuple[GoldenMeasurement, ...]


@dataclass(frozen=True)
class Golden:
    """The demo history as stored, with the fingerprint of the inputs it came from."""

    fingerprint: str
    snapshots: tuple[GoldenSnapshot, ...]


def _undated(columns: dict[str, Any], day: str) -> dict[str, Any]:
    """``columns`` with the snapshot's day in file names replaced by :data:`DAY`."""
    out = dict(columns)
    out["filename"] = str(out["filename"]).replace(day, DAY)
    if out.get("files"):
        out["files"] = [{**f, "name": str(f["name"]).replace(day, DAY)} for f in out["files"]]
    return out


def dated(columns: dict[str, Any], day: str) -> dict[str, Any]:
    """The stored columns of a golden measurement taken on ``day`` (ISO date); those that
    were NULL are left out (unset, as the computation leaves them)."""
    out = {c: v for c, v in columns.items() if v is not None}
    out["filename"] = str(out["filename"]).replace(DAY, day)
    if out.get("files"):
        out["files"] = [{**f, "name": str(f["name"]).replace(DAY, day)} for f in out["files"]]
    return out


def golden_of(session: Session, machine_id: int, fingerprint: str) -> Golden:
    """The demo history stored for machine ``machine_id``, as a golden file holds it."""
    from app.store.measurements import measurements_of
    from app.store.snapshots import list_snapshots

    snapshots = []
    with session.begin():
        for snap in list_snapshots(session, machine_id):
            day = snap.taken_at.date().isoformat()
            rows = measurements_of(session, snap.id)
            snapshots.append(
                GoldenSnapshot(
                    dict(snap.results or {}),
                    tuple(
                        GoldenMeasurement(_undated(_columns(r), day), bytes(r.data)) for r in rows
                    ),
                )
            )
    return Golden(fingerprint, tuple(snapshots))


def _columns(row: MeasurementRow) -> dict[str, Any]:
    return {c: getattr(row, c) for c in COLUMNS}


def write(golden: Golden, path: Path | None = None) -> None:
    """Write ``golden`` to ``path`` (default :data:`GOLDEN`): a zip of JSON members
    (deflated) and .npz members (stored: already compressed)."""
    path = path or GOLDEN
    path.parent.mkdir(parents=True, exist_ok=True)
    manifest: dict[str, Any] = {"format": FORMAT, "fingerprint": golden.fingerprint}
    manifest["snapshots"] = []
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED, compresslevel=9) as z:
        for k, snap in enumerate(golden.snapshots):
            names = []
            for m, meas in enumerate(snap.measurements):
                name = f"{k}-{m}"
                _member(z, f"{name}.json", json.dumps(meas.columns).encode(), True)
                _member(z, f"{name}.npz", meas.data, False)
                names.append(name)
            manifest["snapshots"].append({"results": snap.results, "measurements": names})
        _member(z, "manifest.json", json.dumps(manifest, indent=1).encode(), True)
    tmp.replace(path)


def _member(z: zipfile.ZipFile, name: str, data: bytes, deflate: bool) -> None:
    """A member with a fixed time stamp, so that the same content gives the same file."""
    info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED if deflate else zipfile.ZIP_STORED
    z.writestr(info, data, compresslevel=9 if deflate else None)


def read(path: Path | None = None) -> Golden | None:
    """The golden file at ``path`` (default :data:`GOLDEN`); None when there is none or it
    is of another format."""
    path = path or GOLDEN
    if not path.exists():
        return None
    with zipfile.ZipFile(path) as z:
        manifest = json.loads(z.read("manifest.json"))
        if manifest.get("format") != FORMAT:
            return None
        snapshots = tuple(
            GoldenSnapshot(
                s["results"],
                tuple(
                    GoldenMeasurement(json_value(z.read(f"{n}.json")), z.read(f"{n}.npz"))
                    for n in s["measurements"]
                ),
            )
            for s in manifest["snapshots"]
        )
    return Golden(str(manifest["fingerprint"]), snapshots)


def _arrays(data: bytes) -> dict[str, np.ndarray]:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def _same_arrays(a: bytes, b: bytes) -> bool:
    """The same arrays (names, dtypes, shapes, bits); the .npz's own time stamps aside."""
    x, y = _arrays(a), _arrays(b)
    return x.keys() == y.keys() and all(
        x[k].dtype == y[k].dtype and x[k].shape == y[k].shape and x[k].tobytes() == y[k].tobytes()
        for k in x
    )


def differences(a: Golden, b: Golden) -> list[str]:
    """Where two demo histories differ (empty: equal): the fingerprint, each snapshot's
    results, each measurement's columns and arrays."""
    out = [] if a.fingerprint == b.fingerprint else ["fingerprint"]
    if len(a.snapshots) != len(b.snapshots):
        return [*out, f"{len(a.snapshots)} snapshots against {len(b.snapshots)}"]
    for k, (s, t) in enumerate(zip(a.snapshots, b.snapshots, strict=True)):
        if s.results != t.results:
            out.append(f"snapshot {k}: results")
        if len(s.measurements) != len(t.measurements):
            out.append(f"snapshot {k}: {len(s.measurements)} measurements, {len(t.measurements)}")
            continue
        for m, (p, q) in enumerate(zip(s.measurements, t.measurements, strict=True)):
            where = f"snapshot {k}, measurement {m}"
            out += [f"{where}: {c}" for c in COLUMNS if p.columns.get(c) != q.columns.get(c)]
            if not _same_arrays(p.data, q.data):
                out.append(f"{where}: data")
    return out
