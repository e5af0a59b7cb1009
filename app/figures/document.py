"""The JSON text of a Plotly figure, as the API serves it."""

from __future__ import annotations

from typing import Any

import orjson
import plotly.graph_objects as go


def figure_json(fig: go.Figure) -> str:
    """The figure's JSON text, ``{"data", "layout", "frames"?}``, arrays as number lists.
    The figures hold numpy arrays (plotly validates a list item by item, 0.2 s for an FRF of
    2000 points, an array at once); ``fig.to_json`` would write them as base64 typed arrays,
    so each trace, frame and the layout go to orjson as they are (several times faster
    than plotly's encoder)."""
    doc: dict[str, Any] = {
        "data": [trace.to_plotly_json() for trace in fig.data],
        "layout": fig.layout.to_plotly_json(),
    }
    if fig.frames:
        doc["frames"] = [frame.to_plotly_json() for frame in fig.frames]
    return orjson.dumps(doc, option=orjson.OPT_SERIALIZE_NUMPY).decode()
