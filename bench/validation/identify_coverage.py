"""Validation study of the identification verdict: is an "identifiable" factor ever
confidently wrong, and do the 95 % intervals of identifiable factors cover the truth?

The "measured" poles come from the FD-3 model with a known condition (app.dynamics:
load_preset('fd3'), apply_condition, modal_analysis), with noise drawn by this study at
the identification's stated errors (0.5 % on frequencies, relative to the true |p|; 10 %
on damping ratios, in ln ζ as the fit models them: :func:`noisy_damping`), in three
scenarios, each over ``--seeds`` seeds:

- partial: the 4–6 lowest modes (frequencies only), each group's stiffness drawn from
  50–100 %;
- damping: all 16 poles (|p| and ζ), one or two groups with their stiffness drawn from
  60–100 % and their damping from 50–150 %;
- rotor: the rotor bearings at 5–30 % stiffness, the poles below 30 Hz (|p| and ζ), the
  band of a hammer test: a soft bearing moves its modes into it, among the frame modes.

Run: ``python bench/validation/identify_coverage.py --seeds 40`` (two worker processes;
``--workers 1``: one).
Prints, per scenario and pooled: factors fitted, identifiable, how many are confidently
wrong (identifiable, the truth beyond their 99.9 % interval), how many identifiable 95 %
intervals exclude the truth, the interval coverage, the ±2σ coverage where σ is given and
the fits the χ² test rejected; then each excluded factor.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

FREQUENCY_ERROR = 0.005  # the identification's stated defaults
DAMPING_ERROR = 0.10
SCENARIOS = ("partial", "damping", "rotor")
GROUPS = ("isolator", "spindle-bearing", "rotor-bearing")
#: the rotor scenario's band: poles below this are "measured"
BAND_HZ = 30.0


@dataclass(frozen=True)
class Outcome:
    """One fitted factor: its scenario, seed, name, truth, status, interval and σ."""

    scenario: str
    seed: int
    factor: str
    truth: float
    status: str
    interval: tuple[float, float]
    std: float | None
    estimate: float
    fit_accepted: bool
    #: the interval's half-width in σ of ln θ: √χ²_p(0.95) for the fit's p factors (the
    #: intervals are simultaneous), 1.96 for a one-factor fit
    interval_z: float = 1.96


def _case(scenario: str, seed: int) -> tuple[dict[str, dict[str, float]], dict[str, Any]]:
    """The true condition ({group: {stiffness, damping}}) and the measured data."""
    import numpy as np

    from app.dynamics import apply_condition, load_preset, modal_analysis
    from app.dynamics.identify import default_groups

    rng = np.random.default_rng([SCENARIOS.index(scenario), seed])
    fd3 = load_preset("fd3")
    truth = {g: {"stiffness": 1.0, "damping": 1.0} for g in GROUPS}
    if scenario == "partial":
        for g in GROUPS:
            truth[g]["stiffness"] = float(rng.uniform(0.5, 1.0))
    elif scenario == "damping":
        for g in rng.choice(GROUPS, size=int(rng.integers(1, 3)), replace=False):
            truth[str(g)] = {
                "stiffness": float(rng.uniform(0.6, 1.0)),
                "damping": float(rng.uniform(0.5, 1.5)),
            }
    else:
        truth["rotor-bearing"]["stiffness"] = float(rng.uniform(0.05, 0.30))
    members = default_groups(fd3)
    condition = {e: dict(truth[g]) for g in GROUPS for e in members[g]}
    r = modal_analysis(apply_condition(fd3, condition))
    f, zeta = r.natural_omega / (2 * np.pi), r.damping_ratios
    if scenario == "partial":
        keep = np.argsort(r.frequencies_hz[~r.rigid])[: int(rng.integers(4, 7))]
        f = r.frequencies_hz[~r.rigid][keep]
        zeta = None
    elif scenario == "rotor":
        keep = np.flatnonzero(f < BAND_HZ)
        f, zeta = f[keep], zeta[keep]
    measured: dict[str, Any] = {
        "frequencies_hz": (f * (1 + FREQUENCY_ERROR * rng.standard_normal(f.size))).tolist()
    }
    if zeta is not None:
        measured["damping_ratios"] = noisy_damping(zeta, rng.standard_normal(zeta.size)).tolist()
    return truth, measured


def noisy_damping(zeta: Any, draw: Any) -> Any:
    """Measured damping ratios as the identification models them: it fits ln ζ with σ =
    damping_error, so ln ζₓ = ln ζ + DAMPING_ERROR · draw (standard normal). A normal
    relative error, ζ (1 + 0.1 n), agrees to first order only: it puts −σ²/2 = −0.005 on
    every ln ζ and a heavier lower tail, which at the damping seed-2 condition doubled the
    damping factors' chance of leaving their simultaneous interval (8.0e-4 against 3.9e-4)."""
    import numpy as np

    return np.asarray(zeta) * np.exp(DAMPING_ERROR * np.asarray(draw))


