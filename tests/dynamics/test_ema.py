"""Experimental modal analysis on synthetic FD-3 impact tests: the modes of the model the
data came from, and the flagship chain (worn isolators → impact test → UFF → EMA →
identification)."""

import json
import re

import numpy as np
import pytest

from app.dynamics import ModelError, apply_condition, modal_analysis
from app.dynamics.ema import (
    EmaSettings,
    auto_bands,
    estimate_modes,
    measured_dict,
    to_measured,
)
from app.dynamics.ema.document import EmaDocument
from app.dynamics.identify import identify
from app.dynamics.measurement import (
    FD3_MEASUREMENT_POINTS,
    FD3_REFERENCES,
    parse_channel,
    parse_points,
    triaxial,
)
from app.dynamics.model import Machine
from app.dynamics.simulate import ImpactSettings, impact_test
from app.dynamics.uff_io import FrfSet, frf_datasets, h1, read_uff, write_uff
from app.figures.ema import stabilisation_figure
from tests import fd3_impact

WORN = {f"isolator-{i}": {"stiffness": 0.7} for i in range(1, 5)}
ACQUISITION = ImpactSettings(fs=640, oversample=8, duration_s=16, averages=4)
"""640 Hz sampling (0.0625 Hz lines over 16 s: the 4.9 Hz frame modes, ζ 1.4 %, decay to
1e-3 within a record), 8× oversampled exact response, 4 hits per reference."""


@pytest.fixture(scope="module")
def points(fd3):
    return parse_points(list(FD3_MEASUREMENT_POINTS), fd3)


@pytest.fixture(scope="module")
def baseline(fd3, points):
    rec = impact_test(fd3, points, FD3_REFERENCES[:3], triaxial(points), ACQUISITION)
    frfs = h1(rec)
    return frfs, estimate_modes(frfs, fd3, points)


def test_ema_recovers_the_frame_modes(fd3, baseline):
    """Noise-free data, hammer on the frame only: the six frame modes (4.9–22.5 Hz) come
    back at the model's natural frequencies to 0.05 % and damping ratios to 2 % (LSCF on
    exact H1; the residual is the fit's, measured ≤ 0.02 % and 0.3 %), MAC > 0.9 with the
    model's shapes at the channels; every estimate within 0.5 % of its model mode."""
    _, res = baseline
    modal = modal_analysis(fd3)
    fn = modal.natural_omega / (2 * np.pi)
    zeta = modal.damping_ratios
    low = res.frequencies_hz < 40
    assert sorted(np.array(res.model_mode)[low].tolist()) == [0, 1, 2, 3, 4, 5]
    # the frame modes are modes 3–8 of the Modes table (after the two rigid-body modes)
    assert sorted(np.array(res.numbers)[low].tolist()) == [3, 4, 5, 6, 7, 8]
    assert res.numbers == [modal.damped_numbers[j] for j in res.model_mode]
    for k in np.flatnonzero(low):
        j = res.model_mode[k]
        assert res.frequencies_hz[k] == pytest.approx(fn[j], rel=5e-4)
        assert res.damping_ratios[k] == pytest.approx(zeta[j], rel=0.02)
        assert res.mac_model[k] > 0.9
    # every estimate within 0.5 % of its model mode; a pole that merges model modes closer
    # than close_tol (1 %: 119.29/119.30/120.23/120.24 Hz, ζ 11-16 %, one pole at 119.4 Hz
    # with these 3 references) lies between them and is named in a warning
    merged = {n for w in res.warnings if "came out as one pole" in w for n in _numbers(w)}
    for k, j in enumerate(res.model_mode):
        tol = EmaSettings().close_tol if res.numbers[k] in merged else 5e-3
        assert res.frequencies_hz[k] == pytest.approx(fn[j], rel=tol)
    assert res.reconstruction_error.shape == (27, 3)
    assert np.median(res.reconstruction_error) < 0.05


