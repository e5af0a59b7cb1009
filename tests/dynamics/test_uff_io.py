"""Universal files and CSV: write → read round trips, H1 against a closed-form SDOF FRF,
and bad files named by dataset or line."""

import io
from pathlib import Path

import numpy as np
import pytest
import pyuff

from app.dynamics import Machine, uff_io
from app.dynamics.measurement import Channel, MeasurementPoint
from app.dynamics.simulate import ImpactSettings, impact_test
from app.dynamics.uff_io import (
    DataError,
    FrfSet,
    TimeRecord,
    frf_csv,
    frf_datasets,
    h1,
    read_csv_table,
    read_frf_csv,
    read_measurement,
    read_measurement_file,
    read_time_csv,
    read_uff,
    time_csv,
    time_datasets,
    write_uff,
)

M, K, C = 10.0, 4 * 40000.0, 4 * 25.0  # kg, N/m, N·s/m: the SDOF along x


def sdof() -> Machine:
    """One body on four equal springs placed symmetrically about its centre: a force at the
    centre along x moves only x, so the FRF is the SDOF one, 1/(K − ω²M + iωC)."""
    corners = [(1, 1), (1, -1), (-1, 1), (-1, -1)]
    return Machine.from_dict(
        {
            "name": "sdof",
            "bodies": [
                {
                    "name": "mass",
                    "mass": M,
                    "inertia": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
                    "position": [0, 0, 0],
                }
            ],
            "elements": [
                {
                    "name": f"spring-{i}",
                    "body_a": "mass",
                    "point_a": [0.1 * sx, 0.1 * sy, 0],
                    "body_b": None,
                    "point_b": [0.1 * sx, 0.1 * sy, -0.1],
                    "stiffness": [K / 4] * 3,
                    "damping": [C / 4] * 3,
                }
                for i, (sx, sy) in enumerate(corners)
            ],
        }
    )


@pytest.fixture(scope="module")
def sdof_frf() -> FrfSet:
    pts = [MeasurementPoint(1, "mass", (0.0, 0.0, 0.0))]
    rec = impact_test(
        sdof(),
        pts,
        [Channel(1, 1)],
        [Channel(1, 1), Channel(1, 2), Channel(1, -1)],
        ImpactSettings(fs=1280, duration_s=8, averages=2),
    )
    return h1(rec)


def test_h1_matches_closed_form_sdof(sdof_frf):
    """Noise-free H1 accelerance = −ω²/(K − ω²M + iωC). Tolerance 1e-4 of the peak over
    1–400 Hz: what is left is the pulse's spectrum folded back from above the 20 kHz
    internal rate (measured 6e-6); the anti-aliasing filter acts on force and response
    alike and cancels in H1."""
    f = sdof_frf.frequency_hz
    w = 2 * np.pi * f
    H = -(w**2) / (K - w**2 * M + 1j * w * C)
    band = (f >= 1) & (f <= 400)
    err = np.abs(sdof_frf.H[0, 0, band] - H[band])
    assert err.max() < 1e-4 * np.abs(H).max()
    # y is not excited; −X is the same FRF with the opposite sign
    assert np.abs(sdof_frf.H[1, 0, band]).max() < 1e-12
    assert np.allclose(sdof_frf.H[2, 0], -sdof_frf.H[0, 0], rtol=0, atol=1e-15)
    assert np.allclose(sdof_frf.coherence[0, 0, band], 1.0, atol=1e-9)
    assert sdof_frf.kind == "accelerance"


def test_frf_uff_round_trip(tmp_path, sdof_frf):
    """Binary UFF58 stores doubles: bit-exact. ASCII writes 12 significant digits
    (%20.11e): relative 1e-11 of each FRF's peak."""
    small = sdof_frf.up_to(200.0)
    for binary, tol in ((True, 0.0), (False, 1e-11)):
        path = tmp_path / f"frf{int(binary)}.uff"
        write_uff(path, frf_datasets(small, binary=binary))
        back, records = read_uff(path)
        assert back is not None and records == []
        assert back.references == small.references and back.responses == small.responses
        assert back.kind == "accelerance"
        assert np.array_equal(back.frequency_hz, small.frequency_hz)
        peak = np.abs(small.H).max()
        assert np.abs(back.H - small.H).max() <= tol * peak


