"""Validation of the modal estimate on the independent generator (tests/fd3_impact.py):
FD-3 as in the preset, 27 responses × 2 references (5+X, 11+Y), lines 0.5–150 Hz at
0.0625 Hz, relative noise 1 %, 2 % and 5 % with coherence dips at the anti-resonances,
``seeds`` noise draws per level. Per level and model mode: how often it is found, the
median |frequency error| and |damping error|, and how often the error lies within 2 of the
stated σ (the coverage: ~95 % if σ is right). Truth: the generator's own eigenvalues.
Run: `.venv/bin/python bench/validation/ema_noise.py [seeds=4]`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from app.dynamics import load_preset
from app.dynamics.ema import EmaSettings, estimate_modes
from app.dynamics.measurement import parse_channel
from app.dynamics.uff_io import FrfSet
from tests import fd3_impact

REFS = ["5+X", "11+Y"]


def run(noise: float, seed: int) -> tuple[fd3_impact.Test, object]:
    data = fd3_impact.preset()
    test = fd3_impact.impact_test(data, fd3_impact.triaxial(data), REFS, noise=noise, seed=seed)
    frfs = FrfSet(
        test.frequency_hz,
        test.H,
        tuple(c for c in map(parse_channel, test.references) if c is not None),
        tuple(c for c in map(parse_channel, test.responses) if c is not None),
        "accelerance",
        test.coherence,
    )
    fd3 = load_preset("fd3")
    return test, estimate_modes(frfs, fd3, fd3.measurement_points, EmaSettings(f_min=0.5))


def main(seeds: int = 4) -> None:
    print("| noise | mode (Hz) | ζ | peak SNR | found | median ‖Δf/f‖ | median ‖Δζ/ζ‖ "
          "| f within 2σ | ζ within 2σ |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    totals: dict[float, list[int]] = {}
    for noise in (0.01, 0.02, 0.05):
        rows: dict[int, list[tuple[float, float, float, float]]] = {}
        snr = None
        for seed in range(seeds):
            test, res = run(noise, seed)
            snr = fd3_impact.modal_peak_snr(test) if snr is None else snr
            for k, j in enumerate(res.model_mode):  # type: ignore[attr-defined]
                ef = res.frequencies_hz[k] / test.truth_hz[j] - 1  # type: ignore[attr-defined]
                ez = res.damping_ratios[k] / test.truth_zeta[j] - 1  # type: ignore[attr-defined]
                rows.setdefault(j, []).append(
                    (ef, ez, res.frequency_error[k], res.damping_error[k])  # type: ignore[attr-defined]
                )
        inside = [0, 0]
        for j in range(len(test.truth_hz)):
            got = rows.get(j, [])
            if got:
                e = np.array(got)
                cf = np.mean(np.abs(e[:, 0]) <= 2 * e[:, 2])
                cz = np.mean(np.abs(e[:, 1]) <= 2 * e[:, 3])
                inside[0] += int(np.sum(np.abs(e[:, 0]) <= 2 * e[:, 2]))
                inside[0] += int(np.sum(np.abs(e[:, 1]) <= 2 * e[:, 3]))
                inside[1] += 2 * len(e)
                mf, mz = np.median(np.abs(e[:, 0])), np.median(np.abs(e[:, 1]))
                cells = f"{100 * mf:.3f} % | {100 * mz:.1f} % | {100 * cf:.0f} % | {100 * cz:.0f} %"
            else:
                cells = "– | – | – | –"
            print(
                f"| {100 * noise:.0f} % | {test.truth_hz[j]:.3f} | {test.truth_zeta[j]:.3f} "
                f"| {snr[j]:.0f} | {len(got)}/{seeds} | {cells} |"
            )
        totals[noise] = inside
    for noise, (a, n) in totals.items():
        print(f"noise {100 * noise:.0f} %: {a}/{n} = {100 * a / max(n, 1):.0f} % of the "
              "frequency and damping errors of found modes within 2 stated σ")  # fmt: skip


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4)