def _numbers(warning: str) -> list[int]:
    """The mode numbers of a 'model modes a and b (…)' warning."""
    head = warning.split("(")[0].removeprefix("model modes ").removeprefix("model mode ")
    return [int(t) for t in head.replace(" and ", " ").split()]


def test_stabilisation_diagram(baseline):
    """Every mode was taken from a stable pole of its order in the diagram (the reported
    frequency is the refined one: within the pairing of 1 % frequency_tol of it); the
    chart data carry both kinds."""
    _, res = baseline
    d = res.diagram
    assert d.stable.any() and (~d.stable).any()
    for f, o in zip(res.frequencies_hz, res.selected_order, strict=True):
        at = (d.order == o) & np.isclose(d.frequency_hz, f, rtol=1e-2)
        assert (at & d.stable).any()
    fig = stabilisation_figure(res.to_dict(), "FD-3")
    stable = next(t for t in fig.data if t.name == "stable")
    assert len(stable.x) == int(d.stable.sum())
    assert fig.layout.yaxis.title.text == "model order"


def test_the_document_is_the_estimate_and_reads_back(baseline):
    """The document carries each mode's numbers from the estimate's arrays (the model mode
    1-based, its number the modal result's) and reads back to the same document."""
    _, res = baseline
    doc = res.document()
    assert [m.frequency_hz for m in doc.modes] == res.frequencies_hz.tolist()
    assert [m.model_mode for m in doc.modes] == [k + 1 for k in res.model_mode]
    assert [m.number for m in doc.modes] == res.numbers
    assert doc.mac == res.mac.tolist() and doc.stabilisation.stable == res.diagram.stable.tolist()
    assert EmaDocument.from_dict(json.loads(json.dumps(res.to_dict()))) == doc


def test_ema_rejects_bad_input(fd3, points, baseline):
    frfs, _ = baseline
    with pytest.raises(Exception, match="band: must satisfy"):
        estimate_modes(frfs, fd3, points, EmaSettings(f_max=1e4))


@pytest.mark.slow
def test_flagship_worn_isolators_identified(fd3, points, tmp_path):
    """FD-3 with the isolators at 70 %: impact test (7 references, noise 1e-4 of each
    channel's peak) → H1 → UFF58 FRFs on disk → read → EMA → identify (frequencies only).
    The isolators come out at 70 % ± 2 %, both bearing groups at 100 % ± 2 %."""
    worn = apply_condition(fd3, WORN)
    settings = ImpactSettings(
        fs=ACQUISITION.fs,
        oversample=ACQUISITION.oversample,
        duration_s=ACQUISITION.duration_s,
        averages=ACQUISITION.averages,
        noise=1e-4,
        seed=7,
    )
    frfs = h1(impact_test(worn, points, FD3_REFERENCES, triaxial(points), settings)).up_to(160)
    path = tmp_path / "impact.uff"
    write_uff(path, frf_datasets(frfs, binary=True))
    read, _ = read_uff(path)
    assert read is not None
    res = estimate_modes(read, fd3, points)
    report = identify(fd3, to_measured(res, fd3, points), damping=False).to_dict()
    factors = {g["group"]: g["stiffness_factor"] for g in report["groups"]}
    assert factors["isolator"] == pytest.approx(0.70, abs=0.02)
    assert factors["spindle-bearing"] == pytest.approx(1.0, abs=0.02)
    assert factors["rotor-bearing"] == pytest.approx(1.0, abs=0.02)
    assert re.match(r"isolator: stiffness 70(\.\d+)?% ", report["groups"][0]["verdict"])


# ----------------------------------------------------------- independent generator (noisy)
# tests/fd3_impact.py: its own M, C, K from the preset JSON, direct-solve FRFs, relative
# noise on every line, coherence dips at the anti-resonances, lines from 0.5 Hz.

REFS = ["5+X", "11+Y"]


def _frfset(test: fd3_impact.Test, coherence: bool = True) -> FrfSet:
    return FrfSet(
        test.frequency_hz,
        test.H,
        tuple(parse_channel(c) for c in test.references),  # type: ignore[misc]
        tuple(parse_channel(c) for c in test.responses),  # type: ignore[misc]
        "accelerance",
        test.coherence if coherence else None,
    )


