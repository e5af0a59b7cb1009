"""The CLI's output cost (run: `.venv/bin/python bench/bench_cli.py`).

The lowest 20 modes of a 1000-body chain (6000 DOF): size of the modal document with and
without ``--no-shapes``, and the time to serialise it with the standard json module (the
baseline, what the CLI used before) and with orjson (what it uses now), medians of repeats
in one run.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import modal_analysis
from app.dynamics.cli import _drop_shapes, _dumps
from app.dynamics.examples import chain
from bench.timing import median_time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    document = modal_analysis(chain(1000), modes=20).to_dict()
    t_json = median_time(lambda: json.dumps(document, allow_nan=False), args.repeats)
    t_orjson = median_time(lambda: _dumps(document), args.repeats)
    full = len(_dumps(document))
    _drop_shapes(document)
    lean = len(_dumps(document))
    print("CLI modal document, chain of 1000 bodies, lowest 20 modes")
    print(f"  size: {full / 1e6:.1f} MB, with --no-shapes {lean / 1e3:.1f} kB")
    print(f"  json.dumps {t_json * 1e3:.0f} ms, orjson {t_orjson * 1e3:.0f} ms "
          f"({t_json / t_orjson:.1f}x faster)")  # fmt: skip


if __name__ == "__main__":
    main()
