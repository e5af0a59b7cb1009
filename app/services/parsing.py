"""Uploaded measurement files as they are read in a worker process: a spooled file's path
in, its parsed FRFs or time records (or the issues that word what is wrong) out. Imports
only the numerical core, so a spawned worker starts quickly and shares nothing with the
app; the app never holds a file's text, only what it parses to."""

from __future__ import annotations

import io
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from app.dynamics import Issue, ModelError
from app.dynamics.uff_io import MAX_LISTED_ERRORS, FrfSet, TimeRecord, h1, read_measurement_file

Kind = str  # "frf" | "running"


@dataclass(frozen=True, eq=False)
class ParsedFile:
    """One uploaded file as parsed: FRFs (``kind`` "frf") or running records."""

    filename: str
    file_format: str
    kind: Kind
    frfs: FrfSet | None
    records: list[TimeRecord]
    encoded: tuple[dict[str, Any], bytes] | None = None  # its stored form, when made


def where(filename: str, issues: Sequence[Issue], sep: str = ": ") -> list[Issue]:
    """Issues of a file, their paths prefixed with its name and ``sep``."""
    return [Issue(f"{filename}{sep}{i.path}" if i.path else filename, i.rule) for i in issues]


def read_upload(
    path: str | Path, filename: str, max_errors: int = MAX_LISTED_ERRORS, sep: str = ": "
) -> tuple[str, FrfSet | None, list[TimeRecord]] | list[Issue]:
    """(format, FRFs or None, time records) of the file at ``path`` (``filename``: the name
    it was uploaded under), or the issues that refuse it, their paths naming the file and
    then, after ``sep``, the dataset or line (errors travel as data: they need not
    pickle)."""
    try:
        return read_measurement_file(path, max_errors)
    except ModelError as err:  # DataError and the core's other refusals
        return where(filename, err.issues, sep)
    except (ValueError, IndexError) as err:  # numpy on a malformed table
        return [Issue(filename, f"not a readable measurement file ({str(err)[:200]})")]


def parse_upload(
    path: str | Path,
    filename: str,
    max_errors: int = MAX_LISTED_ERRORS,
    speed_rpm: float | None = None,
) -> ParsedFile | list[Issue]:
    """The file at ``path`` as a measurement of a snapshot, with its stored form (the
    worker does that work too: the app only checks and stores it): FRFs, FRFs by H1 of an
    impact test's force and response records, or running records (``speed_rpm``: the
    drive speed given with them); else the issues."""
    got = read_upload(path, filename, max_errors)
    if isinstance(got, list):
        return got
    fmt, frfs, records = got
    try:
        if frfs is None and any(r.quantity == "force" for r in records):
            frfs, records = h1(records), []  # an impact test's time records
    except ModelError as err:
        return where(filename, err.issues)
    if frfs is not None and records:
        return [Issue(filename, "holds both FRFs and time records: upload them apart")]
    if frfs is None and not records:
        return [Issue(filename, "no FRF and no time record in the file")]
    if frfs is not None:
        parsed = ParsedFile(filename, fmt, "frf", frfs, [])
        return replace(parsed, encoded=encode(parsed, None))
    parsed = ParsedFile(filename, fmt, "running", None, records)
    return replace(parsed, encoded=encode(parsed, speed_rpm))


def encode(parsed: ParsedFile, speed_rpm: float | None) -> tuple[dict[str, Any], bytes]:
    """The stored form of a parsed file: a JSON summary and the arrays (.npz)."""
    if parsed.frfs is not None:
        f = parsed.frfs
        # single precision, as analysers record (24-bit converters: ~6e-8 of full scale)
        arrays: dict[str, Any] = {"frequency_hz": f.frequency_hz, "H": f.H.astype(np.complex64)}
        if f.coherence is not None:
            arrays["coherence"] = f.coherence.astype(np.float32)
        summary: dict[str, Any] = {
            "frf_kind": f.kind,
            "responses": [str(c) for c in f.responses],
            "references": [str(c) for c in f.references],
            "lines": len(f.frequency_hz),
            "f_max_hz": float(f.frequency_hz[-1]),
            "df_hz": float(f.frequency_hz[1] - f.frequency_hz[0]),
            "coherence": f.coherence is not None,
        }
        if f.coherence is not None:
            summary["coherence_min"] = float(np.min(f.coherence[:, :, 1:]))
    else:
        recs = parsed.records
        arrays = {f"r{k}": r.data.astype(np.float32) for k, r in enumerate(recs)}
        summary = {
            "records": [
                {
                    "channel": str(r.channel),
                    "quantity": r.quantity,
                    "dt_s": r.dt,
                    "samples": len(r.data),
                    "reference": None if r.reference is None else str(r.reference),
                    "average": r.average,
                }
                for r in recs
            ],
            "speed_rpm": speed_rpm,
        }
    return summary, npz(arrays)


def npz(arrays: dict[str, Any]) -> bytes:
    """Arrays as a .npz file (what np.load reads), deflated at level 1: as small as the
    default level 6 within a few per cent on measured data (noise does not compress),
    several times faster."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for name, a in arrays.items():
            with zf.open(f"{name}.npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)
    return buf.getvalue()