def run_case(args: tuple[str, int]) -> list[Outcome]:
    """Identify one seeded case; one Outcome per fitted factor."""
    from app.dynamics import load_preset
    from app.dynamics.identify import Measured, identify, joint_threshold

    scenario, seed = args
    truth, data = _case(scenario, seed)
    fd3 = load_preset("fd3")
    report = identify(fd3, Measured.from_dict(data, fd3)).to_dict()
    accepted = bool(report["goodness_of_fit"]["acceptable"])
    n_par = sum(f"{w}_status" in g for g in report["groups"] for w in ("stiffness", "damping"))
    z = math.sqrt(2 * joint_threshold(n_par))
    out = []
    for g in report["groups"]:
        for what in ("stiffness", "damping"):
            if f"{what}_status" not in g:
                continue
            lo, hi = g[f"{what}_interval"]
            out.append(
                Outcome(
                    scenario,
                    seed,
                    f"{g['group']}.{what}",
                    truth[g["group"]][what],
                    g[f"{what}_status"],
                    (lo, hi),
                    g[f"{what}_std"],
                    g[f"{what}_factor"],
                    accepted,
                    z,
                )
            )
    return out


def run(seeds: int, scenarios: Sequence[str] = SCENARIOS, workers: int = 2) -> list[Outcome]:
    """Every scenario × seed, on at most two processes (one BLAS thread each)."""
    jobs = [(s, k) for s in scenarios for k in range(seeds)]
    if workers <= 1:
        return [o for job in jobs for o in run_case(job)]
    with get_context("spawn").Pool(min(workers, 2), initializer=_one_thread) as pool:
        return [o for part in pool.map(run_case, jobs, chunksize=1) for o in part]


def _one_thread() -> None:
    for key in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[key] = "1"


def summary(outcomes: Sequence[Outcome]) -> dict[str, float]:
    """Counts and coverages of the identifiable factors (a fit the χ² test rejects has
    none)."""
    ident = [o for o in outcomes if o.status == "identifiable"]
    wrong = excluded(ident)
    with_std = [o for o in ident if o.std is not None]
    two = [o for o in with_std if abs(o.estimate - o.truth) <= 2 * o.std]  # type: ignore[operator]
    return {
        "factors": len(outcomes),
        "identifiable": len(ident),
        "excluded": len(wrong),
        "confidently_wrong": len(confidently_wrong(ident)),
        "coverage": 1 - len(wrong) / len(ident) if ident else float("nan"),
        "with_std": len(with_std),
        "coverage_2std": len(two) / len(with_std) if with_std else float("nan"),
        "rejected_fits": len({(o.scenario, o.seed) for o in outcomes if not o.fit_accepted}),
    }


#: z beyond which an identifiable factor is confidently wrong: the truth lies outside its
#: 99.9 % interval (a calibrated interval misses that one time in a thousand; its 95 %
#: interval misses one time in twenty, which is what the coverage measures)
WRONG_Z = 3.29


def z_score(o: Outcome) -> float:
    """How far the truth lies from the estimate, in σ of ln θ taken from the 95 % profile
    interval's half on the truth's side (half-width / its z, :attr:`Outcome.interval_z`)."""
    x, t = math.log(o.estimate), math.log(o.truth)
    lo, hi = (math.log(v) for v in o.interval)
    half = (hi - x) if t > x else (x - lo)
    return abs(t - x) / max(half / o.interval_z, 1e-300)


def excluded(outcomes: Sequence[Outcome]) -> list[Outcome]:
    """Identifiable factors whose 95 % interval excludes the truth."""
    return [
        o
        for o in outcomes
        if o.status == "identifiable" and not o.interval[0] <= o.truth <= o.interval[1]
    ]


def confidently_wrong(outcomes: Sequence[Outcome]) -> list[Outcome]:
    """Identifiable factors whose truth lies outside their 99.9 % interval (:data:`WRONG_Z`)."""
    return [o for o in excluded(outcomes) if z_score(o) > WRONG_Z]


def _percent(share: float) -> str:
    """A share as a percentage; "–" for none (no factor to count)."""
    return "–" if math.isnan(share) else f"{100 * share:.1f} %"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    t0 = time.perf_counter()
    outcomes = run(args.seeds, workers=args.workers)
    wall = time.perf_counter() - t0
    print(f"{args.seeds} seeds per scenario, {wall:.0f} s wall on {min(args.workers, 2)} workers")
    print(
        "| scenario | factors | identifiable | confidently wrong (truth beyond 99.9 %) | "
        "95 % interval excludes truth | interval coverage | with σ | ±2σ coverage | "
        "rejected fits |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for name in (*SCENARIOS, "pooled"):
        s = summary([o for o in outcomes if name in (o.scenario, "pooled")])
        print(
            f"| {name} | {s['factors']} | {s['identifiable']} | {s['confidently_wrong']} | "
            f"{s['excluded']} | {100 * s['coverage']:.1f} % | {s['with_std']} | "
            f"{_percent(s['coverage_2std'])} | {s['rejected_fits']} |"
        )
    for o in excluded(outcomes):
        lo, hi = o.interval
        print(
            f"  excluded: {o.scenario} seed {o.seed} {o.factor}: truth {o.truth:.3f}, "
            f"estimate {o.estimate:.3f}, interval {lo:.3f}–{hi:.3f}, z {z_score(o):.2f}"
        )


if __name__ == "__main__":
    main()