@pytest.fixture(scope="module")
def noisy():
    """2 % relative noise, two references, lines 0.5–150 Hz (seed 3)."""
    data = fd3_impact.preset()
    test = fd3_impact.impact_test(data, fd3_impact.triaxial(data), REFS, noise=0.02, seed=3)
    return test


@pytest.fixture(scope="module")
def noisy_estimate(fd3, noisy):
    messages: list[str] = []
    res = estimate_modes(
        _frfset(noisy),
        fd3,
        fd3.measurement_points,
        EmaSettings(f_min=0.5, f_max=150.0),
        progress=lambda f, m: messages.append(m),
    )
    return res, messages


def test_band_from_half_a_hertz_is_accepted(noisy_estimate):
    """The band starts at the data's first line, 0.5 Hz (no line at 0 Hz is needed)."""
    res, _ = noisy_estimate
    assert res.band_hz == (0.5, 150.0)
    assert len(res.frequencies_hz) >= 4


def test_uneven_lines_are_refused_naming_the_field(fd3, noisy):
    """Unevenly spaced lines: a ModelError on frequency_hz stating the rule (no resampling)."""
    frfs = _frfset(noisy)
    f = frfs.frequency_hz.copy()
    f[10:] += 0.01
    bad = FrfSet(f, frfs.H, frfs.references, frfs.responses, frfs.kind, frfs.coherence)
    with pytest.raises(ModelError) as err:
        estimate_modes(bad, fd3, fd3.measurement_points, EmaSettings(f_min=0.5))
    assert err.value.issues[0].path == "frequency_hz"
    assert "evenly spaced" in err.value.issues[0].rule
    with pytest.raises(ModelError, match=r"band: must satisfy 0\.5"):
        estimate_modes(frfs, fd3, fd3.measurement_points, EmaSettings(f_min=0.1))


def test_noisy_frame_pair_within_goal_and_sigma(noisy, noisy_estimate):
    """The frame's close pair (4.942 / 4.957 Hz, 0.3 % apart, both references excite
    both) comes out as two modes at 2 % noise: frequency within 0.3 %, damping within
    15 % (the goal's tolerances), and each error within 3 stated σ (a seeded sample of the
    coverage study in bench/validation/ema_noise.py, where 2σ covers ~95 %)."""
    res, _ = noisy_estimate
    truth_f, truth_z = noisy.truth_hz, noisy.truth_zeta
    for j in (0, 1):
        assert j in res.model_mode, res.warnings
        k = res.model_mode.index(j)
        ef = res.frequencies_hz[k] / truth_f[j] - 1
        ez = res.damping_ratios[k] / truth_z[j] - 1
        assert abs(ef) < 3e-3
        assert abs(ez) < 0.15
        assert abs(ef) < 3 * res.frequency_error[k]
        assert abs(ez) < 3 * res.damping_error[k]
        assert 0 < res.mac_error[k] < 0.5
        assert res.mac_model[k] > 0.9


def test_the_heavily_damped_pair_is_two_modes_and_the_quartet_one_pole(noisy, noisy_estimate):
    """With the poles refined (LSFD least squares, other bands' modes held): at 2 % noise
    the 21.97 / 22.48 Hz pair (ζ 15.5 and 11.1 %, 2.3 % apart) comes out as two modes,
    each within 0.5 % in frequency (measured 0.26 and 0.31 %), 15 % in damping and 3
    stated σ; the 119.3–120.2 Hz quartet (ζ 11–16 %) as one pole paired with one of them,
    the other three named as merged with it. pLSCF's own poles gave 21.97 Hz 0.7 % off,
    22.48 Hz and the quartet not at all."""
    res, _ = noisy_estimate
    for j in (4, 5):
        assert j in res.model_mode, res.warnings
        k = res.model_mode.index(j)
        ef = res.frequencies_hz[k] / noisy.truth_hz[j] - 1
        ez = res.damping_ratios[k] / noisy.truth_zeta[j] - 1
        assert abs(ef) < 5e-3 and abs(ef) < 3 * res.frequency_error[k]
        assert abs(ez) < 0.15 and abs(ez) < 3 * res.damping_error[k]
    quartet = [j for j in res.model_mode if 119 < res.model_frequencies_hz[j] < 121]
    assert len(quartet) == 1
    k = res.model_mode.index(quartet[0])
    assert abs(res.frequencies_hz[k] / 120.0 - 1) < 0.01
    merged = [w for w in res.warnings if "came out as one pole" in w and "120.229" in w]
    assert len(merged) == 3, res.warnings


