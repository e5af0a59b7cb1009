"""Is the stated σ of an identified factor calibrated? Seeded noisy repeats of two
identifiable FD-3 cases (paper §6.4), every estimate as z = (estimate − truth)/stated σ, and
how often ±1σ and ±2σ cover the truth (68.3 % and 95.4 % for a calibrated σ).

Cases: isolators at 70 % and spindle bearings at 80 % from 16 frequencies with the stated
0.5 % noise (two factors a run); one isolator at 60 % told from the other three by six
modes with frame shapes (two factors a run). The study's acceptance, for 150 + 50 runs:
pooled (400 estimates) ±1σ covers 60–76 % and ±2σ 90–99 %; each case alone within ±3.5
binomial s.d. of the expected coverage. tests/dynamics/test_identify.py runs a small seeded version.

Run: `.venv/bin/python bench/validation/sigma_calibration.py [frequency runs] [shape runs]`
(default 150 50; about 200 s on a quiet 2-core machine).
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from app.dynamics import Machine, apply_condition, load_preset, modal_analysis
from app.dynamics.identify import Measured, identify

#: the acceptance's 0.5 % random noise on the measured frequencies
NOISE = 0.005
ISOLATORS = [f"isolator-{i}" for i in range(1, 5)]
TWO = {"isolator": ISOLATORS, "spindle-bearing": ["spindle-bearing-1", "spindle-bearing-2"]}
FRAME = tuple(f"frame.{c}" for c in ("x", "y", "z", "rx", "ry", "rz"))
#: noisy repeats per case: frequencies only is cheap, so it gets three times as many
REPEATS = {"frequencies": 150, "shapes": 50}
#: coverage a calibrated σ gives: P(|z| ≤ 1), P(|z| ≤ 2) of a standard normal
EXPECTED = (0.683, 0.954)


def z_scores(reports: list[dict], truth: dict[str, float]) -> np.ndarray:
    """(estimate − truth)/stated σ of every factor; every run must be identifiable."""
    out = []
    for rep in reports:
        assert rep["identifiable"], [g["verdict"] for g in rep["groups"]]
        out += [(g["stiffness_factor"] - truth[g["group"]]) / g["stiffness_std"]
                for g in rep["groups"]]  # fmt: skip
    return np.asarray(out)


def from_frequencies(fd3: Machine, repeats: int, seed: int = 2026) -> np.ndarray:
    """z of isolators at 70 %, spindle bearings at 80 %, 16 frequencies with 0.5 % noise."""
    truth = {"isolator": 0.7, "spindle-bearing": 0.8}
    cond = {n: {"stiffness": truth[g]} for g, ns in TWO.items() for n in ns}
    r = modal_analysis(apply_condition(fd3, cond))
    f = r.frequencies_hz[~r.rigid]
    rng = np.random.default_rng(seed)
    reports = [
        identify(fd3, Measured(f * (1 + NOISE * rng.standard_normal(f.size))), TWO).to_dict()
        for _ in range(repeats)
    ]
    return z_scores(reports, truth)


def with_shapes(fd3: Machine, repeats: int, seed: int = 7) -> np.ndarray:
    """z of one isolator at 60 % told from the other three by six modes with frame shapes.
    Noise as stated: 0.5 % on frequencies; on shapes isotropic per component with σ² =
    mac_error/(n_s − 1) of the shape's squared norm (which leaves 1 − MAC = mac_error on a
    perfect model)."""
    groups = {"isolator-1": ["isolator-1"], "others": ISOLATORS[1:]}
    truth = {"isolator-1": 0.6, "others": 1.0}
    r = modal_analysis(apply_condition(fd3, {"isolator-1": {"stiffness": 0.6}}))
    f = r.frequencies_hz[~r.rigid][:6]
    idx = [fd3.dof_index(d) for d in FRAME]
    v = r.shapes[:, ~r.rigid][:, :6][idx]
    mac_error = 0.002
    sigma = math.sqrt(mac_error / (len(FRAME) - 1)) * np.linalg.norm(v, axis=0)
    rng = np.random.default_rng(seed)
    reports = []
    for _ in range(repeats):
        fm = f * (1 + NOISE * rng.standard_normal(f.size))
        vm = v + sigma * rng.standard_normal(v.shape)
        reports.append(identify(fd3, Measured(fm, shape_dofs=FRAME, shapes=vm,
                                              mac_error=mac_error), groups).to_dict())  # fmt: skip
    return z_scores(reports, truth)


def coverage(z: np.ndarray) -> tuple[float, float]:
    """Share of |z| ≤ 1 and of |z| ≤ 2."""
    a = np.abs(z)
    return float(np.mean(a <= 1)), float(np.mean(a <= 2))


def binomial_sd(n: int) -> tuple[float, float]:
    """Binomial s.d. of the two coverages of ``n`` estimates of a calibrated σ."""
    return tuple(math.sqrt(p * (1 - p) / n) for p in EXPECTED)  # type: ignore[return-value]


def main(argv: list[str]) -> None:
    runs = [int(a) for a in argv] or [REPEATS["frequencies"], REPEATS["shapes"]]
    fd3 = load_preset("fd3")
    t0 = time.perf_counter()
    cases = {"frequencies": from_frequencies(fd3, runs[0]), "shapes": with_shapes(fd3, runs[1])}
    cases["pooled"] = np.concatenate(list(cases.values()))
    print(f"{runs[0]} + {runs[1]} runs in {time.perf_counter() - t0:.0f} s")
    print("| case | estimates | ±1σ covers | ±2σ covers | s.d. (binomial) | within ±3.5 s.d. |")
    print("|---|---:|---:|---:|---:|---|")
    for name, z in cases.items():
        one, two = coverage(z)
        sd1, sd2 = binomial_sd(z.size)
        ok = abs(one - EXPECTED[0]) <= 3.5 * sd1 and abs(two - EXPECTED[1]) <= 3.5 * sd2
        print(f"| {name} | {z.size} | {one:.1%} | {two:.1%} | {sd1:.1%} / {sd2:.1%} | "
              f"{'yes' if ok else 'NO'} |")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
