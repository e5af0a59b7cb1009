"""Experimental modal analysis on synthetic FD-3 impact tests: the modes of the model the
data came from, and the flagship chain (worn isolators → impact test → UFF → EMA →
identification)."""

import numpy as np
import pytest

from app.dynamics import apply_condition, modal_analysis
from app.dynamics.ema import EmaSettings, estimate_modes, to_measured
from app.dynamics.identify import identify
from app.dynamics.measurement import (
    FD3_MEASUREMENT_POINTS,
    FD3_REFERENCES,
    parse_points,
    triaxial,
)
from app.dynamics.simulate import ImpactSettings, impact_test
from app.dynamics.uff_io import frf_datasets, h1, read_uff, write_uff
from app.figures.ema import stabilisation_figure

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
    for k, j in enumerate(res.model_mode):
        assert res.frequencies_hz[k] == pytest.approx(fn[j], rel=5e-3)
    assert res.reconstruction_error.shape == (27, 3)
    assert np.median(res.reconstruction_error) < 0.05


def test_stabilisation_diagram(baseline):
    """Every selected pole is stable in its diagram; the chart data carry both kinds."""
    _, res = baseline
    d = res.diagram
    assert d.stable.any() and (~d.stable).any()
    for f, o in zip(res.frequencies_hz, res.selected_order, strict=True):
        at = (d.order == o) & np.isclose(d.frequency_hz, f, rtol=1e-12)
        assert at.any() and d.stable[at].all()
    fig = stabilisation_figure(res.to_dict(), "FD-3")
    stable = next(t for t in fig.data if t.name == "stable")
    assert len(stable.x) == int(d.stable.sum())
    assert fig.layout.yaxis.title.text == "model order"


def test_ema_rejects_bad_input(fd3, points, baseline):
    frfs, _ = baseline
    with pytest.raises(Exception, match="band: must satisfy"):
        estimate_modes(frfs, fd3, points, EmaSettings(f_max=1e4))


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
    assert report["groups"][0]["verdict"].startswith("isolator: stiffness 70%")