def test_unmatched_modes_are_warned_about(noisy_estimate):
    """Every model mode in the band is either estimated or named in a warning (merged with
    a close neighbour, or not found): none is dropped silently."""
    res, _ = noisy_estimate
    found = set(res.numbers)
    for number in range(3, 19):
        assert number in found or any(f"{number} " in w or f"{number}(" in w for w in res.warnings)
    assert len(res.warnings) == len([n for n in range(3, 19) if n not in found]) or res.warnings


def test_a_pole_whose_shape_pairs_with_no_mode_is_listed_as_not_matched(noisy, noisy_estimate):
    """At 2 % noise (seed 3) the 102.92 Hz mode comes out as a stable pole whose shape has
    a MAC of 0.23 with the model's (the 90.5-90.7 Hz trio's response spills into it; the
    pairing needs 0.5): it is listed as not matched, within the goal (frequency 0.3 %,
    damping 15 %) and within 3 stated σ, and its warning names the pole and what to check.
    No not-matched pole is a mode, nor part of the measured data that identification
    reads; each lies within 0.1 % of no paired mode."""
    res, _ = noisy_estimate
    j = int(np.argmin(np.abs(noisy.truth_hz - 102.92)))
    near = [q for q in res.not_matched if abs(q.frequency_hz / noisy.truth_hz[j] - 1) < 0.01]
    assert len(near) == 1, res.not_matched
    q = near[0]
    ef, ez = q.frequency_hz / noisy.truth_hz[j] - 1, q.damping_ratio / noisy.truth_zeta[j] - 1
    assert abs(ef) < 3e-3 and abs(ef) < 3 * q.frequency_error
    assert abs(ez) < 0.15 and abs(ez) < 3 * q.damping_error
    assert q.nearest_mac <= 0.5 and abs(q.nearest_frequency_hz - 102.919) < 1e-3
    said = [w for w in res.warnings if "was not paired" in w and f"{q.frequency_hz:.3f} Hz" in w]
    assert len(said) == 1 and "102.919 Hz" in said[0] and "Check that" in said[0]
    assert j not in res.model_mode
    measured = measured_dict(res)["frequencies_hz"]
    assert measured == res.frequencies_hz.tolist()
    for pole in res.not_matched:
        assert np.min(np.abs(res.frequencies_hz / pole.frequency_hz - 1)) > 1e-3
        assert pole.frequency_hz not in measured
    doc = EmaDocument.from_dict(json.loads(json.dumps(res.to_dict())))
    assert doc.not_matched == res.not_matched


def _loose(f_hz: float, nearest: int, model_f: np.ndarray, mac: float):
    from app.dynamics.ema.document import NotMatchedPole

    return NotMatchedPole(f_hz, 0.1, 1e-3, 0.05, nearest + 1, nearest + 3, float(model_f[nearest]),
                          mac, mac, 40)  # fmt: skip


