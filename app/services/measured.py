"""Measured data as CSV: the format of PUT /api/snapshots/{id}/measured and of a new
snapshot's ``measured_csv``."""

from __future__ import annotations

import csv
import io
import math
from typing import Any

from app.dynamics import ModelError

#: Optional columns of per-mode measurement errors (right after frequency_hz and
#: damping_ratio, any order): each becomes that key of the measured JSON, one per mode.
ERROR_COLUMNS = ("frequency_error", "damping_error", "mac_error")


def parse_measured_csv(text: str) -> dict[str, Any]:
    """CSV → measured JSON: a header ``frequency_hz[,damping_ratio][,frequency_error]
    [,damping_error][,mac_error][,<DOF label>…]`` and one row a mode; '#' lines are
    comments. A bad row is a ModelError naming its line; the errors' own rules (0 < e < 1)
    are checked with the rest of the data (app.dynamics.identify.Measured.from_dict)."""
    rows = [
        (n, r)
        for n, r in enumerate(csv.reader(io.StringIO(text)), start=1)
        if r and not r[0].lstrip().startswith("#")
    ]
    if not rows:
        raise ModelError.single("csv", "empty: expected a header and one row per mode")
    line, header = rows[0]
    header = [h.strip() for h in header]
    if not header or header[0] != "frequency_hz":
        raise ModelError.single(f"csv line {line}", "the header must start with frequency_hz")
    has_zeta = len(header) > 1 and header[1] == "damping_ratio"
    first = 2 if has_zeta else 1
    errors: list[str] = []
    while first < len(header) and header[first] in ERROR_COLUMNS:
        if header[first] in errors:
            raise ModelError.single(f"csv line {line}", f"{header[first]}: duplicate column")
        errors.append(header[first])
        first += 1
    dofs = header[first:]
    error_values: dict[str, list[float]] = {key: [] for key in errors}
    freq: list[float] = []
    zeta: list[float] = []
    shapes: list[list[float]] = []
    for line, row in rows[1:]:
        if len(row) != len(header):
            raise ModelError.single(
                f"csv line {line}", f"{len(row)} values, the header has {len(header)}"
            )
        values = []
        for col, cell in zip(header, row, strict=True):
            try:
                v = float(cell)
            except ValueError:
                raise ModelError.single(
                    f"csv line {line}", f"{col}: {cell!r} is not a number"
                ) from None
            if not math.isfinite(v):
                raise ModelError.single(f"csv line {line}", f"{col}: must be finite")
            values.append(v)
        if values[0] <= 0:
            raise ModelError.single(f"csv line {line}", "frequency_hz: must be > 0")
        freq.append(values[0])
        if has_zeta:
            zeta.append(values[1])
        for j, key in enumerate(errors):
            error_values[key].append(values[first - len(errors) + j])
        if dofs:
            shapes.append(values[first:])
    if not freq:
        raise ModelError.single("csv", "no data rows after the header")
    out: dict[str, Any] = {"frequencies_hz": freq}
    if has_zeta:
        out["damping_ratios"] = zeta
    out |= error_values
    if dofs:
        out["shape_dofs"] = dofs
        out["mode_shapes"] = shapes
    return out
