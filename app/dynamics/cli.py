"""Command line: ``python -m app.dynamics modal|response|static (FILE.json | --preset NAME) ...``.

Prints one JSON document on stdout (serialised by orjson, as the service does; ``modal
--no-shapes`` leaves out the per-DOF arrays). Bad input: one line on stderr naming the field
and the rule, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

import orjson

from .model import Machine, ModelError
from .presets import preset_dict, preset_names


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"{self.prog}: {message}\n")
        raise SystemExit(2)


def _assignment(text: str) -> tuple[str, float]:
    label, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LABEL=VALUE, e.g. frame.x=0.001")
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: value must be a number") from None
    if not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"{text!r}: value must be a finite number")
    return label.strip(), number


def _parser() -> _Parser:
    parser = _Parser(prog="python -m app.dynamics", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def source(p: argparse.ArgumentParser) -> None:
        group = p.add_mutually_exclusive_group(required=True)
        group.add_argument("file", nargs="?", help="machine definition JSON file")
        group.add_argument("--preset", choices=preset_names(), help="a bundled machine")

    modal = sub.add_parser("modal", help="natural frequencies, mode shapes, damped modes")
    source(modal)
    modal.add_argument("--method", choices=["exact", "paper"], default="exact")
    modal.add_argument("--modes", type=int, default=None, help="only the lowest K modes")
    modal.add_argument(
        "--no-shapes",
        action="store_true",
        help="leave out the per-DOF arrays (shape, energy_by_dof, shape_real, shape_imag)",
    )

    resp = sub.add_parser("response", help="free damped response q(t), v(t)")
    source(resp)
    resp.add_argument(
        "--initial",
        type=_assignment,
        action="append",
        default=[],
        metavar="LABEL=VALUE",
        help="q(0), m or rad, e.g. frame.x=0.001",
    )
    resp.add_argument(
        "--initial-velocity",
        type=_assignment,
        action="append",
        default=[],
        metavar="LABEL=VALUE",
        help="q'(0), m/s or rad/s, e.g. spindle.rz=10",
    )
    resp.add_argument("--t-end", type=float, required=True, help="end time, s")
    resp.add_argument("--samples", type=int, required=True, help="number of uniform samples")

    static = sub.add_parser("static", help="static deflection under gravity")
    source(static)
    static.add_argument(
        "--gravity",
        type=float,
        nargs=3,
        default=None,
        metavar=("GX", "GY", "GZ"),
        help="gravity in reference axes, m/s² (default 0 0 -9.80665)",
    )
    return parser


def _load(args: argparse.Namespace) -> Machine:
    if args.preset:
        return Machine.from_dict(preset_dict(args.preset))
    try:
        with open(args.file, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as err:
        raise ModelError.single("file", f"cannot read {args.file!r}: {err.strerror}") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ModelError.single("file", f"not valid JSON: {err}") from None
    return Machine.from_dict(data)


def _pairs(pairs: list[tuple[str, float]], option: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for label, value in pairs:
        if label in out:
            raise ModelError.single(f"{option} {label}", "given more than once")
        out[label] = value
    return out


def run(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Parse arguments, run the analysis and return the JSON document (ModelError if bad)."""
    from .modal import modal_analysis
    from .response import free_response
    from .static import STANDARD_GRAVITY, static_deflection

    args = _parser().parse_args(argv)
    machine = _load(args)
    if args.command == "modal":
        document = modal_analysis(machine, method=args.method, modes=args.modes).to_dict()
        if args.no_shapes:
            _drop_shapes(document)
        return document
    if args.command == "static":
        return static_deflection(machine, args.gravity or STANDARD_GRAVITY).to_dict()
    return free_response(
        machine,
        _pairs(args.initial, "--initial"),
        _pairs(args.initial_velocity, "--initial-velocity"),
        t_end=args.t_end,
        samples=args.samples,
    ).to_dict()


#: Per-DOF entries of the modal document, n numbers each; --no-shapes drops them.
SHAPE_KEYS = ("shape", "energy_by_dof", "shape_real", "shape_imag")


def _drop_shapes(document: dict[str, Any]) -> None:
    for mode in (*document["modes"], *document["damped_modes"]):
        for key in SHAPE_KEYS:
            mode.pop(key, None)


def _dumps(document: dict[str, Any]) -> bytes:
    """JSON bytes; a non-finite number is an error, never a silent null (orjson writes
    NaN and ±inf as null)."""
    out = orjson.dumps(document)
    if b"null" in out:
        # rare: only when a document holds a null; check it holds no non-finite float
        json.dumps(document, allow_nan=False)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    try:
        document = run(argv)
    except ModelError as err:
        sys.stderr.write(f"error: {err}\n")
        return 2
    try:
        out = _dumps(document)
    except ValueError as err:  # a defect of the core, not of the input
        sys.stderr.write(f"internal error: the result is not valid JSON ({err})\n")
        return 1
    sys.stdout.buffer.write(out + b"\n")
    sys.stdout.flush()
    return 0
