"""Validation of the modal estimate on the independent generator (tests/fd3_impact.py):
FD-3 as in the preset, 27 responses × 2 references (5+X, 11+Y), lines 0.5–150 Hz at
0.0625 Hz, relative noise 1 %, 2 % and 5 % with coherence dips at the anti-resonances,
``seeds`` noise draws per level. Per level and model mode: how often it is found, the
median |frequency error| and |damping error|, and how often the error lies within 2 of the
stated σ (the coverage: ~95 % if σ is right). A true mode is found as a mode (paired with
the model's) or as a not-matched pole (a stable pole whose shape pairs with no model
mode). Truth: the generator's own eigenvalues, each estimate matched to them by its damped
root (:func:`truth_pairs`).
Run: `.venv/bin/python bench/validation/ema_noise.py [seeds=4]`.
"""

from __future__ import annotations

import re
import sys
from collections import Counter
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


def estimates(res: EmaResult) -> np.ndarray:
    """Every pole the estimate reports, its modes then its not-matched poles, as rows
    (frequency Hz, damping ratio, σ_f, σ_ζ relative, 1 for a mode and 0 for a
    not-matched pole)."""
    modes = np.column_stack(
        [res.frequencies_hz, res.damping_ratios, res.frequency_error, res.damping_error]
    )
    loose = [
        (q.frequency_hz, q.damping_ratio, q.frequency_error, q.damping_error)
        for q in res.not_matched
    ]
    rows = np.vstack([modes, np.array(loose).reshape(-1, 4)])
    return np.column_stack([rows, np.r_[np.ones(len(modes)), np.zeros(len(loose))]])


def truth_pairs(test: fd3_impact.Test, est: np.ndarray) -> list[tuple[int, int]]:
    """(estimate row of :func:`estimates`, true mode) pairs by the damped roots, not by
    the estimate's own pairing with the model: an assignment on |ln f/f_true|/GOAL_F +
    |ln ζ/ζ_true|/GOAL_Z, a mode kept within 5 % in frequency (a pole further from every
    true mode found nothing). The modes are assigned first, then the not-matched poles to
    the true modes no mode took, within 1 % (the estimate's ``close_tol``: it says a
    not-matched pole lies beside a model mode only that near; one further off, e.g. at
    86.3 Hz, is no claim about the 82.68 Hz mode)."""
    out: list[tuple[int, int]] = []
    for kind, window in ((1, 0.05), (0, 0.01)):
        rows = np.flatnonzero(est[:, 4] == kind)
        free = np.setdiff1d(np.arange(len(test.truth_hz)), [c for _, c in out])
        if not len(rows) or not len(free):
            continue
        df = np.abs(np.log(est[rows, 0, None] / test.truth_hz[None, free]))
        dz = np.abs(np.log(est[rows, 1, None] / test.truth_zeta[None, free]))
        cost = np.where(df < window, df / GOAL_F + dz / GOAL_Z, FAR)
        # a column "nothing" per pole, so that a pole far from every true mode does not
        # push another off the mode it lies on (the assignment must place every row)
        ri, ci = linear_sum_assignment(np.hstack([cost, np.full((len(rows), len(rows)), FAR)]))
        out += [
            (int(rows[r]), int(free[c]))
            for r, c in zip(ri, ci, strict=True)
            if c < len(free) and df[r, c] < window
        ]
    return out


#: The assignment's cost of a pole more than 5 % from a true mode (or of none)
FAR = 1e6


#: The goal's tolerances: relative frequency and damping error of a found mode.
GOAL_F, GOAL_Z = 3e-3, 0.15
#: Peak SNR (:func:`tests.fd3_impact.modal_peak_snr`) from which a mode counts as standing
#: above the noise in the summary.
SNR_MIN = 10.0