def test_time_uff_and_csv_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    recs = [
        TimeRecord(Channel(1, 3), "force", 1 / 1280, rng.standard_normal(64), Channel(1, 3), 1),
        TimeRecord(
            Channel(7, -2), "acceleration", 1 / 1280, rng.standard_normal(64), Channel(1, 3), 1
        ),
        TimeRecord(Channel(7, 1), "velocity", 1 / 1280, rng.standard_normal(64), None, 2),
    ]
    path = tmp_path / "t.uff"
    write_uff(path, time_datasets(recs, binary=True))
    frfs, back = read_uff(path)
    assert frfs is None and len(back) == 3
    for a, b in zip(recs, back, strict=True):
        assert (a.channel, a.quantity, a.reference, a.average) == (
            b.channel,
            b.quantity,
            b.reference,
            b.average,
        )
        assert b.dt == a.dt and np.array_equal(a.data, b.data)
    again = read_time_csv(time_csv(recs))
    for a, b in zip(recs, again, strict=True):
        assert (a.channel, a.quantity, a.reference, a.average) == (
            b.channel,
            b.quantity,
            b.reference,
            b.average,
        )
        assert np.array_equal(a.data, b.data)  # repr() of a float reads back exactly
        assert b.dt == pytest.approx(a.dt, rel=1e-12)


def test_frf_csv_round_trip_exact(sdof_frf):
    small = sdof_frf.up_to(50.0)
    back = read_frf_csv(frf_csv(small))
    assert np.array_equal(back.H, small.H) and np.array_equal(back.frequency_hz, small.frequency_hz)
    assert np.array_equal(back.coherence, small.coherence)
    assert back.responses == small.responses and back.kind == "accelerance"


def test_csv_magnitude_phase():
    text = "frequency_hz,mag(3+Y/1-Z),phase_deg(3+Y/1-Z)\n0,1,0\n1,2,90\n"
    back = read_frf_csv(text)
    assert back.references == (Channel(1, -3),) and back.responses == (Channel(3, 2),)
    assert np.allclose(back.H[0, 0], [1, 2j], atol=1e-15)


def _dataset(func_type, rsp_dir=1, k=0):
    return pyuff.prepare_58(
        func_type=func_type,
        rsp_node=2 + k,
        rsp_dir=rsp_dir,
        ref_node=1,
        ref_dir=3,
        data=np.array([1 + 1j, 2 + 0j, 3 - 1j]),
        x=np.array([0.0, 0.5, 1.0]),
        abscissa_spacing=1,
        abscissa_spec_data_type=18,
        ordinate_spec_data_type=12,
        orddenom_spec_data_type=13,
    )


def test_bad_uff_names_the_dataset(tmp_path):
    path = tmp_path / "bad.uff"
    write_uff(path, [_dataset(4), _dataset(4, k=1), _dataset(2, k=2), _dataset(4, rsp_dir=4, k=3)])
    with pytest.raises(DataError) as err:
        read_uff(path)
    assert [str(i) for i in err.value.issues] == [
        "dataset 3: function type 2 not supported (1, 4 or 6)",
        "dataset 4: response direction 4 not supported (±1, ±2, ±3)",
    ]


