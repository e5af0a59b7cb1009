"""The modal estimate against one direct sdypy-EMA LSCF + LSFD on the same data.

Data: the independent generator (tests/fd3_impact.py): FD-3, 27 responses × 2 references,
0.0625 Hz lines on 0.5–150 Hz, 2 % relative noise. The baseline is what a user of the
library would run: ``Model(frf, freq, lower=0.5, upper=150, pol_order_high=40)``,
``get_poles("lscf")`` and one ``get_constants("lsfd")`` with 16 poles (the model's mode
count) taken from the highest order. The estimate is ``estimate_modes`` with its defaults
(max_order 40: up to 80 poles per band, as pol_order_high=40). One BLAS thread
(:func:`app.blas.limit`), both interleaved, median of the repeats after a warm-up; the
ratio estimate / baseline is printed.
Run: `.venv/bin/python bench/bench_ema.py [repeats=5]`.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.blas import limit
from app.dynamics import load_preset
from app.dynamics.ema import EmaSettings, estimate_modes
from app.dynamics.uff_io import FrfSet
from bench.validation.ema_noise import frf_set
from tests import fd3_impact


def _data() -> FrfSet:
    data = fd3_impact.preset()
    test = fd3_impact.impact_test(
        data, fd3_impact.triaxial(data), ["5+X", "11+Y"], noise=0.02, seed=1
    )
    return frf_set(test)


def _library(frfs: FrfSet) -> None:
    from sdypy import EMA

    rows = frfs.H.reshape(-1, len(frfs.frequency_hz))
    m = EMA.Model(
        frf=rows, freq=frfs.frequency_hz, lower=0.5, upper=150.0, pol_order_high=40,
        frf_form="accelerance",
    )  # fmt: skip
    m.get_poles("lscf", show_progress=False)
    poles = m.all_poles[-1]
    keep = poles[(poles.imag > 0) & (poles.real < 0)][:16]
    EMA.EMA.LSFD(keep, m.frf, m.freq, True, True, 0, len(m.freq), "accelerance")


def main(repeats: int = 5) -> None:
    limit(1)
    frfs = _data()
    fd3 = load_preset("fd3")
    settings = EmaSettings(f_min=0.5, f_max=150.0)
    ours: list[float] = []
    lib: list[float] = []
    _library(frfs)  # imports and first-call costs out of the timings
    estimate_modes(frfs, fd3, fd3.measurement_points, settings)
    for _ in range(repeats):
        t = time.perf_counter()
        _library(frfs)
        lib.append(time.perf_counter() - t)
        t = time.perf_counter()
        estimate_modes(frfs, fd3, fd3.measurement_points, settings)
        ours.append(time.perf_counter() - t)
    a, b = statistics.median(ours), statistics.median(lib)
    print(f"sdypy-EMA LSCF + LSFD (baseline): median {b:.2f} s of {repeats}")
    print(f"estimate_modes:                   median {a:.2f} s of {repeats}")
    print(f"ratio estimate / baseline: {a / b:.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