def _level(noise: float, seeds: int) -> tuple[list[str], list[int], list[int]]:
    """Table rows of one noise level, [inside 2σ, count] of the modes and of the
    not-matched poles, and [goal met, found as modes,
    found as not-matched poles, named as merged, named beside a not-matched pole, expected]
    over the modes above SNR_MIN, and the warnings' count of merged pairs."""
    rows: dict[int, list[tuple[float, float, float, float, float]]] = {}
    snr = np.zeros(0)
    merged = 0
    warned: Counter[int] = Counter()  # per true mode: draws named as merged
    near: Counter[int] = Counter()  # … and named beside a not-matched pole
    for seed in range(seeds):
        test, res = run(noise, seed)
        snr = fd3_impact.modal_peak_snr(test) if not len(snr) else snr
        merged += sum("came out as one pole" in w for w in res.warnings)
        est = estimates(res)
        pairs = truth_pairs(test, est)
        for k, j in pairs:
            ef = est[k, 0] / test.truth_hz[j] - 1
            ez = est[k, 1] / test.truth_zeta[j] - 1
            rows.setdefault(j, []).append((ef, ez, est[k, 2], est[k, 3], est[k, 4]))
        told, beside = merged_into(res.warnings), beside_pole(res.warnings)
        for j in set(range(len(test.truth_hz))) - {c for _, c in pairs}:
            warned[j] += f"{test.truth_hz[j]:.3f}" in told
            near[j] += f"{test.truth_hz[j]:.3f}" in beside - told
    lines, inside, goal = [], [0, 0, 0, 0], [0, 0, 0, 0, 0, 0]
    for j in range(len(test.truth_hz)):
        got = rows.get(j, [])
        ok, paired = 0, sum(int(g[4]) for g in got)
        if got:
            e = np.array(got)
            within = (np.abs(e[:, 0]) <= 2 * e[:, 2], np.abs(e[:, 1]) <= 2 * e[:, 3])
            for kind, at in ((1, 0), (0, 2)):  # the modes' coverage, the others'
                mine = e[:, 4] == kind
                inside[at] += int(np.sum(within[0][mine]) + np.sum(within[1][mine]))
                inside[at + 1] += 2 * int(np.sum(mine))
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
            goal[1] += paired
            goal[2] += len(got) - paired
            goal[3] += warned[j]
            goal[4] += near[j]
            goal[5] += seeds
        lines.append(
            f"| {100 * noise:.0f} % | {test.truth_hz[j]:.3f} | {test.truth_zeta[j]:.3f} "
            f"| {snr[j]:.0f} | {paired}/{seeds} | {len(got) - paired} | {warned[j]} | {near[j]} "
            f"| {cells} |"
        )
    return lines, inside, [*goal, merged]


def merged_into(warnings: list[str]) -> set[str]:
    """The frequencies (Hz, 3 decimals, as written) of the model modes that the warnings
    say came out as one pole with a neighbour: both of each pair (the estimate pairs the
    pole with the first, but it stands for both, and the truth matching by the damped
    root may give it to either; a true mode that no pole took, named so, was reported as
    part of one pole with a warning)."""
    pair = re.compile(r"\(([\d.]+) and ([\d.]+) Hz, [^)]*\) came out as one pole")
    return {g for w in warnings for m in pair.finditer(w) for g in m.groups()}


def beside_pole(warnings: list[str]) -> set[str]:
    """The frequencies (Hz, as written) of the model modes that the warnings say were not
    paired, with a not-matched pole beside them (listed, with its MAC)."""
    one = re.compile(r"model mode \d+ \(([\d.]+) Hz\) was not paired: the stable pole at")
    return {m.group(1) for w in warnings for m in one.finditer(w)}


def main(seeds: int = 4) -> None:
    print("| noise | mode (Hz) | ζ | peak SNR | found | not matched | merged, warned "
          "| beside a not-matched pole, warned | median ‖Δf/f‖ | median ‖Δζ/ζ‖ "
          "| within goal | f within 2σ | ζ within 2σ |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    summary = []
    for noise in (0.01, 0.02, 0.05):
        lines, inside, goal = _level(noise, seeds)
        print("\n".join(lines))
        summary.append((noise, inside, goal))
    for noise, (a, n, b, m), (ok, found, loose, told, near, expected, merged) in summary:
        print(
            f"noise {100 * noise:.0f} %: modes with peak SNR ≥ {SNR_MIN:g}: found {found}/"
            f"{expected} as modes and {loose} more as not-matched poles, {told} named as "
            f"merged into a neighbour's pole, {near} named beside a not-matched pole, "
            f"{expected - found - loose - told - near} missed; "
            f"within the goal (f {100 * GOAL_F:.1f} %, ζ {100 * GOAL_Z:.0f} %) "
            f"{ok}/{found + loose}; "
            f"errors within 2 stated σ: the modes' {a}/{n} = {100 * a / max(n, 1):.0f} %, "
            f"the not-matched poles' {b}/{m} = {100 * b / max(m, 1):.0f} %; {merged} "
            "merged-pair warnings"
        )


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 4)