def test_one_not_matched_pole_beside_a_cluster_is_named_for_each_of_its_modes():
    """Three model modes 0.2 % apart that the references do not separate often show as one
    stable pole whose shape pairs with none of them. Each unpaired mode within close_tol of
    it is warned about as not paired beside that pole, with the MAC of the pole's shape with
    that mode (not "not found in the data"); must say no: a mode with no pole within
    close_tol is still "not found", and a pole beside no unpaired mode is named in the
    closing sentence."""
    from app.dynamics.ema import _warnings

    f = np.array([90.502, 90.683, 90.701, 102.919, 140.0])
    s = EmaSettings(f_min=0.5, f_max=150.0)
    numbers = [11, 12, 13, 14, 15]
    mac = np.array([[0.01, 0.31, 0.42, 0.05, 0.0], [0.0, 0.0, 0.0, 0.1, 0.2]])
    poles = [_loose(90.551, 0, f, 0.01), _loose(120.0, 4, f, 0.2)]
    said = _warnings(f, [3], numbers, s, (poles, mac))
    for number, f_j, m in zip(numbers[:3], f[:3], mac[0, :3], strict=True):
        head = f"model mode {number} ({f_j:.3f} Hz) was not paired"
        one = [w for w in said if w.startswith(head)]
        assert len(one) == 1 and "90.551 Hz" in one[0] and f"MAC {m:.2f} with it" in one[0]
    assert not any("not found" in w for w in said if "90." in w)
    assert [w for w in said if "model mode 15 " in w and "was not found in the data" in w]
    assert "stable poles at 120.000 Hz pair with no model mode" in said[-1]
    far = _warnings(f, [3], numbers, s, ([_loose(92.0, 2, f, 0.4)], mac[:1]))
    for number, w in zip(numbers[:3], far[:3], strict=True):  # 1.4 % from the nearest
        assert w.startswith(f"model mode {number} (") and "was not found in the data" in w
    assert "stable poles at 92.000 Hz pair with no model mode" in far[-1]


def test_the_noise_study_reads_the_estimates_own_warnings():
    """bench/validation/ema_noise.py counts a mode as warned by parsing the warnings: it
    must read the sentences the estimate writes (a rewording would turn warned modes into
    missed ones), both modes of a merged pair, and only the modes named."""
    from app.dynamics.ema import _warnings
    from bench.validation.ema_noise import beside_pole, merged_into

    f = np.array([82.669, 82.684, 90.502, 90.683, 110.0])
    s = EmaSettings(f_min=0.5, f_max=150.0)
    mac = np.array([[0.0, 0.0, 0.01, 0.31, 0.0]])
    said = _warnings(f, [0], [9, 10, 11, 12, 13], s, ([_loose(90.551, 2, f, 0.01)], mac))
    assert merged_into(said) == {"82.669", "82.684"}
    assert beside_pole(said) == {"90.502", "90.683"}
    assert not {"110.000"} & (merged_into(said) | beside_pole(said))  # "not found"


def test_an_estimate_stored_before_not_matched_poles_reads_back():
    """A stored document without the not_matched key (estimates made before it) reads back
    with none."""
    _, res = _twin_estimate(["1+X", "5+X"])
    d = res.to_dict()
    d.pop("not_matched")
    assert EmaDocument.from_dict(d).not_matched == []


def test_measured_dict_has_per_mode_errors(noisy_estimate):
    """frequency_error, damping_error and mac_error: one float per mode, in (0, 1)."""
    res, _ = noisy_estimate
    d = measured_dict(res)
    n = len(d["frequencies_hz"])
    for key in ("frequency_error", "damping_error", "mac_error"):
        assert len(d[key]) == n
        assert all(0 < v < 1 for v in d[key])


def test_progress_names_band_and_order_and_cancel_stops(fd3, noisy, noisy_estimate):
    """Progress says "band b of n, model order o"; a callback that raises stops it."""
    _, messages = noisy_estimate
    bands = auto_bands(modal_analysis(fd3).natural_omega / (2 * np.pi), 0.5, 150.0)
    n = len(bands)  # 3: the model's gaps of more than a factor 2 (4.96→11.5, 22.5→82.7 Hz)
    for b in range(1, n + 1):
        assert any(m.startswith(f"band {b} of {n}, model order") for m in messages)

    class Stop(Exception):
        pass

    seen: list[str] = []

    def cancel(fraction: float, message: str) -> None:
        seen.append(message)
        raise Stop

    with pytest.raises(Stop):
        estimate_modes(
            _frfset(noisy), fd3, fd3.measurement_points, EmaSettings(f_min=0.5), progress=cancel
        )
    assert seen == ["band 1 of 3, model order 2"]


