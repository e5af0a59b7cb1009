"""A seeded small version of the identification validation study
(bench/validation/identify_coverage.py): a few cases of each scenario, generated from the
FD-3 model with a known condition and noise at the stated errors, and no factor reported
identifiable may be confidently wrong (its truth beyond its 99.9 % interval)."""

from __future__ import annotations

import math

import pytest

from bench.validation.identify_coverage import (
    SCENARIOS,
    WRONG_Z,
    Outcome,
    confidently_wrong,
    run_case,
    z_score,
)


def test_z_score_reads_the_interval_on_the_truths_side():
    """The σ of ln θ from the 95 % interval's half on the truth's side: an estimate of 1.0
    with 0.9–1.2 and the truth at 0.8 is |ln 0.8| / (|ln 0.9| / 1.96) σ away."""
    o = Outcome("s", 0, "g.stiffness", 0.8, "identifiable", (0.9, 1.2), None, 1.0, True)
    assert z_score(o) == pytest.approx(math.log(0.8) / math.log(0.9) * 1.96, rel=1e-12)
    assert confidently_wrong([o]) == [o]  # 4.1σ > WRONG_Z
    near = Outcome("s", 0, "g.stiffness", 0.88, "identifiable", (0.9, 1.2), None, 1.0, True)
    assert z_score(near) < WRONG_Z and confidently_wrong([near]) == []
    doubt = Outcome("s", 0, "g.stiffness", 0.5, "not identifiable", (0.9, 1.2), None, 1.0, True)
    assert confidently_wrong([doubt]) == []  # not a confident statement at all


@pytest.mark.parametrize(("scenario", "seed"), [*((s, 0) for s in SCENARIOS), ("partial", 27)])
def test_no_identifiable_factor_is_confidently_wrong(scenario, seed):
    """Seed 0 of each scenario (the study runs 40), and partial-data seed 27, where a
    re-paired fit put the spindle bearings at 6.8 % (interval 6.6–6.9 %, truth 77 %) and
    called that identifiable, until a pairing the χ² test accepts on its own counted as a
    plausible alternative: every factor is either not a confident answer or its interval
    is consistent with the truth."""
    outcomes = run_case((scenario, seed))
    assert outcomes  # a factor per group (and per damping group when fitted)
    assert confidently_wrong(outcomes) == [], [
        (o.factor, o.truth, o.estimate, o.interval) for o in outcomes
    ]