def test_not_a_universal_file(tmp_path):
    path = tmp_path / "x.uff"
    path.write_text("hello\nworld\n")
    with pytest.raises(DataError, match="no dataset 58"):
        read_uff(path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("frequency_hz,re(2+X/1+Z),im(2+X/1+Z)\n0,1,2\n1,1\n", "line 3: expected 3 columns, got 2"),
        (
            "# c\nfrequency_hz,re(2+X/1+Z),im(2+X/1+Z)\n0,1,x\n",
            "line 3: column 3: 'x' is not a finite number",
        ),
        (
            "frequency_hz,re(2+X/1+Z)\n0,1\n",
            "line 1: FRF 2+X/1+Z needs re and im, or mag and phase_deg",
        ),
        (
            "frequency_hz,re(2+W/1+Z),im(2+X/1+Z)\n0,1,1\n",
            "line 1: column 2: 're(2+W/1+Z)' is not re|im|mag|phase_deg|coh(…)",
        ),
        ("freq,re(2+X/1+Z),im(2+X/1+Z)\n0,1,1\n", "line 1: first column must be frequency_hz"),
        ("frequency_hz,re(2+X/1+Z),im(2+X/1+Z)\n1,1,1\n0,1,1\n", "line 3: frequency must increase"),
        ("frequency_hz,re(2+X/1+Z),im(2+X/1+Z)\n", "line 2: no data rows"),
    ],
)
def test_bad_frf_csv_names_the_line(text, message):
    with pytest.raises(DataError) as err:
        read_frf_csv(text)
    assert str(err.value.issues[0]) == message


def test_bad_time_csv_names_the_line():
    with pytest.raises(DataError, match=r"line 4: time_s must be evenly spaced"):
        read_time_csv("time_s,acc(1+X)\n0,1\n0.1,2\n0.3,3\n")
    with pytest.raises(DataError, match=r"line 1: column 2: 'accel\(1\+X\)' is not"):
        read_time_csv("time_s,accel(1+X)\n0,1\n0.1,2\n")


def test_h1_needs_force():
    rec = [TimeRecord(Channel(1, 1), "acceleration", 0.01, np.zeros(8), Channel(1, 1))]
    with pytest.raises(DataError, match="no force record"):
        h1(rec)


# ----------------------------------------------------------------- units (written by pyuff)

FS_U = 1024.0


def _pyuff_file(path, datasets) -> None:
    """A universal file written by pyuff itself (not the project's writer)."""
    path.write_bytes(b"")
    pyuff.UFF(str(path)).write_sets(datasets, mode="add")


def _time_set(values, ordinate: int, label: str, binary: int = 0, **extra):
    return pyuff.prepare_58(
        binary=binary,
        func_type=1,
        rsp_node=3,
        rsp_dir=2,
        ref_node=0,
        ref_dir=0,
        data=np.asarray(values, float),
        x=np.arange(len(values)) / FS_U,
        abscissa_spacing=1,
        abscissa_spec_data_type=17,
        abscissa_axis_units_lab="s",
        ordinate_spec_data_type=ordinate,
        ordinate_axis_units_lab=label,
        orddenom_spec_data_type=0,
        z_axis_spec_data_type=0,
        **extra,
    )


@pytest.mark.parametrize(
    ("ordinate", "label", "quantity", "factor"),
    [
        # factors are the definitions: standard gravity (CGPM 1901), the international
        # inch (25.4 mm) and pound-force (0.45359237 kg × g)
        (12, "g", "acceleration", 9.80665),
        (12, "G", "acceleration", 9.80665),
        (12, "m/s^2", "acceleration", 1.0),
        (12, "mm/s²", "acceleration", 1e-3),
        (11, "mm/s", "velocity", 1e-3),
        (11, "in/s", "velocity", 0.0254),
        (8, "um", "displacement", 1e-6),
        (13, "lbf", "force", 0.45359237 * 9.80665),
        (13, "N", "force", 1.0),
        (19, "rpm", "speed", 1.0),
    ],
)
@pytest.mark.parametrize("binary", [0, 1])
def test_uff_units_by_label(tmp_path, ordinate, label, quantity, factor, binary):
    """pyuff-written records in g, mm/s, lbf …: read in SI (1e-6 relative: the values are
    exact in pyuff's single precision, ASCII %13.5e or binary float32; the factor is
    applied in double)."""
    values = np.array([0.5, -1.25, 2.0, 0.125])
    path = tmp_path / "u.uff"
    _pyuff_file(path, [_time_set(values, ordinate, label, binary)])
    _, recs = read_uff(path)
    assert [r.quantity for r in recs] == [quantity]
    assert recs[0].channel == Channel(3, 2)
    assert recs[0].data == pytest.approx(factor * values, rel=1e-6)
    assert recs[0].dt == pytest.approx(1 / FS_U, rel=1e-6)