def test_uff58_coherence_round_trip(noisy, tmp_path):
    """pyuff's writer (the generator's, type 4 and type 6) → the project's reader: the
    coherence arrives with the FRFs, to float precision."""
    path = tmp_path / "impact.uff"
    small = fd3_impact.Test(
        noisy.frequency_hz[:50],
        noisy.H[:3, :, :50],
        noisy.coherence[:3, :, :50],
        noisy.responses[:3],
        noisy.references,
        noisy.truth_hz,
        noisy.truth_zeta,
        noisy.truth_shapes,
        noisy.truth_participation,
        noisy.noise_sigma,
    )
    fd3_impact.write_uff58(path, small)
    read, _ = read_uff(path)
    assert read is not None and read.coherence is not None
    assert np.allclose(read.coherence, small.coherence, rtol=1e-6)
    assert np.allclose(read.H, small.H, rtol=1e-6)


# a close pair 0.1 % apart: two equal bodies on mounts, joined by a soft link. Their
# lateral modes pair up: in phase at f, out of phase 0.1 % higher (the link's share of the
# stiffness); a hammer on each body excites both modes, differently (+ + and + −).


def _twin(link: float = 1.8e-3) -> dict:
    """Two 100 kg bodies 1.5 m apart, each on four mounts (k, 1.3k, 3k), joined by a link
    of ``link`` × 4k in every direction: every mode of one body pairs with the other's."""
    k = 2.0e5
    corners = [[sx * 0.3, sy * 0.25, -0.2] for sx in (1, -1) for sy in (1, -1)]
    data: dict = {"name": "twin", "bodies": [], "elements": [], "measurement_points": []}
    for n, (name, x0) in enumerate((("a", 0.0), ("b", 1.5))):
        inertia = [[10.0, 0, 0], [0, 12.0, 0], [0, 0, 14.0]]
        data["bodies"].append(
            {"name": name, "mass": 100.0, "inertia": inertia, "position": [x0, 0, 0]}
        )
        for i, c in enumerate(corners):
            data["elements"].append({
                "name": f"mount-{name}{i + 1}", "body_a": name, "point_a": c, "body_b": None,
                "point_b": None,
                "stiffness": [k, 1.3 * k, 3 * k], "damping": [150.0, 200.0, 300.0],
            })  # fmt: skip
            data["measurement_points"].append(
                {"node": 4 * n + i + 1, "body": name, "point": [c[0], c[1], 0.1], "label": ""}
            )
    kc = 4 * k * link
    data["elements"].append({
        "name": "link", "body_a": "a", "point_a": [0.75, 0, 0], "body_b": "b",
        "point_b": [-0.75, 0, 0], "stiffness": [kc, kc, kc], "damping": [0.0, 0.0, 0.0],
    })  # fmt: skip
    return data


def _twin_estimate(references: list[str]):
    data = _twin()
    machine = Machine.from_dict(data)
    responses = fd3_impact.triaxial(data)
    test = fd3_impact.impact_test(data, responses, references, f_max=40.0, df=0.03125, seed=3)
    res = estimate_modes(_frfset(test), machine, machine.measurement_points, EmaSettings(0.5, 40.0))
    return test, res


