"""The resonance zones (:class:`~app.dynamics.zones.ZonesResult`) drawn over a speed axis:
each zone as a shaded band of drive speeds (rpm)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from app.dynamics.zones import ZonesResult


def zone_shapes(zones: ZonesResult, rpm: Sequence[float]) -> list[dict[str, Any]]:
    """A shaded rectangle (layout shape, full height) per zone within the sweep's speeds
    ``rpm`` (drive rpm, ascending), clipped to them; a zone of no width gets a sliver."""
    return [
        {
            "type": "rect",
            "xref": "x",
            "yref": "y domain",
            "x0": lo,
            "x1": max(hi, lo + 1e-6 * max(rpm[-1], 1.0)),
            "y0": 0,
            "y1": 1,
            "fillcolor": "#e45756",
            "opacity": 0.15,
            "line": {"width": 0},
        }
        # only the zones within the operating range (the sweep's), clipped to it
        for lo, hi in (
            (max(z.drive_rpm[0], rpm[0]), min(z.drive_rpm[1], rpm[-1])) for z in zones.zones
        )
        if hi >= lo
    ]


def nominal_line(nominal_rpm: float) -> dict[str, Any]:
    """A solid vertical line at the nominal drive speed (rpm), across the plot."""
    return {
        "type": "line",
        "xref": "x",
        "yref": "y domain",
        "x0": nominal_rpm,
        "x1": nominal_rpm,
        "y0": 0,
        "y1": 1,
        "line": {"color": "#222222", "width": 2},
    }
