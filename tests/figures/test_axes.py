"""The operating charts' axes show the range that matters: the unbalance chart's velocity
axis does not run down to the response near standstill (1e-6 mm/s), and the Campbell
diagram's frequency axis spans the orders' band up to the highest speed, not the highest
mode; every severity limit and every critical speed stays in view."""

from __future__ import annotations

import math

from app.dynamics import Machine
from app.dynamics.campbell import campbell
from app.dynamics.unbalance import unbalance_response
from app.dynamics.zones import resonance_zones
from app.figures.campbell import HEADROOM, campbell_figure
from app.figures.unbalance import unbalance_figure


def _slow(fd3: Machine) -> Machine:
    """FD-3 with its drive at 300–400 rpm: orders far below its highest modes."""
    d = fd3.to_dict()
    for r in d["rotors"]:
        if "speed_rpm" in r:
            r["speed_rpm"] = {"min": 300.0, "nominal": 350.0, "max": 400.0}
    return Machine.from_dict(d)


def test_unbalance_velocity_axis_stops_short_of_standstill(fd3):
    unb = unbalance_response(fd3, speeds=60)
    fig = unbalance_figure(unb, resonance_zones(fd3, speeds=60), "FD-3")
    low, high = (10**v for v in fig.layout.yaxis.range)
    values = [x for p in unb.points for x in p.velocity_rms_max_mm_s if x > 0]
    limits = unb.zone_limits_mm_s.values()
    assert min(values) < 1e-3  # near 0 rpm the response is tiny …
    assert low >= 1e-3 * high * (1 - 1e-12)  # … and the axis spans at most 3 decades
    assert low <= min(limits) / 10 * (1 + 1e-12) and high >= 2 * max(max(values), max(limits))


def test_campbell_frequency_axis_is_the_orders_band(fd3):
    for machine in (fd3, _slow(fd3)):
        c = campbell(machine, speeds=30)
        fig = campbell_figure(c, "FD-3")
        top = fig.layout.yaxis.range[1]
        reach = max(max(line.frequency_hz) for line in c.order_lines)
        assert math.isclose(top, HEADROOM * reach, rel_tol=1e-12)
        assert all(x.frequency_hz <= top for x in c.critical_speeds)
        assert fig.layout.xaxis.range[1] == max(c.speed_rpm)
    # a slow drive: the highest modes lie far above the orders, and out of the default view
    slow = campbell(_slow(fd3), speeds=30)
    highest = max(max(m.frequency_hz) for m in slow.modes)
    assert campbell_figure(slow, "slow").layout.yaxis.range[1] < highest / 1.5


def test_waterfall_labels_at_most_eight_dates_evenly():
    from datetime import UTC, datetime, timedelta

    from app.figures.running import WATERFALL_TICKS, waterfall_figure

    result = {"spectrum": {"frequency_hz": [1.0, 2.0], "velocity_rms_mm_s": {"1+X": [0.1, 0.2]}}}
    for n in (1, 8, 9, 40):
        start = datetime(2026, 1, 1, tzinfo=UTC)
        history = [(start + timedelta(days=k), f"s{k}", result) for k in range(n)]
        axis = waterfall_figure(history, "1+X", "FD-3").layout.scene.yaxis
        ticks = list(axis.tickvals)
        assert ticks[0] == 0 and len(ticks) <= WATERFALL_TICKS and len(set(ticks)) == len(ticks)
        assert len(ticks) == min(n, WATERFALL_TICKS) or n > WATERFALL_TICKS
        assert list(axis.ticktext) == [f"{history[k][0]:%Y-%m-%d}" for k in ticks]