def test_close_pair_resolved_when_both_references_excite_it():
    """The twin's lateral pair, 12.840 / 12.853 Hz (0.1 % apart, ζ 2.75 %: the pair is 4 %
    of its half-power bandwidth apart), 2 % noise, a hammer on each body: two modes, each
    paired with its own model mode, frequency within 0.3 % and damping within 15 % (the
    goal's tolerances; measured over seeds 1–6: +0.13 % and ≤ 4.4 %), shapes MAC > 0.95
    with the model's (in phase and out of phase; measured ≥ 0.985). Before the shapes
    of close poles were taken from residues tied to their participation vectors, both
    shapes came out in phase and the second pole went unpaired ("came out as one pole")."""
    test, res = _twin_estimate(["1+X", "5+X"])
    assert abs(test.truth_hz[1] / test.truth_hz[0] - 1.001) < 2e-4  # the pair is 0.1 % apart
    for j in (0, 1):
        assert j in res.model_mode, res.warnings
        k = res.model_mode.index(j)
        assert abs(res.frequencies_hz[k] / test.truth_hz[j] - 1) < 3e-3
        assert abs(res.damping_ratios[k] / test.truth_zeta[j] - 1) < 0.15
        assert res.mac_model[k] > 0.95
    assert not any("modes 1 and 2" in w for w in res.warnings)


def test_close_pair_is_one_pole_with_a_warning_when_one_reference_cannot_separate_it():
    """The same pair with the hammer on one body only: one reference cannot tell the two
    modes apart, so the pair is one pole, with a warning naming both model modes, and its
    stated σ covers both true frequencies (within 2σ). Before: the fit split the pair
    into two poles 1.2 % apart (12.79 and 12.94 Hz), reported as the two modes, with no
    warning."""
    test, res = _twin_estimate(["1+X"])
    paired = [j for j in (0, 1) if j in res.model_mode]
    assert len(paired) == 1
    assert any("model modes 1 and 2" in w and "one pole" in w for w in res.warnings)
    k = res.model_mode.index(paired[0])
    for j in (0, 1):
        assert abs(res.frequencies_hz[k] / test.truth_hz[j] - 1) < 2 * res.frequency_error[k]


def _pole(f_hz: float, zeta: float) -> complex:
    w = 2 * np.pi * f_hz
    return complex(-zeta * w, w * np.sqrt(1 - zeta**2))


def test_a_mode_shown_with_a_noise_twin_stays_stable_and_a_wandering_pole_does_not():
    """The stability flags look for any pole of the order below within the tolerances: a
    103 Hz mode (ζ 7 %) that every order shows with a noise twin (other participation,
    ζ 10 %), the twin 2 % below it at even orders and 0.9 % above it at odd ones (as
    FD-3's 102.9 Hz mode at 2 % noise), is stable at every order after the first and
    makes one candidate; a matching by frequency pairs the mode with the twin of the
    order below at every order and never finds it stable. A pole that wanders by 3 %
    from order to order is never stable and makes none."""
    from app.dynamics.ema import EmaSettings
    from app.dynamics.ema.plscf import PolesAtOrder
    from app.dynamics.ema.stabilise import Diagram

    d = Diagram(70.0, 150.0, EmaSettings())
    mode_v, twin_v, other_v = ([1.0, 0.5], [0.5, -1.0], [1.0, -1.0])
    rng = np.random.default_rng(1)
    for k in range(8):
        f_mode = 102.9 + 0.1 * rng.standard_normal()
        f_twin = f_mode * (0.98 if k % 2 == 0 else 1.009)
        poles = [_pole(f_mode, 0.07), _pole(f_twin, 0.10), _pole(130.0 * (1 + 0.03 * k), 0.05)]
        v = np.array([mode_v, twin_v, other_v], dtype=complex).T
        d.add(PolesAtOrder(2 * k + 2, np.array(poles), v / np.linalg.norm(v, axis=0)))
    f = np.concatenate([np.abs(p) / (2 * np.pi) for p in d.poles])
    z = np.concatenate([-p.real / np.abs(p) for p in d.poles])
    stable = np.concatenate([fl[0] & fl[1] & fl[2] for fl in d.flags])
    first = len(d.poles[0])
    mode = np.abs(z - 0.07) < 1e-9
    assert stable[first:][mode[first:]].all() and not stable[:first].any()
    assert not stable[f > 120].any()
    candidates = d.candidates()
    assert len(candidates) == 1
    assert abs(abs(candidates[0].pole) / (2 * np.pi) - 102.9) < 0.5


