"""Measured data in and out: universal files (UFF dataset 58, via pyuff) and CSV.

Two kinds of data:

- :class:`FrfSet`: FRFs H (n_out × n_ref × n_freq, complex) on one frequency axis (Hz),
  with the reference (input) and response channels and, when estimated from time
  records or uploaded with them, the coherence. UFF58 function type 4 (coherence: type
  6, one per FRF on its axis); CSV ``frequency_hz`` then per FRF
  ``re(<resp>/<ref>)`` and ``im(…)`` (or ``mag(…)`` and ``phase_deg(…)``), ``coh(…)``.
- :class:`TimeRecord`: one channel's sampled time history (SI: N, m/s², m/s, m; a
  tachometer's speed trace in rpm), with its reference channel (the hammer's point for an
  impact test) and average number. UFF58 function type 1; CSV ``time_s`` then
  ``acc(<resp>[/<ref>])[#average]``, ``vel``, ``disp``, ``force`` or ``rpm``.

Units of a UFF58 time record: the ordinate's (record 9) unit label when it names a unit
of :data:`UNIT_LABELS` (``g``, ``mm/s``, ``in/s``, ``lbf`` …, case and spaces ignored;
UFF 58: supplied labels "take precedence"); with no label (blank or ``NONE``), the file's
unit system: the last dataset 164 before the record (SI = value / (length^a · force^b),
a and b the dimension of the record's specific data type), SI without one. A label that
is not known, or one of another quantity than the record's specific data type, is
refused (the dataset and the label named). The time axis (record 8) in s or ms.

A channel is written ``<node><direction>``, e.g. ``12+X``, ``3-Z`` (UFF codes ±1..±3).
H1 FRFs and coherence come from force/response records by Welch cross-spectra
(scipy.signal.csd, one segment per average). A bad file raises :class:`DataError` naming
the dataset (1-based, in file order) or the CSV line and the rule.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Literal

import numpy as np
import orjson
import pyuff

from .measurement import CHANNEL_PATTERN, DIRECTION_NAMES, Channel, parse_channel
from .model import FloatArray, Issue, ModelError

ComplexArray = np.ndarray[Any, np.dtype[np.complex128]]
Quantity = Literal["force", "acceleration", "velocity", "displacement", "speed"]
FrfKind = Literal["receptance", "mobility", "accelerance"]

#: UFF58 record 8/9 "specific data type" codes.
UFF_QUANTITY: dict[Quantity, int] = {
    "displacement": 8,
    "velocity": 11,
    "acceleration": 12,
    "force": 13,
    "speed": 19,  # a tachometer's speed trace, rpm (UFF: 19 - rpm)
}
UFF_FRF_NUMERATOR: dict[FrfKind, Quantity] = {
    "receptance": "displacement",
    "mobility": "velocity",
    "accelerance": "acceleration",
}
_QUANTITY_OF_CODE = {v: k for k, v in UFF_QUANTITY.items()}
_ABSCISSA_TIME, _ABSCISSA_FREQUENCY = 17, 18
CSV_QUANTITY: dict[str, Quantity] = {
    "acc": "acceleration",
    "vel": "velocity",
    "disp": "displacement",
    "force": "force",
    "rpm": "speed",
}
_CSV_NAME = {v: k for k, v in CSV_QUANTITY.items()}
_CHANNEL = CHANNEL_PATTERN

_G0 = 9.80665  # standard gravity, m/s² (ISO 80000-3)
_INCH, _FOOT, _LBF = 0.0254, 0.3048, 4.4482216152605  # m, m, N (international)
#: Unit labels of a record's ordinate: label (lower case, no spaces, ``^``/``**``/``²``
#: written as ``2``) → (quantity, factor to SI: N, m/s², m/s, m; rpm for speed).
UNIT_LABELS: dict[str, tuple[Quantity, float]] = {
    "m/s2": ("acceleration", 1.0),
    "mm/s2": ("acceleration", 1e-3),
    "g": ("acceleration", _G0),
    "in/s2": ("acceleration", _INCH),
    "ft/s2": ("acceleration", _FOOT),
    "m/s": ("velocity", 1.0),
    "mm/s": ("velocity", 1e-3),
    "cm/s": ("velocity", 1e-2),
    "in/s": ("velocity", _INCH),
    "ips": ("velocity", _INCH),
    "ft/s": ("velocity", _FOOT),
    "m": ("displacement", 1.0),
    "mm": ("displacement", 1e-3),
    "um": ("displacement", 1e-6),
    "µm": ("displacement", 1e-6),
    "μm": ("displacement", 1e-6),
    "in": ("displacement", _INCH),
    "mil": ("displacement", 1e-3 * _INCH),
    "n": ("force", 1.0),
    "kn": ("force", 1e3),
    "lbf": ("force", _LBF),
    "kgf": ("force", _G0),
    "rpm": ("speed", 1.0),
    "1/min": ("speed", 1.0),
    "r/min": ("speed", 1.0),
}
#: The label written with each quantity (its SI unit; rpm for speed).
SI_LABELS: dict[Quantity, str] = {
    "acceleration": "m/s^2",
    "velocity": "m/s",
    "displacement": "m",
    "force": "N",
    "speed": "rpm",
}
#: Unit labels of a time axis → s.
TIME_LABELS = {"s": 1.0, "sec": 1.0, "ms": 1e-3}
_NO_LABEL = ("", "none")
#: Length and force exponents of each quantity's unit (time is always s).
_EXPONENTS: dict[Quantity, tuple[int, int]] = {
    "acceleration": (1, 0),
    "velocity": (1, 0),
    "displacement": (1, 0),
    "force": (0, 1),
    "speed": (0, 0),
}


def unit_key(label: str) -> str:
    """A unit label as :data:`UNIT_LABELS` keys it (``m/s^2`` → ``m/s2``, ``G`` → ``g``)."""
    key = "".join(str(label).split()).lower()
    for sq in ("^2", "**2", "²"):
        key = key.replace(sq, "2")
    return key


def ordinate_factor(
    d: dict[str, Any], quantity: Quantity, units: dict[str, Any] | None
) -> float | str:
    """The factor taking a dataset 58's ordinate (record 9) to SI (rpm for speed), from its
    unit label, else from its quantity's dimension and the file's dataset 164 (``units``:
    pyuff's 164 dictionary, None: SI); a string is the rule the record breaks."""
    label = str(d.get("ordinate_axis_units_lab", "")).strip()
    key = unit_key(label)
    if key not in _NO_LABEL:
        if key not in UNIT_LABELS:
            return f"ordinate unit {label!r} is not known (known: {', '.join(UNIT_LABELS)})"
        q, factor = UNIT_LABELS[key]
        if q != quantity:
            return f"ordinate unit {label!r} is a {q} unit, the record is {quantity}"
        return factor
    if units is None:
        return 1.0
    # record 9's exponent fields are "relevant only if the specific data type is general"
    # (UFF 58): a specific type carries its own dimension
    e_len, e_force = _EXPONENTS[quantity]
    length, force = float(units.get("length", 1.0)), float(units.get("force", 1.0))
    if not (length > 0 and force > 0 and math.isfinite(length * force)):
        return "dataset 164's length and force factors must be positive"
    if quantity == "speed":
        return 1.0
    return 1.0 / (length**e_len * force**e_force)


def time_factor(d: dict[str, Any]) -> float | str:
    """The factor taking a dataset 58's abscissa (time) to s; a string: the rule broken."""
    label = str(d.get("abscissa_axis_units_lab", "")).strip()
    key = unit_key(label)
    if key in _NO_LABEL:
        return 1.0
    if key not in TIME_LABELS:
        return f"abscissa unit {label!r} is not a time unit ({', '.join(TIME_LABELS)})"
    return TIME_LABELS[key]


class DataError(ModelError):
    """A measured-data file that breaks a rule; ``issues`` locate it (dataset or line)."""


@dataclass(frozen=True, eq=False)
class FrfSet:
    """FRFs H[i, j, :] from reference j to response i at ``frequency_hz`` (Hz, ascending).

    kind: receptance m/N, mobility m/(N·s) or accelerance m/(N·s²). coherence: the same
    shape as H (ordinary coherence of the H1 estimate) or None.
    """

    frequency_hz: FloatArray
    H: ComplexArray
    references: tuple[Channel, ...]
    responses: tuple[Channel, ...]
    kind: FrfKind = "accelerance"
    coherence: FloatArray | None = None

    def __post_init__(self) -> None:
        shape = (len(self.responses), len(self.references), len(self.frequency_hz))
        if self.H.shape != shape:
            raise ValueError(f"H has shape {self.H.shape}, expected {shape}")
        if self.coherence is not None and self.coherence.shape != shape:
            raise ValueError(f"coherence has shape {self.coherence.shape}, expected {shape}")

    def up_to(self, f_max: float) -> FrfSet:
        """The same FRFs on the lines f ≤ f_max (Hz)."""
        k = self.frequency_hz <= f_max
        coh = None if self.coherence is None else self.coherence[:, :, k]
        return FrfSet(
            self.frequency_hz[k], self.H[:, :, k], self.references, self.responses, self.kind, coh
        )


@dataclass(frozen=True, eq=False)
class TimeRecord:
    """One channel's samples at spacing ``dt`` (s), in SI units of ``quantity``.

    reference: the reference channel (for an impact test the hammer's point and
    direction; None for running records). average: 1-based index of the hit / record.
    """

    channel: Channel
    quantity: Quantity
    dt: float
    data: FloatArray
    reference: Channel | None = None
    average: int = 1


def _channel_text(c: Channel) -> str:
    return f"{c.node}{DIRECTION_NAMES[c.direction]}"


# ----------------------------------------------------------------------------- UFF write


def frf_datasets(frfs: FrfSet, binary: bool = False) -> list[dict[str, Any]]:
    """pyuff dataset-58 dictionaries (function type 4), one per response/reference pair,
    each followed by its coherence (function type 6) when the set has one."""
    f = frfs.frequency_hz
    even = len(f) > 1 and bool(np.allclose(np.diff(f), f[1] - f[0], rtol=1e-9, atol=0))
    numerator = UFF_QUANTITY[UFF_FRF_NUMERATOR[frfs.kind]]
    out = []
    for i, rsp in enumerate(frfs.responses):
        for j, ref in enumerate(frfs.references):
            pair = (rsp, ref, f, even, binary)
            out.append(_frequency_dataset(4, frfs.H[i, j], pair, numerator, UFF_QUANTITY["force"]))
            if frfs.coherence is not None:
                out.append(_frequency_dataset(6, frfs.coherence[i, j].astype(float), pair, 0, 0))
    return out


def _frequency_dataset(
    func_type: int,
    data: np.ndarray[Any, Any],
    pair: tuple[Channel, Channel, FloatArray, bool, bool],
    ordinate: int,
    denominator: int,
) -> dict[str, Any]:
    """One pyuff dataset-58 dictionary of a function of frequency: an FRF (type 4) or its
    coherence (type 6) of response/reference ``pair`` (with the axis, its even spacing and
    whether binary)."""
    rsp, ref, f, even, binary = pair
    label = "FRF" if func_type == 4 else "COH"
    return dict(
        pyuff.prepare_58(
            binary=int(binary),
            func_type=func_type,
            id1=f"{label} {_channel_text(rsp)}/{_channel_text(ref)}",
            rsp_node=rsp.node,
            rsp_dir=rsp.direction,
            ref_node=ref.node,
            ref_dir=ref.direction,
            data=data,
            x=np.asarray(f, float),
            abscissa_spacing=int(even),
            abscissa_spec_data_type=_ABSCISSA_FREQUENCY,
            abscissa_axis_units_lab="Hz",
            ordinate_spec_data_type=ordinate,
            orddenom_spec_data_type=denominator,
        )
    )


def time_datasets(records: Sequence[TimeRecord], binary: bool = False) -> list[dict[str, Any]]:
    """pyuff dataset-58 dictionaries (function type 1), one per record; the average
    number goes in the load case field."""
    out = []
    for r in records:
        ref = r.reference or Channel(0, 0)
        out.append(
            pyuff.prepare_58(
                binary=int(binary),
                func_type=1,
                id1=f"{r.quantity} {_channel_text(r.channel)} average {r.average}",
                load_case_id=r.average,
                rsp_node=r.channel.node,
                rsp_dir=r.channel.direction,
                ref_node=ref.node,
                ref_dir=ref.direction,
                data=np.asarray(r.data, float),
                x=r.dt * np.arange(len(r.data)),
                abscissa_spacing=1,
                abscissa_spec_data_type=_ABSCISSA_TIME,
                abscissa_axis_units_lab="s",
                ordinate_spec_data_type=UFF_QUANTITY[r.quantity],
                ordinate_axis_units_lab=SI_LABELS[r.quantity],
                orddenom_spec_data_type=0,  # a time record has no denominator
                z_axis_spec_data_type=0,
            )
        )
    return out


def write_uff(path: str | Path, datasets: Sequence[dict[str, Any]]) -> None:
    """Write pyuff dataset dictionaries to a new universal file (overwrites)."""
    # pyuff's "overwrite" mode truncates again after a binary set's header: truncate
    # here and append every set instead
    Path(path).write_bytes(b"")
    pyuff.UFF(str(path)).write_sets(list(datasets), mode="add")


def uff_bytes(datasets: Sequence[dict[str, Any]]) -> bytes:
    """The universal file of pyuff dataset dictionaries, as bytes (an upload's content)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "data.uff"
        write_uff(path, datasets)
        return path.read_bytes()


# ------------------------------------------------------------------------------ UFF read


def _uff_channel(d: dict[str, Any], key: str, k: int, issues: list[Issue]) -> Channel | None:
    node, direction = int(d.get(f"{key}_node", 0)), int(d.get(f"{key}_dir", 0))
    name = {"rsp": "response", "ref": "reference"}[key]
    if node <= 0:
        issues.append(Issue(f"dataset {k}", f"{name} node {node} must be a positive integer"))
        return None
    if direction not in DIRECTION_NAMES:
        issues.append(
            Issue(f"dataset {k}", f"{name} direction {direction} not supported (±1, ±2, ±3)")
        )
        return None
    return Channel(node, direction)


def read_uff(path: str | Path) -> tuple[FrfSet | None, list[TimeRecord]]:
    """Read the dataset-58 functions of a universal file: FRFs (function type 4) as one
    :class:`FrfSet`, time records (type 1) as a list. Other dataset types (units,
    geometry) are skipped; DataError names each bad dataset (1-based) and its rule."""
    try:
        uff = pyuff.UFF(str(path))
        types = [int(t) for t in uff.get_set_types()]
    except Exception as exc:  # pyuff raises bare Exceptions on unreadable files
        raise DataError([Issue("file", f"not a readable universal file ({exc})")]) from exc
    issues: list[Issue] = []
    frfs: list[_FrfItem] = []
    coherences: list[_CohItem] = []
    records: list[TimeRecord] = []
    if 58 not in types:
        raise DataError([Issue("file", "no dataset 58 (function at nodal DOF) in the file")])
    units: dict[str, Any] | None = None  # the last dataset 164 read (None: SI)
    for n, t in enumerate(types):
        k = n + 1
        if t not in (58, 164):
            continue
        try:
            d = uff.read_sets(n)
        except Exception as exc:
            issues.append(Issue(f"dataset {k}", f"cannot be read ({exc})"))
            continue
        if t == 164:
            units = d
            continue
        ft = int(d.get("func_type", -1))
        if ft not in (1, 4, 6):
            issues.append(Issue(f"dataset {k}", f"function type {ft} not supported (1, 4 or 6)"))
            continue
        x = np.asarray(d.get("x", []), float)
        y = np.asarray(d.get("data", []))
        if len(x) < 2 or len(x) != len(y) or not np.isfinite(x).all():
            issues.append(Issue(f"dataset {k}", "needs at least 2 finite abscissa values"))
            continue
        if not np.isfinite(y).all():
            issues.append(Issue(f"dataset {k}", "data must be finite numbers"))
            continue
        rsp = _uff_channel(d, "rsp", k, issues)
        if ft in (4, 6):
            _frequency_item(d, k, rsp, (x, y), (frfs, coherences), issues)
        else:
            rec = _time_record(d, k, x, y, units, issues)
            if rec is not None and rsp is not None:
                records.append(TimeRecord(rsp, rec[0], rec[1], rec[2], rec[3], rec[4]))
    frf_set = _assemble_frfs(frfs, issues) if frfs else None
    if coherences and frf_set is None and not issues:
        issues.append(Issue("file", "coherence (function type 6) without FRFs (type 4)"))
    if frf_set is not None and coherences:
        frf_set = _with_coherence(frf_set, coherences, issues)
    if issues:
        raise DataError(issues)
    return frf_set, records


_FrfItem = tuple[int, Channel, Channel, FloatArray, ComplexArray, FrfKind]
_CohItem = tuple[int, Channel, Channel, FloatArray, FloatArray]


def _frequency_item(
    d: dict[str, Any],
    k: int,
    rsp: Channel | None,
    xy: tuple[FloatArray, np.ndarray[Any, Any]],
    out: tuple[list[_FrfItem], list[_CohItem]],
    issues: list[Issue],
) -> None:
    """Add a dataset ``k`` of function type 4 (an FRF) or 6 (the ordinary coherence of an
    FRF, real 0…1) to ``out`` (FRFs, coherences), or its problems to ``issues``."""
    x, y = xy
    ref = _uff_channel(d, "ref", k, issues)
    if int(d.get("func_type", -1)) == 6:
        c = np.real(y).astype(float)
        if not ((c >= 0) & (c <= 1 + 1e-9)).all():
            issues.append(Issue(f"dataset {k}", "coherence must lie between 0 and 1"))
        elif rsp is not None and ref is not None:
            out[1].append((k, rsp, ref, x, np.minimum(c, 1.0)))
        return
    ordinate = int(d.get("ordinate_spec_data_type", 0))
    kinds = {UFF_QUANTITY[q]: kind for kind, q in UFF_FRF_NUMERATOR.items()}
    if ordinate not in kinds:
        issues.append(
            Issue(
                f"dataset {k}",
                f"ordinate type {ordinate} is not a displacement (8), velocity (11) "
                "or acceleration (12) FRF",
            )
        )
    elif not np.iscomplexobj(y):
        issues.append(Issue(f"dataset {k}", "an FRF must be complex"))
    elif rsp is not None and ref is not None:
        out[0].append((k, rsp, ref, x, y.astype(complex), kinds[ordinate]))


def _with_coherence(frfs: FrfSet, items: Sequence[_CohItem], issues: list[Issue]) -> FrfSet:
    """The FRFs with the coherence of type-6 datasets: one per FRF, on the FRFs' axis."""
    coh = np.full(frfs.H.shape, np.nan)
    for k, rsp, ref, f, c in items:
        if rsp not in frfs.responses or ref not in frfs.references:
            issues.append(Issue(f"dataset {k}", f"coherence of {rsp}/{ref}, which has no FRF"))
        elif len(f) != len(frfs.frequency_hz) or not np.allclose(
            f, frfs.frequency_hz, rtol=1e-9, atol=1e-12
        ):
            issues.append(Issue(f"dataset {k}", "coherence frequency axis differs from the FRFs'"))
        else:
            coh[frfs.responses.index(rsp), frfs.references.index(ref)] = c
    if np.isnan(coh).any() and not issues:
        issues.append(Issue("file", "coherence (function type 6) missing for some FRFs"))
    if issues:
        return frfs
    return FrfSet(frfs.frequency_hz, frfs.H, frfs.references, frfs.responses, frfs.kind, coh)


def _time_record(
    d: dict[str, Any],
    k: int,
    x: FloatArray,
    y: np.ndarray[Any, Any],
    units: dict[str, Any] | None,
    issues: list[Issue],
) -> tuple[Quantity, float, FloatArray, Channel | None, int] | None:
    """(quantity, dt s, samples in SI, reference, average) of a function-type-1 dataset
    ``k``, or None with its problems added to ``issues``."""
    where = f"dataset {k}"
    ordinate = int(d.get("ordinate_spec_data_type", 0))
    if ordinate not in _QUANTITY_OF_CODE:
        issues.append(
            Issue(
                where,
                f"ordinate type {ordinate} is not force (13), acceleration (12), "
                "velocity (11), displacement (8) or rpm (19, a tachometer)",
            )
        )
        return None
    if np.iscomplexobj(y):
        issues.append(Issue(where, "a time record must be real"))
        return None
    quantity = _QUANTITY_OF_CODE[ordinate]
    t_factor, factor = time_factor(d), ordinate_factor(d, quantity, units)
    for f in (t_factor, factor):
        if isinstance(f, str):
            issues.append(Issue(where, f))
    if isinstance(t_factor, str) or isinstance(factor, str):
        return None
    dt = float(x[1] - x[0]) * t_factor
    if dt <= 0 or not np.allclose(np.diff(x), x[1] - x[0], rtol=1e-6, atol=0):
        issues.append(Issue(where, "a time record must be evenly spaced"))
        return None
    ref = _uff_channel(d, "ref", k, issues) if int(d.get("ref_node", 0)) else None
    avg = max(int(d.get("load_case_id", 1)), 1)
    return quantity, dt, factor * y.astype(float), ref, avg


def _assemble_frfs(
    items: Sequence[tuple[int, Channel, Channel, FloatArray, ComplexArray, FrfKind]],
    issues: list[Issue],
) -> FrfSet | None:
    k0, _, _, f0, _, kind0 = items[0]
    rsps = list(dict.fromkeys(it[1] for it in items))
    refs = list(dict.fromkeys(it[2] for it in items))
    H = np.full((len(rsps), len(refs), len(f0)), np.nan, complex)
    for k, rsp, ref, f, y, kind in items:
        if len(f) != len(f0) or not np.allclose(f, f0, rtol=1e-9, atol=1e-12):
            issues.append(Issue(f"dataset {k}", f"frequency axis differs from dataset {k0}'s"))
        elif kind != kind0:
            issues.append(Issue(f"dataset {k}", f"{kind} FRF among {kind0} ones"))
        elif not np.isnan(H[rsps.index(rsp), refs.index(ref), 0]):
            issues.append(Issue(f"dataset {k}", f"second FRF {_channel_text(rsp)}/{ref}"))
        else:
            H[rsps.index(rsp), refs.index(ref)] = y
    if np.isnan(H.real).any() and not issues:
        issues.append(Issue("file", "FRFs missing for some response/reference pairs"))
    if issues:
        return None
    return FrfSet(f0, H, tuple(refs), tuple(rsps), kind0)


# ------------------------------------------------------------------------------------ CSV


def frf_csv(frfs: FrfSet) -> str:
    """CSV text: a comment with the kind, ``frequency_hz``, then re/im (and coh) per FRF."""
    cols = ["frequency_hz"]
    data = [frfs.frequency_hz]
    for i, rsp in enumerate(frfs.responses):
        for j, ref in enumerate(frfs.references):
            tag = f"({_channel_text(rsp)}/{_channel_text(ref)})"
            cols += [f"re{tag}", f"im{tag}"]
            data += [frfs.H[i, j].real, frfs.H[i, j].imag]
            if frfs.coherence is not None:
                cols.append(f"coh{tag}")
                data.append(frfs.coherence[i, j])
    return _write_csv(f"# frf: {frfs.kind}", cols, data)


def time_csv(records: Sequence[TimeRecord]) -> str:
    """CSV text: ``time_s`` then one column per record (all on one time axis)."""
    dt, n = records[0].dt, len(records[0].data)
    if any(r.dt != dt or len(r.data) != n for r in records):
        raise ValueError("records must share dt and length to go in one CSV")
    cols = ["time_s"]
    for r in records:
        ref = f"/{_channel_text(r.reference)}" if r.reference else ""
        cols.append(f"{_CSV_NAME[r.quantity]}({_channel_text(r.channel)}{ref})#{r.average}")
    t = np.asarray(dt * np.arange(n), float)
    return _write_csv("# time records", cols, [t] + [r.data for r in records])


def _write_csv(comment: str, cols: list[str], data: list[FloatArray]) -> str:
    buf = io.StringIO()
    buf.write(comment + "\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for row in np.column_stack(data):
        w.writerow([repr(float(v)) for v in row])
    return buf.getvalue()


#: The bytes of a CSV table of plain numbers (what JSON reads as numbers, and blanks).
_NUMBER_BYTES = b"0123456789+-.eE, \t\r"
#: The first column of a measured-data CSV file: FRFs or time records.
_CSV_FIRST_COLUMNS = ("frequency_hz", "time_s")
#: Bad lines of a CSV file worded in one DataError; the rest are counted, not listed.
MAX_LISTED_ERRORS = 50
#: Bytes of complete lines a CSV file is read and parsed in at a time (memory: a few of
#: these, plus the table of floats).
CSV_CHUNK_BYTES = 1 << 20


@dataclass(frozen=True, eq=False)
class CsvTable:
    """A measured-data CSV file as numbers: ``values`` (rows × columns, finite floats) with
    the 1-based file line of each row, the header (its line and cells) and the first
    ``#`` comment."""

    header_line: int
    header: list[str]
    values: FloatArray
    lines: np.ndarray[Any, np.dtype[np.int64]]
    comment: str


class _Errors:
    """The first ``limit`` issues of a file, and a count of the lines beyond them."""

    def __init__(self, limit: int) -> None:
        self.limit, self.listed, self.more = limit, list[Issue](), 0

    def add(self, issue: Issue) -> None:
        if len(self.listed) < self.limit:
            self.listed.append(issue)
        else:
            self.more += 1

    def issues(self) -> list[Issue]:
        """The listed issues, then one saying how many more lines have errors."""
        if not self.more:
            return self.listed
        more = f"{self.more:,}".replace(",", " ")
        return [*self.listed, Issue("", f"… and {more} more lines with errors")]


def _text(line: bytes) -> str:
    return line.decode("utf-8", errors="replace")


def _line_values(line: bytes, n: int, ncols: int) -> list[float] | Issue:
    """One data line by the rule of every cell (the slow path: it words what is wrong):
    ``ncols`` comma-separated cells (quotes as in RFC 4180), each a finite number."""
    cells: list[Any] = next(csv.reader([_text(line)])) if b'"' in line else line.split(b",")
    if len(cells) != ncols:
        return Issue(f"line {n}", f"expected {ncols} columns, got {len(cells)}")
    vals = []
    for c, cell in enumerate(cells, start=1):
        try:
            v = float(cell)
        except ValueError:
            v = math.nan
        if not math.isfinite(v):
            text = cell if isinstance(cell, str) else _text(cell)
            return Issue(f"line {n}", f"column {c}: {text!r} is not a finite number")
        vals.append(v)
    return vals


def _numbers(flat: bytes) -> FloatArray | None:
    """Comma-separated numbers as floats: read as one JSON array (orjson: about 3× float()
    per cell, and as exact) when the text holds nothing but numbers, else by float() of
    each cell (which takes ``+1``, ``.5``, ``1.``, ``1_000`` too); None if a cell is none."""
    if not flat.translate(None, _NUMBER_BYTES):  # digits, signs, points, exponents only
        try:
            return np.array(orjson.loads(b"[" + flat + b"]"), float)
        except (orjson.JSONDecodeError, ValueError, OverflowError):
            pass  # JSON's stricter number grammar, or 1e999: cell by cell
    try:
        parts = flat.split(b",")
        return np.fromiter(map(float, parts), float, count=len(parts))
    except ValueError:
        return None


def _fast_chunk(piece: bytes, ncols: int) -> FloatArray | None:
    """Complete data lines (``piece`` ends with a newline) as one float array in one pass,
    or None when any line is not exactly ``ncols`` finite numbers (the slow path words it)."""
    a = np.frombuffer(piece, np.uint8)
    ends = np.flatnonzero(a == 10)
    starts = np.concatenate(([0], ends[:-1] + 1))
    commas = np.add.reduceat(a == 44, starts, dtype=np.int64)
    if len(ends) == 0 or np.any(commas != ncols - 1) or np.any(ends == starts):
        return None
    flat = piece[:-1].replace(b"\n", b",")
    vals = _numbers(flat)
    if vals is None or len(vals) != len(ends) * ncols or not np.isfinite(vals).all():
        return None
    return vals.reshape(len(ends), ncols)


def _slow_chunk(
    piece: bytes, first: int, ncols: int, errors: _Errors
) -> tuple[list[list[float]], list[int], str]:
    """The rows of lines that the one-pass parse refused, line by line: blank and ``#``
    lines skipped, each bad line one issue. Returns the rows, their lines and the first
    comment."""
    rows: list[list[float]] = []
    lines: list[int] = []
    comment = ""
    for n, line in enumerate(piece.split(b"\n")[:-1], start=first):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith(b"#"):
            comment = comment or _text(stripped).lstrip("# ").strip()
            continue
        got = _line_values(line, n, ncols)
        if isinstance(got, Issue):
            errors.add(got)
        else:
            rows.append(got)
            lines.append(n)
    return rows, lines, comment


def _read_header(f: BinaryIO) -> tuple[int, list[str], str]:
    """(line, cells, first comment) of the header: the first line neither blank nor ``#``."""
    comment = ""
    n = 0
    for raw in iter(f.readline, b""):
        n += 1
        try:
            line = raw.decode("utf-8-sig" if n == 1 else "utf-8")
        except UnicodeDecodeError:
            raise DataError([Issue("file", "neither a universal file nor UTF-8 CSV")]) from None
        if not line.strip():
            continue
        if line.lstrip().startswith("#"):
            comment = comment or line.lstrip("# ").strip()
            continue
        return n, [c.strip() for c in next(csv.reader([line.rstrip("\r\n")]))], comment
    raise DataError([Issue("line 1", "no header line")])


def _pieces(f: BinaryIO) -> Iterator[bytes]:
    """The file from its position in pieces of about CSV_CHUNK_BYTES of whole lines, each
    ending with a newline."""
    while block := f.read(CSV_CHUNK_BYTES):
        rest = f.readline() if not block.endswith(b"\n") else b""
        piece = block + rest
        yield piece if piece.endswith(b"\n") else piece + b"\n"


def read_csv_table(
    f: BinaryIO, max_errors: int = MAX_LISTED_ERRORS, first_columns: tuple[str, ...] = ()
) -> CsvTable:
    """Read a CSV file (binary, from its start) into one float table: each piece of lines
    in one pass; only a piece that pass refuses is read line by line, to word each bad
    line (its line, column and rule). DataError lists the first ``max_errors`` bad lines
    and counts the rest. Memory: the table, its line numbers and a few pieces.
    ``first_columns``: the names one of which the header must start with (checked before
    any data line is read)."""
    header_line, header, comment = _read_header(f)
    if first_columns and not header[0].startswith(first_columns):
        raise DataError(
            [
                Issue(
                    "line 1", "a CSV header must start with frequency_hz (FRFs) or time_s (records)"
                )
            ]
        )
    ncols = len(header)
    errors = _Errors(max_errors)
    blocks: list[FloatArray] = []
    numbers: list[np.ndarray[Any, np.dtype[np.int64]]] = []
    line = header_line + 1
    for piece in _pieces(f):
        k = piece.count(b"\n")
        fast = _fast_chunk(piece, ncols)
        if fast is not None:
            blocks.append(fast)
            numbers.append(np.arange(line, line + k, dtype=np.int64))
        else:
            rows, lines, first_comment = _slow_chunk(piece, line, ncols, errors)
            comment = comment or first_comment
            if rows:
                blocks.append(np.array(rows, float).reshape(-1, ncols))
                numbers.append(np.array(lines, np.int64))
        line += k
    issues = errors.issues()
    if not issues and not blocks:
        issues = [Issue(f"line {header_line + 1}", "no data rows")]
    if issues:
        raise DataError(issues)
    values = blocks[0] if len(blocks) == 1 else np.concatenate(blocks)
    blocks.clear()
    return CsvTable(header_line, header, values, np.concatenate(numbers), comment)


def _table(text: str | bytes | CsvTable) -> CsvTable:
    if isinstance(text, CsvTable):
        return text
    data = text.encode() if isinstance(text, str) else text
    return read_csv_table(io.BytesIO(data))


def read_frf_csv(text: str | bytes | CsvTable) -> FrfSet:
    """Parse :func:`frf_csv` text (re/im or mag/phase_deg columns, optional coh)."""
    table = _table(text)
    hl, header, comment = table.header_line, table.header, table.comment
    issues: list[Issue] = []
    if header[0] != "frequency_hz":
        issues.append(Issue(f"line {hl}", "first column must be frequency_hz"))
    parts: dict[tuple[Channel, Channel], dict[str, int]] = {}
    pat = re.compile(rf"(re|im|mag|phase_deg|coh)\({_CHANNEL}/{_CHANNEL}\)")
    for c, name in enumerate(header[1:], start=1):
        m = pat.fullmatch(name)
        if not m:
            issues.append(
                Issue(f"line {hl}", f"column {c + 1}: {name!r} is not re|im|mag|phase_deg|coh(…)")
            )
            continue
        rsp = parse_channel(m.group(2) + m.group(3))
        ref = parse_channel(m.group(4) + m.group(5))
        assert rsp is not None and ref is not None
        slot = parts.setdefault((rsp, ref), {})
        if m.group(1) in slot:
            issues.append(Issue(f"line {hl}", f"column {c + 1}: {name!r} repeated"))
        slot[m.group(1)] = c
    for (rsp, ref), slot in parts.items():
        pair = {"re", "im"} <= slot.keys() or {"mag", "phase_deg"} <= slot.keys()
        mixed = {"re", "im"} & slot.keys() and {"mag", "phase_deg"} & slot.keys()
        if not pair or mixed:
            issues.append(
                Issue(
                    f"line {hl}",
                    f"FRF {_channel_text(rsp)}/{_channel_text(ref)} needs re and im, "
                    "or mag and phase_deg",
                )
            )
    if issues:
        raise DataError(issues)
    data = table.values
    f = data[:, 0]
    bad = np.flatnonzero(np.diff(f) <= 0)
    if len(bad):
        raise DataError([Issue(f"line {table.lines[bad[0] + 1]}", "frequency must increase")])
    rsps = list(dict.fromkeys(k[0] for k in parts))
    refs = list(dict.fromkeys(k[1] for k in parts))
    H = np.full((len(rsps), len(refs), len(f)), np.nan, complex)
    coh = np.full(H.shape, np.nan) if all("coh" in s for s in parts.values()) else None
    for (rsp, ref), slot in parts.items():
        i, j = rsps.index(rsp), refs.index(ref)
        if "re" in slot:
            H[i, j] = data[:, slot["re"]] + 1j * data[:, slot["im"]]
        else:
            H[i, j] = data[:, slot["mag"]] * np.exp(1j * np.radians(data[:, slot["phase_deg"]]))
        if coh is not None:
            coh[i, j] = data[:, slot["coh"]]
    if np.isnan(H.real).any():
        raise DataError([Issue(f"line {hl}", "FRFs missing for some response/reference pairs")])
    kind: FrfKind = "accelerance"
    m = re.search(r"frf:\s*(\w+)", comment)
    if m and m.group(1) in UFF_FRF_NUMERATOR:
        kind = m.group(1)  # type: ignore[assignment]
    return FrfSet(f, H, tuple(refs), tuple(rsps), kind, coh)


def read_time_csv(text: str | bytes | CsvTable) -> list[TimeRecord]:
    """Parse :func:`time_csv` text: ``time_s`` then ``acc|vel|disp|force|rpm(<ch>[/<ref>])[#k]``
    (SI units: m/s², m/s, m, N; rpm)."""
    table = _table(text)
    hl, header = table.header_line, table.header
    issues: list[Issue] = []
    if header[0] != "time_s":
        issues.append(Issue(f"line {hl}", "first column must be time_s"))
    pat = re.compile(rf"(acc|vel|disp|force|rpm)\({_CHANNEL}(?:/{_CHANNEL})?\)(?:#(\d+))?")
    specs = []
    for c, name in enumerate(header[1:], start=1):
        m = pat.fullmatch(name)
        if not m:
            issues.append(
                Issue(f"line {hl}", f"column {c + 1}: {name!r} is not acc|vel|disp|force|rpm(…)")
            )
            continue
        ch = parse_channel(m.group(2) + m.group(3))
        ref = parse_channel(m.group(4) + m.group(5)) if m.group(4) else None
        assert ch is not None
        specs.append((c, CSV_QUANTITY[m.group(1)], ch, ref, int(m.group(6) or 1)))
    if issues:
        raise DataError(issues)
    data = table.values
    t = data[:, 0]
    dt = float(t[1] - t[0]) if len(t) > 1 else 0.0
    if dt <= 0 or not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        bad = int(np.argmax(np.abs(np.diff(t) - dt) > 1e-6 * abs(dt))) + 1 if dt > 0 else 1
        raise DataError([Issue(f"line {table.lines[bad]}", "time_s must be evenly spaced")])
    return [TimeRecord(ch, q, dt, data[:, c].copy(), ref, avg) for c, q, ch, ref, avg in specs]


# ------------------------------------------------------------------------------------ H1


def h1(records: Sequence[TimeRecord]) -> FrfSet:
    """H1 FRFs and coherence from impact-test time records: per reference, the force
    records (channel = reference) and each response's records with the same average
    numbers. Each average is one Welch segment (rectangular window, no overlap: a hit
    whose response has died out within the record needs no window)."""
    import scipy.signal as sig

    forces = [r for r in records if r.quantity == "force"]
    responses = [r for r in records if r.quantity != "force"]
    if not forces:
        raise DataError([Issue("records", "no force record: H1 needs the hammer's force")])
    qs = {r.quantity for r in responses}
    if len(qs) != 1:
        raise DataError([Issue("records", "responses must be all one quantity")])
    quantity = qs.pop()
    kind = {v: k for k, v in UFF_FRF_NUMERATOR.items()}[quantity]
    dt, n = forces[0].dt, len(forces[0].data)
    if any(r.dt != dt or len(r.data) != n for r in records):
        raise DataError([Issue("records", "all records must share dt and length")])
    refs = list(dict.fromkeys(r.channel for r in forces))
    rsps = list(dict.fromkeys(r.channel for r in responses))
    freq = np.asarray(np.fft.rfftfreq(n, dt), float)
    H = np.zeros((len(rsps), len(refs), len(freq)), complex)
    coh = np.zeros(H.shape)
    for j, ref in enumerate(refs):
        fr = {r.average: r.data for r in forces if r.channel == ref}
        avgs = sorted(fr)
        x = np.concatenate([fr[a] for a in avgs])
        kw: dict[str, Any] = {
            "fs": 1 / dt,
            "window": "boxcar",
            "nperseg": n,
            "noverlap": 0,
            "detrend": False,
        }
        _, pxx = sig.welch(x, **kw)
        for i, rsp in enumerate(rsps):
            yr = {r.average: r.data for r in responses if r.channel == rsp and r.reference == ref}
            if sorted(yr) != avgs:
                raise DataError(
                    [
                        Issue(
                            "records",
                            f"response {_channel_text(rsp)} lacks averages of reference "
                            f"{_channel_text(ref)}",
                        )
                    ]
                )
            y = np.concatenate([yr[a] for a in avgs])
            _, pxy = sig.csd(x, y, **kw)
            _, pyy = sig.welch(y, **kw)
            with np.errstate(divide="ignore", invalid="ignore"):
                H[i, j] = np.where(pxx > 0, pxy / pxx, 0.0)
                coh[i, j] = np.where(pxx * pyy > 0, np.abs(pxy) ** 2 / (pxx * pyy), 0.0)
    return FrfSet(freq, H, tuple(refs), tuple(rsps), kind, coh)


# ------------------------------------------------------------------------ uploaded files

FileFormat = Literal["uff", "csv"]


def read_measurement(
    content: bytes, max_errors: int = MAX_LISTED_ERRORS
) -> tuple[FileFormat, FrfSet | None, list[TimeRecord]]:
    """:func:`read_measurement_file` of a file's content (bytes)."""
    import tempfile

    with tempfile.NamedTemporaryFile(suffix=".dat") as tmp:
        tmp.write(content)
        tmp.flush()
        return read_measurement_file(tmp.name, max_errors)


def read_measurement_file(
    path: str | Path, max_errors: int = MAX_LISTED_ERRORS
) -> tuple[FileFormat, FrfSet | None, list[TimeRecord]]:
    """One measured-data file as uploaded, read from disk: a universal file (its first
    non-blank line is ``-1``) or CSV (``frequency_hz`` FRFs or ``time_s`` records), read in
    pieces (memory: the numbers, not the text). Returns the format, the FRFs (or None) and
    the time records; DataError names the dataset or line (at most ``max_errors`` bad
    lines listed, the rest counted)."""
    with open(path, "rb") as f:
        head = f.read(1 << 16).lstrip()[:8].decode("latin-1")
        if head.startswith("-1"):
            f.close()
            frfs, records = read_uff(path)
            return "uff", frfs, records
        f.seek(0)
        table = read_csv_table(f, max_errors, _CSV_FIRST_COLUMNS)
    if table.header[0].startswith("frequency_hz"):
        return "csv", read_frf_csv(table), []
    return "csv", None, read_time_csv(table)


def merge_frfs(sets: Sequence[FrfSet]) -> FrfSet:
    """FRFs of several files as one set: the same kind and frequency axis, each
    response × reference pair once, every pair of the union present (LSCF fits a full
    matrix). DataError names the file (``files[k]``, 0-based) and the rule."""
    if len(sets) == 1:
        return sets[0]
    f0, kind = sets[0].frequency_hz, sets[0].kind
    issues: list[Issue] = []
    for k, s in enumerate(sets[1:], start=1):
        if s.kind != kind:
            issues.append(Issue(f"files[{k}]", f"{s.kind} FRFs, files[0] has {kind}"))
        if len(s.frequency_hz) != len(f0) or not np.allclose(s.frequency_hz, f0, rtol=1e-9):
            issues.append(Issue(f"files[{k}]", "frequency axis differs from files[0]'s"))
    if issues:
        raise DataError(issues)
    rsps = list(dict.fromkeys(c for s in sets for c in s.responses))
    refs = list(dict.fromkeys(c for s in sets for c in s.references))
    H = np.full((len(rsps), len(refs), len(f0)), np.nan, complex)
    with_coh = all(s.coherence is not None for s in sets)
    coh = np.zeros(H.shape) if with_coh else None
    for k, s in enumerate(sets):
        for i, rsp in enumerate(s.responses):
            for j, ref in enumerate(s.references):
                a, b = rsps.index(rsp), refs.index(ref)
                if not np.isnan(H[a, b, 0]):
                    issues.append(Issue(f"files[{k}]", f"second FRF {rsp}/{ref}"))
                H[a, b] = s.H[i, j]
                if coh is not None and s.coherence is not None:
                    coh[a, b] = s.coherence[i, j]
    missing = [
        f"{rsps[a]}/{refs[b]}" for a, b in zip(*np.nonzero(np.isnan(H[:, :, 0])), strict=True)
    ]
    if missing:
        issues.append(
            Issue(
                "files",
                f"FRFs missing for a full matrix: {', '.join(missing[:5])}"
                + (f" and {len(missing) - 5} more" if len(missing) > 5 else ""),
            )
        )
    if issues:
        raise DataError(issues)
    return FrfSet(f0, H, tuple(refs), tuple(rsps), kind, coh)
