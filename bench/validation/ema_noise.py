"""Validation of the modal estimate on the independent generator (tests/fd3_impact.py):
FD-3 as in the preset, 27 responses × 2 references (5+X, 11+Y), lines 0.5–150 Hz at
0.0625 Hz, relative noise 1 %, 2 % and 5 % with coherence dips at the anti-resonances,
``seeds`` noise draws per level. Per level and model mode: how often it is found, the
median |frequency error| and |damping error|, and how often the error lies within 2 of the
stated σ (the coverage: ~95 % if σ is right). Truth: the generator's own eigenvalues,
each estimate matched to them by its damped root (:func:`truth_pairs`).
Run: `.venv/bin/python bench/validation/ema_noise.py [seeds=4]`.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.optimize import linear_sum_assignment

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from app.dynamics import load_preset
from app.dynamics.ema import EmaResult, EmaSettings, estimate_modes
from app.dynamics.measurement import parse_channel
from app.dynamics.uff_io import FrfSet
from tests import fd3_impact

REFS = ["5+X", "11+Y"]


def frf_set(test: fd3_impact.Test) -> FrfSet:
    """The generator's test as the project's FRF set (accelerance, with its coherence)."""
    return FrfSet(
        test.frequency_hz,
        test.H,
        tuple(c for c in map(parse_channel, test.references) if c is not None),
        tuple(c for c in map(parse_channel, test.responses) if c is not None),
        "accelerance",
        test.coherence,
    )


def run(noise: float, seed: int) -> tuple[fd3_impact.Test, EmaResult]:
    data = fd3_impact.preset()
    test = fd3_impact.impact_test(data, fd3_impact.triaxial(data), REFS, noise=noise, seed=seed)
    fd3 = load_preset("fd3")
    return test, estimate_modes(frf_set(test), fd3, fd3.measurement_points, EmaSettings(f_min=0.5))


def truth_pairs(test: fd3_impact.Test, res: EmaResult) -> list[tuple[int, int]]:
    """(estimate, true mode) pairs by the damped roots, not by the estimate's own pairing
    with the model: an assignment on |ln f/f_true|/GOAL_F + |ln ζ/ζ_true|/GOAL_Z, kept
    within 5 % in frequency (a pole further from every true mode found nothing)."""
    df = np.abs(np.log(res.frequencies_hz[:, None] / test.truth_hz[None, :]))
    dz = np.abs(np.log(res.damping_ratios[:, None] / test.truth_zeta[None, :]))
    ri, ci = linear_sum_assignment(df / GOAL_F + dz / GOAL_Z)
    return [(int(r), int(c)) for r, c in zip(ri, ci, strict=True) if df[r, c] < 0.05]


#: The goal's tolerances: relative frequency and damping error of a found mode.
GOAL_F, GOAL_Z = 3e-3, 0.15
#: Peak SNR (:func:`tests.fd3_impact.modal_peak_snr`) from which a mode counts as standing
#: above the noise in the summary.
SNR_MIN = 10.0


def _level(noise: float, seeds: int) -> tuple[list[str], list[int], list[int]]:
    """Table rows of one noise level, [inside 2σ, count] and [goal met, found, expected]
    over the modes above SNR_MIN, and the warnings' count of merged pairs."""
    rows: dict[int, list[tuple[float, float, float, float]]] = {}
    snr = np.zeros(0)
    merged = 0
    for seed in range(seeds):
        test, res = run(noise, seed)
        snr = fd3_impact.modal_peak_snr(test) if not len(snr) else snr
        merged += sum("came out as one pole" in w for w in res.warnings)
        for k, j in truth_pairs(test, res):
            ef = res.frequencies_hz[k] / test.truth_hz[j] - 1
            ez = res.damping_ratios[k] / test.truth_zeta[j] - 1
            rows.setdefault(j, []).append((ef, ez, res.frequency_error[k], res.damping_error[k]))
    lines, inside, goal = [], [0, 0], [0, 0, 0]
    for j in range(len(test.truth_hz)):
        got = rows.get(j, [])
        ok = 0
        if got:
            e = np.array(got)
            within = (np.abs(e[:, 0]) <= 2 * e[:, 2], np.abs(e[:, 1]) <= 2 * e[:, 3])
            inside[0] += int(np.sum(within[0]) + np.sum(within[1]))
            inside[1] += 2 * len(e)
            ok = int(np.sum((np.abs(e[:, 0]) <= GOAL_F) & (np.abs(e[:, 1]) <= GOAL_Z)))
            mf, mz = np.median(np.abs(e[:, 0])), np.median(np.abs(e[:, 1]))
            cells = (
                f"{100 * mf:.3f} % | {100 * mz:.1f} % | {ok}/{len(got)} | "
                f"{100 * np.mean(within[0]):.0f} % | {100 * np.mean(within[1]):.0f} %"
            )
        else:
            cells = "– | – | – | – | –"
        if snr[j] >= SNR_MIN:
            goal[0] += ok
            goal[1] += len(got)
            goal[2] += seeds
        lines.append(
            f"| {100 * noise:.0f} % | {test.truth_hz[j]:.3f} | {test.truth_zeta[j]:.3f} "
            f"| {snr[j]:.0f} | {len(got)}/{seeds} | {cells} |"
        )
    return lines, inside, [*goal, merged]


def main(seeds: int = 4) -> None:
    print("| noise | mode (Hz) | ζ | peak SNR | found | median ‖Δf/f‖ | median ‖Δζ/ζ‖ "
          "| within goal | f within 2σ | ζ within 2σ |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    summary = []
    for noise in (0.01, 0.02, 0.05):
        lines, inside, goal = _level(noise, seeds)
        print("\n".join(lines))
        summary.append((noise, inside, goal))
    for noise, (a, n), (ok, found, expected, merged) in summary:
        print(
            f"noise {100 * noise:.0f} %: modes with peak SNR ≥ {SNR_MIN:g}: found {found}/"
            f"{expected}, within the goal (f {100 * GOAL_F:.1f} %, ζ {100 * GOAL_Z:.0f} %) "
            f"{ok}/{found}; {a}/{n} = {100 * a / max(n, 1):.0f} % of the errors of found "
            f"modes within 2 stated σ; {merged} merged-pair warnings"
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4)