def _modal_frfs(poles: np.ndarray, f: np.ndarray, seed: int) -> np.ndarray:
    """Accelerances (FRFs × lines) written from the modal sum itself, independently of
    ``lsfd``: Σ_r (iω)²[A_r/(iω − p_r) + Ā_r/(iω − p̄_r)] with random residues."""
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(6, len(poles))) + 1j * rng.normal(size=(6, len(poles)))
    iw = 2j * np.pi * f[:, None]
    terms = iw**2 * (A[:, None, :] / (iw - poles) + np.conj(A)[:, None, :] / (iw - np.conj(poles)))
    return terms.sum(axis=2)


def test_refined_poles_are_the_exact_ones_from_a_start_one_percent_off():
    """LSFD with the poles refined (variable projection) on exact modal data: from poles
    1 % off in frequency and 20 % in damping it returns the generating poles (two heavily
    damped ones 2 % apart, ζ 15 % and 11 %, as FD-3's 22 Hz pair) to 1e-9 relative: the
    data are the model's, so only round-off and the stopping rule remain."""
    from app.dynamics.ema import lsfd

    wn = 2 * np.pi * np.array([11.5, 21.97, 22.48])
    zeta = np.array([0.085, 0.155, 0.111])
    true = -zeta * wn + 1j * wn * np.sqrt(1 - zeta**2)
    f = np.arange(8.0, 40.0, 0.0625)
    H = _modal_frfs(true, f, seed=2)
    start = -1.2 * zeta * wn * 1.01 + 1j * wn * 1.01 * np.sqrt(1 - zeta**2)
    weights = np.ones(len(f))
    assert np.max(np.abs(start / true - 1)) > 1e-2  # a start the linear fit leaves off
    fitted = lsfd.refine(start, H, weights, f, "accelerance")
    assert np.max(np.abs(fitted.poles / true - 1)) < 1e-9
    # a pole held is in the fit but does not move
    held = np.array([-3.0 + 2j * np.pi * 60])
    fitted = lsfd.refine(start, H, weights, f, "accelerance", held)
    assert fitted.poles[-1] == held[0]
    # a pole the data do not hold (no residue, no information) neither stops the others
    extra = np.append(start, -2.0 + 2j * np.pi * 35)
    fitted = lsfd.refine(extra, H, weights, f, "accelerance")
    assert np.max(np.abs(fitted.poles[:3] / true - 1)) < 1e-8


def test_the_fisher_gradient_is_the_misfits_slope():
    """The gradient that the refinement steps on is −½ ∂(Σₖ ‖eₖ‖²/s²ₖ)/∂(Re p, Im p) with
    the residues re-solved (variable projection), against central differences of that
    misfit (step 1e-5 rad/s; agreement to 1e-5 relative, the differences' truncation)."""
    from app.dynamics.ema import lsfd

    wn = 2 * np.pi * np.array([11.5, 21.97])
    true = -0.1 * wn + 1j * wn
    f = np.arange(8.0, 40.0, 0.0625)
    rng = np.random.default_rng(4)
    H = _modal_frfs(true, f, seed=3) * (1 + 0.01 * rng.normal(size=(6, len(f))))
    weights = rng.uniform(0.5, 1.0, len(f))
    at = true * (1 + 0.003)
    base = lsfd.fit(at, H, weights, f, "accelerance")
    _, grad = lsfd._fisher(base, f, "accelerance", [0, 1], base.s2)

    def misfit(p: np.ndarray) -> float:
        e = lsfd.fit(p, H, weights, f, "accelerance").E
        return float(np.sum(np.sum(e**2, axis=0) / base.s2))

    h, numeric = 1e-5, []
    for r in range(2):
        for d in (1.0, 1j):
            up, down = at.copy(), at.copy()
            up[r] += h * d
            down[r] -= h * d
            numeric.append(-(misfit(up) - misfit(down)) / (4 * h))
    assert grad == pytest.approx(np.array(numeric), rel=1e-5)
