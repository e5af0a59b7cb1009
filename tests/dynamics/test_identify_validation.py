"""A seeded small version of the identification validation study
(bench/validation/identify_coverage.py): a few cases of each scenario, generated from the
FD-3 model with a known condition and noise at the stated errors, and no factor reported
identifiable may be confidently wrong (its truth beyond its 99.9 % interval), and σ is
stated only in a regular fit (every factor the data move identifiable)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from app.dynamics import load_preset
from app.dynamics.identify import Measured, _Problem, default_groups, regular_fit
from bench.validation.identify_coverage import (
    DAMPING_ERROR,
    FREQUENCY_ERROR,
    GROUPS,
    SCENARIOS,
    WRONG_Z,
    Outcome,
    _case,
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


def test_a_sigma_needs_every_factor_the_data_move_to_be_identifiable():
    """regular_fit: a factor no measured mode moves does not count; one at a bound, or not
    identifiable (a second basin, a change of pairing, a bound in its interval), does."""
    assert regular_fit(["identifiable", "identifiable", "not determined"])
    assert not regular_fit(["identifiable", "not identifiable"])
    assert not regular_fit(["identifiable", "at bound", "not determined"])


def test_a_regular_fit_states_sigma():
    """Damping-data seed 1: every factor identifiable, each with σ (yes)."""
    outcomes = run_case(("damping", 1))
    assert all(o.status == "identifiable" and o.std is not None for o in outcomes)


def test_no_sigma_beside_a_factor_the_data_leave_open():
    """Rotor seed 29 (no): the best fit puts the spindle bearings at 5.6 % (truth 100 %,
    interval 2 %–500 %, spanning a change of pairing); the isolators' stiffness is
    identifiable (1.014, interval 0.999–1.029, truth 1.000) but the local σ there, 0.0043,
    is conditional on where the spindle bearings landed: over noise draws of this
    condition the isolator estimates scatter with s.d. 0.0057. The interval stays, σ goes."""
    outcomes = {o.factor: o for o in run_case(("rotor", 29))}
    iso = outcomes["isolator.stiffness"]
    assert iso.status == "identifiable" and iso.interval[0] <= iso.truth <= iso.interval[1]
    assert outcomes["spindle-bearing.stiffness"].status == "not identifiable"
    assert all(o.std is None for o in outcomes.values())


class _Draws:
    """A generator whose standard normal draws are all ``value`` (the others its own)."""

    def __init__(self, seed: Any, value: float) -> None:
        self._rng = np.random.Generator(np.random.PCG64(seed))
        self.value = value

    def __getattr__(self, name: str) -> Any:
        return getattr(self._rng, name)

    def standard_normal(self, size: int) -> Any:
        return np.full(size, self.value)


def test_the_studys_noise_is_the_identifications_residual_model(monkeypatch):
    """Every noise draw set to −3: at the true factors the identification's residuals
    (its own scaled misfits) are +3 on every damping ratio (it fits ln ζ with σ =
    damping_error; the study drew ζ (1 + 0.1 n), 3.57 here, until it drew ln ζ) and +3 to
    O(frequency_error) on every frequency (σ relative to the measured value: 3.05)."""
    monkeypatch.setattr(np.random, "default_rng", lambda seed: _Draws(seed, -3.0))
    truth, data = _case("damping", 2)
    fd3 = load_preset("fd3")
    x = np.log([truth[g][w] for w in ("stiffness", "damping") for g in GROUPS])
    prob = _Problem(fd3, default_groups(fd3), Measured.from_dict(data, fd3), True)
    n = len(data["frequencies_hz"])
    r = prob.state(x).r
    assert prob.measured.damping_error == DAMPING_ERROR
    assert r[n:] == pytest.approx(np.full(n, 3.0), abs=1e-9)
    assert r[:n] == pytest.approx(np.full(n, 3.0), rel=4 * FREQUENCY_ERROR)