def test_uff_units_by_dataset_164(tmp_path):
    """No unit label: the file's dataset 164 (mm, mN: factors 1000 and 1000 to SI, divided
    out) with the dimension of the specific data type (length 1 for an acceleration,
    force 1 for a force; the exponent fields, zero in the force record, are not read);
    a 164 applies to the datasets after it."""
    values = np.array([1000.0, -500.0, 250.0])
    units = pyuff.prepare_164(
        units_code=5, units_description="mm (milli newton)", temp_mode=1,
        length=1000.0, force=1000.0, temp=1.0, temp_offset=273.15,
    )  # fmt: skip
    path = tmp_path / "mm.uff"
    before = _time_set(values, 12, "NONE")
    acc = _time_set(values, 12, "NONE", ordinate_len_unit_exp=1)
    force = _time_set(values, 13, "NONE")
    _pyuff_file(path, [before, units, acc, force])
    _, recs = read_uff(path)
    assert recs[0].data == pytest.approx(values, rel=1e-12)  # before the 164: SI
    assert recs[1].data == pytest.approx(values / 1000, rel=1e-12)  # mm/s² → m/s²
    assert recs[2].data == pytest.approx(values / 1000, rel=1e-12)  # mN → N


@pytest.mark.parametrize(
    ("ordinate", "label", "rule"),
    [
        (12, "furlong/fortnight^2", "ordinate unit 'furlong/fortnight^2' is not known"),
        (12, "mm/s", "ordinate unit 'mm/s' is a velocity unit, the record is acceleration"),
        (13, "g", "ordinate unit 'g' is a acceleration unit, the record is force"),
    ],
)
def test_uff_unknown_or_wrong_unit_is_refused(tmp_path, ordinate, label, rule):
    path = tmp_path / "bad.uff"
    _pyuff_file(path, [_time_set([1.0, 2.0, 3.0], 12, "g"), _time_set([1.0, 2.0], ordinate, label)])
    with pytest.raises(DataError) as err:
        read_uff(path)
    assert [(i.path, i.rule[: len(rule)]) for i in err.value.issues] == [("dataset 2", rule)]


def test_project_writer_labels_si_units(tmp_path):
    """The project's own writer states SI labels, read back unchanged."""
    rec = TimeRecord(Channel(2, 1), "acceleration", 1 / 512, np.array([1.0, -2.0, 3.0]))
    path = tmp_path / "si.uff"
    write_uff(path, time_datasets([rec]))
    raw = pyuff.UFF(str(path)).read_sets(0)
    assert raw["ordinate_axis_units_lab"].strip() == "m/s^2"
    assert read_uff(path)[1][0].data == pytest.approx(rec.data, rel=1e-12)


# ------------------------------------------------------------ real files from pyuff's repo

PYUFF_DATA = Path(__file__).parents[1] / "data" / "pyuff"
MPSTD = PYUFF_DATA / "MPSTD#Set001_2024_10_08_10_27_07.uff"


def test_real_mpstd_binary_file():
    """pyuff's MPSTD file (binary UFF58b, an analyser's export): four acceleration records
    in m/s2 at 3200 Hz, 222 400 samples, channel 1+Z twice (Dof1 and Dof4). Values as
    pyuff reads them (label m/s2: factor 1, exactly)."""
    fmt, frfs, recs = read_measurement(MPSTD.read_bytes())
    assert fmt == "uff" and frfs is None
    assert [str(r.channel) for r in recs] == ["1+Z", "2+Z", "3+Z", "1+Z"]
    assert {r.quantity for r in recs} == {"acceleration"}
    assert all(r.dt == pytest.approx(1 / 3200, rel=1e-9) and len(r.data) == 222400 for r in recs)
    raw = pyuff.UFF(str(MPSTD)).read_sets(3)
    assert np.array_equal(recs[3].data, np.asarray(raw["data"], float))


