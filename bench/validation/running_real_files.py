"""Running vibration on real and simulated files: the figures of docs/running.md.

Prints (1) the speed rules on FD-3 records simulated at 2100/2850/3140 rpm (nominal 2850)
and on pyuff's MPSTD file, (2) what the units of a pyuff-written record in g, mm/s and
lbf read as, (3) the MPSTD file's records (1+Z twice) with their ISO band RMS and zone,
(4) the band edge: the fraction of a tone's RMS counted near 10 and 1000 Hz.

    PYTHONPATH=. python bench/validation/running_real_files.py
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pyuff

from app.dynamics import load_preset
from app.dynamics.measurement import FD3_MEASUREMENT_POINTS, parse_points, triaxial
from app.dynamics.simulate import running_records
from app.dynamics.uff_io import TimeRecord, read_measurement, read_uff
from app.dynamics.vibration import analyse_running, band_rms, estimate_speed

DATA = Path(__file__).resolve().parents[2] / "tests" / "data" / "pyuff"
MPSTD = DATA / "MPSTD#Set001_2024_10_08_10_27_07.uff"
FS, T = 2560.0, 8.0


def speeds() -> None:
    fd3 = load_preset("fd3")
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    print("1. speed (FD-3, nominal 2850 rpm, triaxial at 9 points, 8 s, 5 mm/s² noise, seed 3)")
    for rpm in (2100.0, 2850.0, 3140.0):
        recs = running_records(
            fd3, pts, triaxial(pts), rpm, fs=FS, duration_s=T, noise_rms=5e-3, seed=3
        )
        e = estimate_speed(recs, fd3, None)
        got = "unknown" if e.rpm is None else f"{e.rpm:.4f} ± {e.uncertainty_rpm:.2g} rpm"
        print(f"   true {rpm:.0f} rpm: {got}; peak/floor {e.peak_to_floor:.3g}; {e.message or ''}")
        if rpm == 2100.0:  # the previous rule's answer here, 2967.18 rpm, taken as given
            old = analyse_running(recs, fd3, pts, speed_rpm=2967.18).unbalance
            print(f"   at 2967.18 rpm the unbalance ratios were {[round(u.ratio, 4) for u in old]}")
    recs = running_records(fd3, pts, triaxial(pts), 2850.0, fs=FS, duration_s=T, seed=3)
    t = np.arange(len(recs[0].data)) / FS
    tach = TimeRecord(recs[0].channel, "speed", 1 / FS, 2861 + 0.5 * np.sin(math.pi * t))
    a = analyse_running([*recs, tach], fd3, pts)
    print(f"   with a tachometer at 2861 ± 0.5 rpm: {a.speed}")
    _, _, real = read_measurement(MPSTD.read_bytes())
    e = estimate_speed(real, fd3, None)
    print(f"   pyuff MPSTD file: peak/floor {e.peak_to_floor:.3g} → {e.message}")


def units() -> None:
    print("2. units of records written by pyuff (value 1.0 in the file → SI)")
    with tempfile.TemporaryDirectory() as tmp:
        for code, label in ((12, "g"), (11, "mm/s"), (11, "in/s"), (13, "lbf"), (12, "m/s2")):
            path = Path(tmp) / "u.uff"
            path.write_bytes(b"")
            d = pyuff.prepare_58(
                binary=1, func_type=1, rsp_node=1, rsp_dir=3, ref_node=0, ref_dir=0,
                data=np.ones(4), x=np.arange(4) / FS, abscissa_spacing=1,
                abscissa_spec_data_type=17, abscissa_axis_units_lab="s",
                ordinate_spec_data_type=code, ordinate_axis_units_lab=label,
                orddenom_spec_data_type=0, z_axis_spec_data_type=0,
            )  # fmt: skip
            pyuff.UFF(str(path)).write_sets([d], mode="add")
            r = read_uff(path)[1][0]
            print(f"   {label:6} (type {code}) → {r.data[0]:.8g} ({r.quantity}, SI)")


def repeated() -> None:
    fd3 = load_preset("fd3")
    pts = parse_points(list(FD3_MEASUREMENT_POINTS), fd3)
    _, _, recs = read_measurement(MPSTD.read_bytes())
    a = analyse_running(recs, fd3, pts, nperseg=2 * 3200)
    print("3. pyuff MPSTD file: records, ISO 10–1000 Hz velocity RMS, zone")
    for c in a.channels:
        print(f"   {c.label:6} {c.velocity_rms_mm_s:.4f} mm/s  zone {c.zone}")


def band_edges() -> None:
    print("4. band edge: counted RMS of a tone of RMS 1 (8 s record, h = 4/8 = 0.5 Hz)")
    t = np.arange(int(FS * T)) / FS
    for f0 in (8.99, 9.0, 9.25, 9.5, 9.75, 10.0, 10.05, 999.95, 1000.0, 1000.5, 1001.01):
        v = math.sqrt(2) * np.sin(2 * math.pi * f0 * t + 0.3)
        print(f"   {f0:8.2f} Hz: {band_rms(v, FS, 'velocity'):.6f}")


if __name__ == "__main__":
    speeds()
    units()
    repeated()
    band_edges()
