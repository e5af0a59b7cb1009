"""From measurements to a diagnosis, step by step, on FD-3 with the isolators at 70 %:
impact test (7 references × 27 channels, 4 hits, noise 1e-4 of peak) → H1 → UFF58 FRFs
written and read → EMA (sdypy-EMA LSCF/LSFD, automatic pole choice) → identification; and
running records → severity and unbalance. Median of repeats; the EMA is set against the
library's LSCF pole computation alone on the same FRFs (the baseline, this run).
Run: `.venv/bin/python bench/bench_measure.py [repeats]`.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.dynamics import apply_condition, load_preset, modal_analysis
from app.dynamics.ema import EmaSettings, estimate_modes, to_measured
from app.dynamics.identify import identify
from app.dynamics.measurement import (
    FD3_MEASUREMENT_POINTS,
    FD3_REFERENCES,
    parse_points,
    triaxial,
)
from app.dynamics.simulate import ImpactSettings, impact_test, running_records
from app.dynamics.uff_io import frf_datasets, h1, read_uff, write_uff
from app.dynamics.vibration import analyse_running
from bench.timing import median_time

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
SETTINGS = ImpactSettings(fs=640, oversample=8, duration_s=16, averages=4, noise=1e-4, seed=7)


def main(repeats: int = 3) -> None:
    fd3 = load_preset("fd3")
    worn = apply_condition(fd3, WORN)
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    chans = triaxial(pts)
    path = Path(tempfile.mkdtemp()) / "impact.uff"

    records = impact_test(worn, pts, FD3_REFERENCES, chans, SETTINGS)
    frfs = h1(records).up_to(160)
    write_uff(path, frf_datasets(frfs, binary=True))
    read, _ = read_uff(path)
    assert read is not None
    res = estimate_modes(read, fd3, pts)
    report = identify(fd3, to_measured(res, fd3, pts), damping=False).to_dict()

    def lscf_only() -> None:
        from sdypy import EMA

        s = EmaSettings()
        rows = read.H.reshape(-1, len(read.frequency_hz))
        lib = EMA.Model(
            frf=rows,
            freq=read.frequency_hz,
            lower=s.f_min,
            upper=s.f_max,
            pol_order_high=s.max_order,
            frf_form=read.kind,
        )
        lib.get_poles("lscf", show_progress=False)

    run = running_records(worn, pts, chans, 2850.0, noise_rms=5e-3, seed=1)
    steps = {
        "generate impact test": lambda: impact_test(worn, pts, FD3_REFERENCES, chans, SETTINGS),
        "H1 (Welch CSD)": lambda: h1(records),
        "write UFF58 (binary)": lambda: write_uff(path, frf_datasets(frfs, binary=True)),
        "read UFF58": lambda: read_uff(path),
        "LSCF poles only (baseline)": lscf_only,
        "EMA (LSCF + selection + LSFD)": lambda: estimate_modes(read, fd3, pts),
        "identify (frequencies)": lambda: identify(
            fd3, to_measured(res, fd3, pts), damping=False
        ).to_dict(),
        "running: generate": lambda: running_records(worn, pts, chans, 2850.0, noise_rms=5e-3),
        "running: analyse": lambda: analyse_running(run, fd3, pts),
    }
    times = {name: median_time(fn, repeats, warmup=0) for name, fn in steps.items()}
    n_frf = frfs.H.shape[0] * frfs.H.shape[1]
    print(
        f"FD-3, isolators 70 %: {n_frf} FRFs × {len(frfs.frequency_hz)} lines "
        f"(0–160 Hz, Δf {frfs.frequency_hz[1]:.4f} Hz); median of {repeats}"
    )
    for name, t in times.items():
        print(f"  {name:32s} {t:8.3f} s")
    ratio = times["EMA (LSCF + selection + LSFD)"] / times["LSCF poles only (baseline)"]
    print(f"  EMA / LSCF alone: {ratio:.2f}×")
    truth = modal_analysis(worn)
    fn = truth.natural_omega / (2 * np.pi)
    print("estimated modes (worn machine's true natural frequency and damping beside):")
    for k in range(len(res.frequencies_hz)):
        # the true mode nearest in the pole plane (frequency and damping): close modes
        j = int(
            np.argmin(
                np.abs(np.log(fn / res.frequencies_hz[k]))
                + np.abs(truth.damping_ratios - res.damping_ratios[k])
            )
        )
        print(
            f"  {res.frequencies_hz[k]:8.3f} Hz ζ {res.damping_ratios[k]:.4f}   true "
            f"{fn[j]:8.3f} Hz ζ {truth.damping_ratios[j]:.4f}   MAC vs baseline model "
            f"{res.mac_model[k]:.3f}"
        )
    print(
        f"  reconstruction error per FRF: median {np.median(res.reconstruction_error):.3f}, "
        f"max {res.reconstruction_error.max():.3f}"
    )
    for g in report["groups"]:
        print(f"  {g['verdict']}  (factor {g['stiffness_factor']:.4f})")
    print(f"  identifiable: {report['identifiable']}, confounded: {report['confounded']}")
    ra = analyse_running(run, fd3, pts)
    print(
        f"running at {ra.speed_rpm:.2f} rpm (estimated), worst zone {ra.worst_zone}; "
        + ", ".join(
            f"{u.rotor} U {u.unbalance_kg_m * 1e3:.3f} g·m ({u.grade}, ratio {u.ratio:.3f})"
            for u in ra.unbalance
        )
    )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
