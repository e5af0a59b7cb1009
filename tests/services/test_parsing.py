"""An uploaded file as the worker process reads it: a spooled file's path in, its FRFs or
records, or the issues naming the file and its line, out."""

import numpy as np

from app.dynamics import load_preset
from app.dynamics.measurement import FD3_REFERENCES
from app.dynamics.simulate import ImpactSettings, impact_test_frfs
from app.dynamics.uff_io import frf_csv
from app.services.parsing import ParsedFile, parse_upload


def test_parse_upload_reads_the_path(tmp_path):
    frfs = impact_test_frfs(
        load_preset("fd3"), FD3_REFERENCES[:1], ImpactSettings(fs=64, duration_s=4, averages=1)
    )
    path = tmp_path / "0.dat"
    path.write_text(frf_csv(frfs))
    got = parse_upload(path, "impact.csv")
    assert isinstance(got, ParsedFile)
    assert (got.filename, got.file_format, got.kind) == ("impact.csv", "csv", "frf")
    assert got.frfs is not None and np.array_equal(got.frfs.H, frfs.H)


def test_parse_upload_names_the_file_and_caps_the_errors(tmp_path):
    path = tmp_path / "0.dat"
    path.write_text("time_s,acc(1+X)\n" + "".join(f"{k},bad\n" for k in range(10)))
    got = parse_upload(path, "run.csv", max_errors=4)
    assert isinstance(got, list)
    assert [str(i) for i in got] == [
        "run.csv: line 2: column 2: 'bad' is not a finite number",
        "run.csv: line 3: column 2: 'bad' is not a finite number",
        "run.csv: line 4: column 2: 'bad' is not a finite number",
        "run.csv: line 5: column 2: 'bad' is not a finite number",
        "run.csv: … and 6 more lines with errors",
    ]
    path.write_text("time_s,acc(1+X)\n0,1\n0.5,2\n1.0,3\n")
    got = parse_upload(path, "run.csv")
    assert isinstance(got, ParsedFile) and got.kind == "running"
