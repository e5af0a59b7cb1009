"""From measurements to a diagnosis, step by step, on FD-3 with the isolators at 70 %:
impact test (7 references × 27 channels, 4 hits, noise 1e-4 of peak) → H1 → UFF58 FRFs
written and read → EMA (sdypy-EMA LSCF/LSFD, automatic pole choice) → identification; and
running records → severity and unbalance. Median of repeats; the EMA is set against the
library's LSCF pole computation alone on the same FRFs (the baseline, this run).

The upload's service path: a running upload (27 channels × 8 s at 2560 Hz, an 11.5 MB CSV)
sent to ``POST /api/snapshots/{id}/running`` of the app in this process (spooled to disk,
parsed in a worker process, analysed, stored, the status re-judged), against the core's
``analyse_running`` of the same records with the speed given (the baseline, this run); and
the CSV reader alone against the former line-by-line one on that file.
Run: `.venv/bin/python bench/bench_measure.py [repeats] [--upload-only]`.
"""

from __future__ import annotations

import statistics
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
from app.dynamics.uff_io import frf_datasets, h1, read_time_csv, read_uff, time_csv, write_uff
from app.dynamics.vibration import analyse_running
from app.services.running import SPECTRUM_SEGMENT_S
from bench.timing import median_time

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
SETTINGS = ImpactSettings(fs=640, oversample=8, duration_s=16, averages=4, noise=1e-4, seed=7)


def line_by_line(text: str) -> list[list[float]]:
    """The former CSV reader's work (csv.reader and float() per cell, a list per row): the
    baseline of the one-pass reader."""
    import csv

    lines = text.splitlines()
    return [[float(c) for c in next(csv.reader([ln]))] for ln in lines[2:] if ln.strip()]


def running_upload(repeats: int) -> None:
    """The service path of a running upload against the core analysis, median of
    ``repeats`` each, and the ratio."""
    from tests.conftest import make_client

    fd3 = load_preset("fd3")
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    recs = running_records(
        fd3, pts, triaxial(pts), 2870.0, fs=2560.0, duration_s=8.0, noise_rms=5e-3, seed=1
    )
    text = time_csv(recs)
    seg = round(SPECTRUM_SEGMENT_S * 2560)
    with make_client(Path(tempfile.mkdtemp()), analysis_workers=2) as c:
        sid = c.post("/api/machines/1/snapshots", json={"label": "bench"}).json()["id"]

        def upload() -> None:
            files = [("files", ("run.csv", text, "text/csv"))]
            r = c.post(f"/api/snapshots/{sid}/running", files=files, data={"speed_rpm": "2870"})
            assert r.status_code == 201, r.text

        def core() -> None:
            analyse_running(recs, fd3, pts, speed_rpm=2870.0, nperseg=seg)

        # interleaved, so that the machine's load weighs on both alike
        pairs = [(median_time(core, 1, warmup=0), median_time(upload, 1, warmup=0))
                 for _ in range(repeats + 1)][1:]  # fmt: skip
    base = statistics.median(b for b, _ in pairs)
    service = statistics.median(s for _, s in pairs)
    new = median_time(lambda: read_time_csv(text), repeats)
    old = median_time(lambda: line_by_line(text), repeats)
    print(f"running upload, 27 channels × 8 s at 2560 Hz: {len(text) / 1e6:.1f} MB CSV; "
          f"median of {repeats}")  # fmt: skip
    print(f"  core analyse_running, speed given (baseline) {base:8.3f} s")
    print(f"  POST …/running (service path)              {service:8.3f} s")
    print(f"  service / core analysis: {service / base:.2f}× (goal ≤ 1.5×)")
    print(f"  service / core read + analysis: {service / (base + new):.2f}×")
    print(f"  CSV read, one pass {new:.3f} s; line by line (former) {old:.3f} s: "
          f"{old / new:.1f}× faster")  # fmt: skip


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
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(args[0]) if args else 3
    running_upload(max(5, n))
    if "--upload-only" not in sys.argv:
        main(n)
