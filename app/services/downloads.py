"""What a snapshot stored, as files to download: its uploaded measurements as UFF58, its
modal estimate and its identification as CSV (one row per mode or group) or JSON.

Each function returns ``(filename, media type, content)``; the file name comes from the
stored names (user input), reduced to letters, digits, dots and dashes.
"""

from __future__ import annotations

import csv
import io
import json
import re
from collections.abc import Sequence
from typing import Any, Literal

from sqlalchemy.orm import Session

from app.dynamics.uff_io import frf_datasets, time_datasets, uff_bytes
from app.errors import NotFound
from app.store import measurements as store

from .measurements import decode_frfs, decode_records, stored_estimate
from .snapshots import get_snapshot

Format = Literal["csv", "json"]
Download = tuple[str, str, bytes]

CSV_TYPE = "text/csv; charset=utf-8"
JSON_TYPE = "application/json"
UFF_TYPE = "application/octet-stream"


def safe_name(text: str) -> str:
    """A file name from user input: letters, digits, dots, dashes (at most 80 characters)."""
    name = re.sub(r"[^A-Za-z0-9.-]+", "-", text).strip(".-")[:80]
    return name or "download"


def csv_cell(value: Any) -> str:
    """One CSV cell: numbers in full (``repr``), None empty; a text a spreadsheet would run
    as a formula (starting with = + @, a tab, or a non-numeric -) gets a leading '."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if re.match(r"[=+@\t\r]", text) or (text.startswith("-") and not _number(text)):
        text = "'" + text
    return text


def _number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def csv_text(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> bytes:
    """RFC 4180 CSV (CRLF line ends, quoted where needed), UTF-8."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\r\n")
    w.writerow([csv_cell(h) for h in header])
    for row in rows:
        w.writerow([csv_cell(v) for v in row])
    return buf.getvalue().encode("utf-8")


def measurement_uff(session: Session, snapshot_id: int, measurement_id: int) -> Download:
    """An uploaded file of the snapshot as a binary UFF58 file: FRFs (function type 4, as
    stored: single precision) or time records (type 1), whatever format it came in."""
    get_snapshot(session, snapshot_id)  # NotFound: no such snapshot
    with session.begin():
        row = store.measurement_of(session, snapshot_id, measurement_id)
        if row.kind == "frf":
            datasets = frf_datasets(decode_frfs(row), binary=True)
        else:
            datasets = time_datasets(decode_records(row), binary=True)
        stem = row.filename.rsplit(".", 1)[0] if "." in row.filename else row.filename
    return f"{safe_name(stem)}.uff", UFF_TYPE, uff_bytes(datasets)


def _scalars(item: dict[str, Any]) -> list[str]:
    return [k for k, v in item.items() if not isinstance(v, (list, dict))]


def estimate_file(session: Session, snapshot_id: int, fmt: Format) -> Download:
    """The snapshot's stored modal estimate. JSON: as ``GET …/modal-estimate`` answers it
    without the chart. CSV: :func:`estimate_csv`."""
    est = stored_estimate(session, snapshot_id)
    name = f"modal-estimate-snapshot-{snapshot_id}"
    if fmt == "json":
        body = {k: v for k, v in est.items() if k != "chart"}
        return f"{name}.json", JSON_TYPE, json.dumps(body, indent=1).encode()
    return f"{name}.csv", CSV_TYPE, estimate_csv(est)


def estimate_csv(est: dict[str, Any]) -> bytes:
    """A modal estimate as CSV: one row per mode (``mode`` 1, 2, …), its scalar fields
    (frequency, damping, the model mode it pairs with, MAC, order, …) then its shape per
    response channel; then one row per not-matched pole (``mode`` "not matched"), its
    fields in the columns of the same name and its own (the nearest model mode, its MAC)
    after the modes' fields, with no shape."""
    modes: list[dict[str, Any]] = est["modes"]
    loose: list[dict[str, Any]] = est.get("not_matched", [])
    keys = _scalars(modes[0]) if modes else ["frequency_hz", "damping_ratio"]
    extra = [k for k in (_scalars(loose[0]) if loose else []) if k not in keys]
    channels = [str(c) for c in est.get("responses", [])]
    header = ["mode", *keys, *extra]
    header += [f"{part}({c})" for c in channels for part in ("shape_re", "shape_im")]
    rows = []
    for k, m in enumerate(modes, start=1):
        shape: list[Any] = []
        for re_, im in zip(m.get("shape_real", []), m.get("shape_imag", []), strict=False):
            shape += [re_, im]
        rows.append([k, *(m.get(key) for key in keys), *[None] * len(extra), *shape])
    rows += [["not matched", *(q.get(key) for key in [*keys, *extra])] for q in loose]
    return csv_text(header, [[*r, *[None] * (len(header) - len(r))] for r in rows])


GROUP_COLUMNS = (
    "group",
    "stiffness_factor",
    "stiffness_std",
    "stiffness_low",
    "stiffness_high",
    "stiffness_status",
    "damping_factor",
    "damping_std",
    "damping_low",
    "damping_high",
    "damping_status",
    "elements",
    "verdict",
)


def _group_row(g: dict[str, Any]) -> list[Any]:
    s_lo, s_hi = g.get("stiffness_interval") or (None, None)
    d_lo, d_hi = g.get("damping_interval") or (None, None)
    return [
        g["group"],
        g["stiffness_factor"],
        g.get("stiffness_std"),
        s_lo,
        s_hi,
        g["stiffness_status"],
        g.get("damping_factor"),
        g.get("damping_std"),
        d_lo,
        d_hi,
        g.get("damping_status"),
        " ".join(g.get("elements", [])),
        g["verdict"],
    ]


def identification_file(session: Session, snapshot_id: int, fmt: Format) -> Download:
    """The identification stored with the snapshot. JSON: the report as identify answered
    it. CSV: one row per group: factors (× the definition's), σ, 95 % interval, status,
    elements and the verdict sentence."""
    snap = get_snapshot(session, snapshot_id)
    report = snap.identification
    if report is None:
        raise NotFound(f"snapshot {snapshot_id} has no identification", "id")
    name = f"identification-snapshot-{snapshot_id}"
    if fmt == "json":
        return f"{name}.json", JSON_TYPE, json.dumps(report, indent=1).encode()
    rows = [_group_row(g) for g in report["groups"]]
    return f"{name}.csv", CSV_TYPE, csv_text(GROUP_COLUMNS, rows)
