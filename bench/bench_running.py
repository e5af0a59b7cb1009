"""Running vibration through the service layer, FD-3 at 2870 rpm, 27 channels (9 triaxial
points), 8 s at 2560 Hz: read the CSV, analyse with the speed given and estimated, and a
fleet status refresh. The baseline (this run) is the core's analyse_running alone with the
speed given; the service's shaping of the result is the rest. Median of repeats.
Run: `.venv/bin/python bench/bench_running.py [repeats]`.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.config import Settings
from app.dynamics import load_preset
from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, parse_points, triaxial
from app.dynamics.simulate import running_records
from app.dynamics.uff_io import time_csv
from app.dynamics.vibration import analyse_running
from app.services.running import SPECTRUM_SEGMENT_S, Upload, analyse, read_records
from bench.timing import median_time

STANDARD = "iso10816-1-class-I"


def main(repeats: int = 3) -> None:
    fd3 = load_preset("fd3")
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    recs = running_records(
        fd3, pts, triaxial(pts), 2870.0, fs=2560.0, duration_s=8.0, noise_rms=5e-3, seed=1
    )
    text = time_csv(recs).encode()
    seg = round(SPECTRUM_SEGMENT_S * 2560)
    base = median_time(
        lambda: analyse_running(recs, fd3, pts, speed_rpm=2870.0, nperseg=seg), repeats
    )
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.csv"
        path.write_bytes(text)
        files = [Upload("run.csv", path)]
        read = median_time(lambda: read_records(files, Settings(analysis_workers=0)), repeats)
    given = median_time(lambda: analyse(fd3, pts, recs, 2870.0, STANDARD, None), repeats)
    est = median_time(lambda: analyse(fd3, pts, recs, None, STANDARD, None), repeats)
    print(f"CSV of 27 channels × 8 s at 2560 Hz: {len(text) / 1e6:.1f} MB")
    print(f"core analyse_running, speed given (baseline): {base:.2f} s")
    print(f"read CSV: {read:.2f} s ({read / base:.2f}× baseline)")
    print(f"service analyse, speed given: {given:.2f} s ({given / base:.2f}×)")
    print(f"service analyse, speed estimated: {est:.2f} s ({est / base:.2f}×)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
