"""Uploaded measurement files as they are read in a worker process: a spooled file's path
in, its parsed FRFs or time records (or the issues that word what is wrong) out. Imports
only the numerical core, so a spawned worker starts quickly and shares nothing with the
app; the app never holds a file's text, only what it parses to."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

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
    path: str | Path, filename: str, max_errors: int = MAX_LISTED_ERRORS
) -> ParsedFile | list[Issue]:
    """The file at ``path`` as a measurement of a snapshot: FRFs, FRFs by H1 of an impact
    test's force and response records, or running records; else the issues."""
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
        return ParsedFile(filename, fmt, "frf", frfs, [])
    return ParsedFile(filename, fmt, "running", None, records)
