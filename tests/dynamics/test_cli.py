"""The command line: one JSON document on stdout; bad input → one line on stderr, exit 2."""

import json
import subprocess
import sys

import pytest

from app.dynamics import preset_dict
from app.dynamics.cli import main


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.dynamics", *args], capture_output=True, text=True, timeout=120
    )


def _run_in_process(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """Exit status, stdout and stderr of ``main`` called as ``python -m app.dynamics`` calls
    it, without a new interpreter (the tests above run that one)."""
    try:
        status = main(list(args))
    except SystemExit as stop:  # argparse exits on bad arguments
        status = stop.code if isinstance(stop.code, int) else 1
    out = capsys.readouterr()
    return status, out.out, out.err


def test_modal_preset():
    out = _run("modal", "--preset", "fd3")
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["method"] == "exact" and doc["rigid_body_modes"] == 2 and len(doc["modes"]) == 18


def test_modal_file_paper_method_lowest_modes(tmp_path):
    f = tmp_path / "m.json"
    f.write_text(json.dumps(preset_dict("fd3")))
    doc = json.loads(_run("modal", str(f), "--method", "paper", "--modes", "5").stdout)
    assert doc["method"] == "paper" and len(doc["modes"]) == 5 and len(doc["damped_modes"]) == 3


def test_modal_no_shapes_drops_the_per_dof_arrays_only():
    full = json.loads(_run("modal", "--preset", "fd3").stdout)
    out = _run("modal", "--preset", "fd3", "--no-shapes")
    assert out.returncode == 0, out.stderr
    lean = json.loads(out.stdout)
    for kind in ("modes", "damped_modes"):
        assert len(lean[kind]) == len(full[kind])
        for a, b in zip(lean[kind], full[kind], strict=True):
            assert not set(a) & {"shape", "energy_by_dof", "shape_real", "shape_imag"}
            assert a == {k: v for k, v in b.items() if k in a}  # the rest unchanged
    assert len(out.stdout) < len(_run("modal", "--preset", "fd3").stdout) / 3


def test_non_finite_numbers_are_refused_not_written_as_null():
    from app.dynamics.cli import _dumps

    assert _dumps({"a": [1.0, None]}) == b'{"a":[1.0,null]}'
    with pytest.raises(ValueError):
        _dumps({"a": float("nan")})


def test_response():
    out = _run(
        "response", "--preset", "fd3", "--initial", "frame.x=0.001",
        "--initial-velocity", "spindle.rz=10", "--t-end", "2", "--samples", "2001",
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert len(doc["t"]) == 2001 and doc["q"]["spindle.rz"][-1] == pytest.approx(20.0)


RESP = ["response", "--preset", "fd3", "--t-end", "1", "--samples", "3"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["modal", "--preset", "fd3", "--modes", "0"], "modes: must be between 1 and 18"),
        (["modal", "/no/such/file.json"], "file: cannot read"),
        (["modal", "--preset", "nope"], "invalid choice"),
        (["modal"], "one of the arguments"),
        (["response", "--preset", "fd3", "--t-end", "1"], "--samples"),
        (["response", "--preset", "fd3", "--t-end", "-1", "--samples", "3"], "t_end: must be > 0"),
        ([*RESP, "--initial", "frame.w=1"], "initial[frame.w]: unknown DOF label"),
        ([*RESP, "--initial", "frame.x"], "expected LABEL=VALUE"),
        ([*RESP, "--initial", "frame.x=nan"], "finite"),
        ([*RESP, "--initial", "frame.x=1", "--initial", "frame.x=2"], "given more than once"),
    ],
)  # fmt: skip
def test_bad_input_one_line_exit_2(capsys, args, message):
    status, stdout, stderr = _run_in_process(capsys, *args)
    assert status == 2
    assert stdout == ""
    assert len(stderr.strip().splitlines()) == 1
    assert message in stderr


def test_bad_file_contents(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    out = _run("modal", str(bad))
    assert out.returncode == 2 and "file: not valid JSON" in out.stderr
    invalid = tmp_path / "invalid.json"
    d = preset_dict("fd3")
    d["bodies"][1]["mass"] = 0
    invalid.write_text(json.dumps(d))
    out = _run("modal", str(invalid))
    assert out.returncode == 2 and out.stderr.strip() == "error: bodies[1].mass: must be > 0"


def test_core_imports_without_web_stack():
    # pydantic is allowed: the machine format is defined once, as pydantic models in the core
    code = (
        "import sys, app.dynamics, app.dynamics.cli;"
        "bad = [m for m in ('fastapi', 'sqlalchemy', 'starlette') if m in sys.modules];"
        "assert not bad, bad"
    )
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0
