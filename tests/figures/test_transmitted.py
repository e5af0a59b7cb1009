"""The chart of the forces into the floor: the result's numbers, the zones shaded where
the zone analysis puts them, the nominal speed and T = 1 marked."""

import numpy as np

from app.dynamics import load_preset
from app.dynamics.transmitted import transmitted_forces
from app.dynamics.zones import resonance_zones
from app.figures import transmitted_figure


def test_transmitted_figure_draws_the_result_with_the_zones():
    fd3 = load_preset("fd3")
    tr = transmitted_forces(fd3, speeds=30)
    zones = resonance_zones(fd3, None, 100)
    figure = transmitted_figure(tr, zones, "FD-3")
    by_name = {t.name: t for t in figure.data}
    np.testing.assert_array_equal(by_name["floor x, N"].y, tr.floor_total_n["x"])
    np.testing.assert_array_equal(by_name["transmissibility"].y, tr.transmissibility)
    assert by_name["transmissibility"].yaxis == "y2"
    fig = figure.to_plotly_json()
    rects = [s for s in fig["layout"]["shapes"] if s["type"] == "rect"]
    inside = [z for z in zones.zones if z.drive_rpm[1] >= tr.speed_rpm[0]]
    assert len(rects) == len(inside) > 0
    lines = [s for s in fig["layout"]["shapes"] if s["type"] == "line"]
    assert {"x0": tr.nominal_rpm, "yref": "y domain"}.items() <= lines[-1].items()
    assert any(s["yref"] == "y2" and s["y0"] == 1 for s in lines)
    assert "forces into the floor" in fig["layout"]["title"]["text"]
