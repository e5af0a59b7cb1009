"""Running vibration, FD-3 at 2870 rpm, 27 channels (9 triaxial points), 8 s at 2560 Hz.

1. The core against its bare kernel (CPU time on one BLAS thread, the two interleaved in
   one run, median of repeats): ``analyse_running`` with the speed given against the same
   numbers batched by hand — one least-squares sine fit for all channels and one Welch
   over the channel axis for each of the two spectra (the Hann velocity PSD and the
   Blackman–Harris band RMS). The core adds the checks, the model's unbalance response
   and the result records.
2. Through the service layer (wall time, median of repeats): read the CSV, analyse with
   the speed given and estimated; the baseline is the core's analyse_running alone.

Run: `.venv/bin/python bench/bench_running.py [repeats]`.
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal as sig

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.config import Settings
from app.dynamics import load_preset
from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, parse_points, triaxial
from app.dynamics.simulate import running_records
from app.dynamics.spin import rotor_speeds
from app.dynamics.uff_io import TimeRecord, time_csv
from app.dynamics.vibration import BAND_SEGMENT_S, BAND_WINDOW, analyse_running
from app.services.running import SPECTRUM_SEGMENT_S, Upload, analyse, read_records
from bench.timing import interleaved_medians, median_time, one_blas_thread

STANDARD = "iso10816-1-class-I"
FS, RPM = 2560.0, 2870.0


def batched_kernel(recs: list[TimeRecord], freqs: list[float], seg: int) -> Any:
    """The analysis's numbers with nothing around them: one lstsq of the sine design
    (constant, cos and sin of every order) for all channels, one Hann Welch (velocity PSD)
    and one Blackman–Harris Welch (band RMS) over the channel axis."""
    X = np.array([r.data for r in recs])
    n = X.shape[1]
    phase = 2 * math.pi * np.outer(np.arange(n) / FS, freqs)
    design = np.column_stack([np.ones(n), np.cos(phase), np.sin(phase)])
    coef = np.linalg.lstsq(design, X.T, rcond=None)[0]
    hann = sig.welch(X, fs=FS, window="hann", nperseg=seg, axis=-1)
    band_seg = min(n, round(BAND_SEGMENT_S * FS))
    band = sig.welch(
        X, fs=FS, window=BAND_WINDOW, nperseg=band_seg, noverlap=3 * band_seg // 4, axis=-1
    )
    return coef, hann, band


def bench_core(fd3: Any, pts: Any, recs: list[TimeRecord], repeats: int) -> None:
    """Section 1: analyse_running against the batched kernel, interleaved."""
    seg = round(SPECTRUM_SEGMENT_S * FS)
    speeds = rotor_speeds(fd3, RPM)
    freqs = [o * speeds[r.body] / 60 for r in fd3.rotors for o in r.orders]
    t = interleaved_medians(
        {
            "core": lambda: analyse_running(recs, fd3, pts, speed_rpm=RPM, nperseg=seg),
            "kernel": lambda: batched_kernel(recs, freqs, seg),
        },
        repeats,
    )
    print("## Running analysis core, 27 channels × 8 s (CPU time, 1 BLAS thread, interleaved)")
    print(f"batched kernel (1 lstsq, 2 Welch):   {t['kernel'] * 1e3:8.2f} ms")
    print(f"analyse_running, speed given:        {t['core'] * 1e3:8.2f} ms")
    print(f"ratio (goal ≤ 1.5×):                 {t['core'] / t['kernel']:8.2f} ×")


def bench_service(fd3: Any, pts: Any, recs: list[TimeRecord], repeats: int) -> None:
    """Section 2: the service layer's read and analyses against the core alone."""
    text = time_csv(recs).encode()
    seg = round(SPECTRUM_SEGMENT_S * FS)
    base = median_time(lambda: analyse_running(recs, fd3, pts, speed_rpm=RPM, nperseg=seg), repeats)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.csv"
        path.write_bytes(text)
        files = [Upload("run.csv", path)]
        read = median_time(lambda: read_records(files, Settings(analysis_workers=0)), repeats)
    given = median_time(lambda: analyse(fd3, pts, recs, RPM, STANDARD, None), repeats)
    est = median_time(lambda: analyse(fd3, pts, recs, None, STANDARD, None), repeats)
    print("## Running vibration through the service layer (wall time)")
    print(f"CSV of 27 channels × 8 s at 2560 Hz: {len(text) / 1e6:.1f} MB")
    print(f"core analyse_running, speed given (baseline): {base:.3f} s")
    print(f"read CSV: {read:.2f} s ({read / base:.2f}× baseline)")
    print(f"service analyse, speed given: {given:.3f} s ({given / base:.2f}×)")
    print(f"service analyse, speed estimated: {est:.3f} s ({est / base:.2f}×)")


def main(repeats: int = 3) -> None:
    one_blas_thread()
    fd3 = load_preset("fd3")
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    recs = running_records(
        fd3, pts, triaxial(pts), RPM, fs=FS, duration_s=8.0, noise_rms=5e-3, seed=1
    )
    bench_core(fd3, pts, recs, max(repeats, 5) * 3)
    bench_service(fd3, pts, recs, repeats)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