@pytest.mark.parametrize("name", ["Sample_UFF58b_bin.uff", "Sample_UFF58_ascii.uff"])
def test_real_sample_files_binary_and_ascii(name):
    """pyuff's sample pair (one microphone record, binary and ASCII) is read to its
    ordinate: a pressure (specific type 21) at node 0, no vibration record; the refusal
    names the dataset and both rules."""
    with pytest.raises(DataError) as err:
        read_measurement((PYUFF_DATA / name).read_bytes())
    rules = [(i.path, i.rule) for i in err.value.issues]
    assert ("dataset 1", "response node 0 must be a positive integer") in rules
    assert any(p == "dataset 1" and r.startswith("ordinate type 21 is not") for p, r in rules)


def test_real_sample_files_agree():
    """The binary and ASCII samples hold the same record (ASCII's 6 significant digits:
    5e-6 of the record's peak), as pyuff reads them."""
    b = pyuff.UFF(str(PYUFF_DATA / "Sample_UFF58b_bin.uff")).read_sets(0)
    a = pyuff.UFF(str(PYUFF_DATA / "Sample_UFF58_ascii.uff")).read_sets(0)
    peak = float(np.max(np.abs(b["data"])))
    assert np.max(np.abs(np.asarray(a["data"]) - b["data"])) < 5e-6 * peak


# ------------------------------------------------- the CSV reader: one pass, errors capped


def _line_by_line(text: str) -> tuple[int, list[str], list[tuple[int, list[float]]], str]:
    """The former reader (a list per row, every cell through float()): the reference the
    one-pass reader must equal on valid files."""
    import csv
    import math

    header: list[str] | None = None
    header_line, comment, rows = 0, "", []
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        if line.lstrip().startswith("#"):
            comment = comment or line.lstrip("# ").strip()
            continue
        cells = next(csv.reader([line]))
        if header is None:
            header, header_line = [c.strip() for c in cells], n
            continue
        vals = [float(c) for c in cells]
        assert len(vals) == len(header) and all(math.isfinite(v) for v in vals)
        rows.append((n, vals))
    assert header is not None
    return header_line, header, rows, comment


def _same_as_line_by_line(text: str) -> None:
    table = read_csv_table(io.BytesIO(text.encode()))
    hl, header, rows, comment = _line_by_line(text)
    assert (table.header_line, table.header, table.comment) == (hl, header, comment)
    assert table.lines.tolist() == [n for n, _ in rows]
    assert np.array_equal(table.values, np.array([v for _, v in rows]))  # bit for bit


@pytest.mark.parametrize("chunk", [64, 1 << 20])
def test_one_pass_reader_equals_the_line_by_line_one(sdof_frf, monkeypatch, chunk):
    """Written FRFs and time records, and hand-made files with comments, blank lines, CRLF
    line ends, quoted cells, spaces, exponents and no final newline, read to the same
    header, rows, line numbers and floats (bit for bit) as the former reader; in small
    pieces (64 bytes: every line its own piece, pieces refused and read line by line
    between pieces read in one pass) and in the default ones."""
    monkeypatch.setattr(uff_io, "CSV_CHUNK_BYTES", chunk)
    recs = [
        TimeRecord(
            Channel(1, 1), "acceleration", 1 / 256, np.random.default_rng(1).normal(size=300)
        ),
        TimeRecord(Channel(2, -3), "force", 1 / 256, np.random.default_rng(2).normal(size=300)),
    ]
    texts = [
        frf_csv(sdof_frf.up_to(40.0)),
        time_csv(recs),
        "# frf: mobility\n\nfrequency_hz,re(2+X/1+Z),im(2+X/1+Z)\r\n0,1e-3,-2E+2\r\n\r\n"
        '# a note\n1, .5 ,"3"\n2,+4.,1_0',
        "time_s,acc(1+X)\n0,1\n   \n0.5,2\n#\n1.0,3\n",
    ]
    for text in texts:
        _same_as_line_by_line(text)


def _mpstd_records(samples: int | None = None) -> list[TimeRecord]:
    """pyuff's MPSTD records (an analyser's data), the first ``samples`` of each."""
    _, _, recs = read_measurement(MPSTD.read_bytes())
    return [TimeRecord(r.channel, r.quantity, r.dt, r.data[:samples]) for r in recs]


