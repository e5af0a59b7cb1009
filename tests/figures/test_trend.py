"""The trend chart: every baseline mode in its legend, the modes that changed most drawn
first (the rotor bearings' modes of a loose-bearing snapshot are not left out), the rest
one click away, and no two drawn modes alike in colour and marker."""

from __future__ import annotations

from app.dynamics import apply_condition, assemble, modal_analysis
from app.dynamics.identify import compare_modal
from app.dynamics.trend import Trend, TrendBaseline, TrendSnapshot, baseline_modes, tracked_modes
from app.figures.trend import changed_most, trend_figure


def _trend(fd3, condition) -> dict:
    """FD-3's baseline and two snapshots: as new, and in ``condition``."""
    base = modal_analysis(fd3).to_dict()
    M = assemble(fd3, sparse=False).M
    worn = modal_analysis(apply_condition(fd3, condition)).to_dict()
    snaps = [
        TrendSnapshot(
            k + 1, label, f"2026-0{k + 1}-01T00:00:00", 1, tracked_modes(compare_modal(base, m, M))
        )
        for k, (label, m) in enumerate([("as new", base), ("worn", worn)])
    ]
    return Trend(TrendBaseline(1, baseline_modes(base, M)), snaps).to_dict()


def test_the_loose_rotor_bearing_modes_are_drawn_first_and_every_mode_is_listed(fd3):
    loose = {f"rotor-bearing-{i}": {"stiffness": 0.5} for i in (1, 2)}
    trend = _trend(fd3, loose)
    order = changed_most(trend)
    shifts = {m["baseline_mode"]: abs(m["shift_percent"]) for m in trend["snapshots"][1]["modes"]}
    # ranked by the largest |shift|: the first moved furthest, every mode is there once
    assert sorted(order) == sorted(b["mode"] for b in trend["baseline"]["modes"])
    assert [shifts[n] for n in order] == sorted(shifts.values(), reverse=True)
    fig = trend_figure(trend, "FD-3", shown_modes=4)
    tops = [t for t in fig.data if t.showlegend is not False]
    assert len(tops) == 16  # one legend entry per elastic mode
    drawn = [t for t in tops if t.visible is True]
    assert [t.name.split()[1] for t in drawn] == [str(n) for n in order[:4]]
    assert all(t.visible == "legendonly" for t in tops[4:])
    # the rotor bearings' modes (the largest shifts, a bearing at 50 %) are among those drawn
    assert shifts[order[0]] > 10
    looks = {(t.line.color, t.marker.symbol) for t in tops}
    assert len(looks) == len(tops)  # no two modes alike


def test_a_snapshot_as_new_ranks_by_mode_number(fd3):
    trend = _trend(fd3, {})
    assert changed_most(trend) == [b["mode"] for b in trend["baseline"]["modes"]]