def test_one_pass_reader_equals_the_line_by_line_one_on_a_real_file():
    """pyuff's MPSTD records (4 × 222 400 samples; here the first 30 000) written as CSV
    and read back: the same floats as the former reader, and as the records."""
    recs = _mpstd_records(30_000)
    text = time_csv(recs)
    _same_as_line_by_line(text)
    back = read_time_csv(text)
    assert all(np.array_equal(a.data, b.data) for a, b in zip(recs, back, strict=False))


@pytest.mark.parametrize(
    ("line", "rule"),
    [
        ("0.5,abc", "line 4: column 2: 'abc' is not a finite number"),
        ("0.5,nan", "line 4: column 2: 'nan' is not a finite number"),
        ("0.5,1e999", "line 4: column 2: '1e999' is not a finite number"),
        ("0.5,", "line 4: column 2: '' is not a finite number"),
        ("0.5,1.2.3", "line 4: column 2: '1.2.3' is not a finite number"),
        ("x,1", "line 4: column 1: 'x' is not a finite number"),
        ("0.5", "line 4: expected 2 columns, got 1"),
        ("0.5,1,2", "line 4: expected 2 columns, got 3"),
        ('0.5,"1,2"', "line 4: column 2: '1,2' is not a finite number"),
    ],
)
def test_bad_cell_is_worded_by_line_column_and_rule(line, rule):
    text = f"# records\ntime_s,acc(1+X)\n0,1\n{line}\n1.0,3\n"
    with pytest.raises(DataError) as err:
        read_time_csv(text)
    assert [str(i) for i in err.value.issues] == [rule]


def test_errors_are_capped_and_the_rest_counted():
    """12 395 bad lines among good ones: the first 50 are worded (line and rule), then
    one issue counts the other 12 345."""
    good = "\n".join(f"{k},{k}" for k in range(100))
    bad = "\n".join(f"{k},x{k}" for k in range(12_395))
    text = f"time_s,acc(1+X)\n{good}\n{bad}\n"
    with pytest.raises(DataError) as err:
        read_time_csv(text)
    issues = err.value.issues
    assert len(issues) == 51
    assert str(issues[0]) == "line 102: column 2: 'x0' is not a finite number"
    assert str(issues[49]) == "line 151: column 2: 'x49' is not a finite number"
    assert (issues[50].path, issues[50].rule) == ("", "… and 12 345 more lines with errors")
    with pytest.raises(DataError) as err:
        read_csv_table(io.BytesIO(text.encode()), max_errors=3)
    assert [i.rule for i in err.value.issues][-1] == "… and 12 392 more lines with errors"


def test_read_measurement_file_reads_a_path(tmp_path, sdof_frf):
    path = tmp_path / "frf.csv"
    path.write_text(frf_csv(sdof_frf.up_to(20.0)))
    fmt, frfs, recs = read_measurement_file(path)
    assert fmt == "csv" and recs == [] and frfs is not None
    assert np.array_equal(frfs.H, sdof_frf.up_to(20.0).H)
    path.write_text("freq,x\n1,2\n")
    with pytest.raises(DataError, match="a CSV header must start with frequency_hz"):
        read_measurement_file(path)
    path.write_bytes(b"time_s,acc(1+X)\n0,\xff\n")
    with pytest.raises(DataError, match="line 2: column 2: '\ufffd' is not a finite number"):
        read_measurement_file(path)


@pytest.mark.slow
def test_parse_memory_is_bounded(tmp_path):
    """A ~20 MB CSV of time records (the real MPSTD records, 222 400 rows × 5 columns)
    parses with a peak of traced memory under 3 × its size + 100 MB (the former reader
    held the text, a list per row and a float object per cell: about 12 × the size)."""
    import tracemalloc

    recs = _mpstd_records()
    path = tmp_path / "big.csv"
    path.write_text(time_csv(recs))
    size = path.stat().st_size
    assert size > 15e6
    tracemalloc.start()
    try:
        _, _, back = read_measurement_file(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(back) == 4 and len(back[0].data) == 222_400
    assert peak <= 3 * size + 100e6, (peak, size)
    assert peak <= 2 * size, (peak, size)  # what it takes today: the floats, twice at most
