"""Charts are cached with the analyses they draw: same cache, same keys by content hash,
same invalidation; a hit neither draws nor serialises a figure; drawing runs off the loop."""

from __future__ import annotations

import asyncio
import base64
import json
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
import plotly.graph_objects as go
import pytest
from sqlalchemy import text

from app import charts
from app.dynamics import modal_analysis
from app.dynamics import operating as op
from app.services.compute import dumps
from app.store import cache

from .test_api_operating import FRF

KINDS = ("frequencies_figure", "mode_figure", "response_figure", "bode_figure",
         "unbalance_figure", "campbell_figure")  # fmt: skip


@pytest.fixture
def drawn(monkeypatch) -> Counter[str]:
    """How many times each figure was drawn and how many figures were serialised; each
    drawing also checks that it runs outside the event loop's thread."""
    calls: Counter[str] = Counter()

    def counting(name: str, draw: Callable[..., go.Figure]) -> Callable[..., go.Figure]:
        def wrapper(*args: Any, **kwargs: Any) -> go.Figure:
            with pytest.raises(RuntimeError):  # no running loop in this thread
                asyncio.get_running_loop()
            calls[name] += 1
            return draw(*args, **kwargs)

        return wrapper

    for name in KINDS:
        monkeypatch.setattr(charts, name, counting(name, getattr(charts, name)))
    figure_json = charts.figure_json

    def counting_json(fig: go.Figure) -> str:
        calls["to_json"] += 1
        return figure_json(fig)

    monkeypatch.setattr(charts, "figure_json", counting_json)
    return calls


def chart_rows(client) -> dict[str, int]:
    engine = client.app.state.engine
    with engine.connect() as conn:
        rows = conn.execute(text("SELECT kind, COUNT(*) FROM analysis_cache GROUP BY kind")).all()
    return {k: n for k, n in rows if k.startswith("chart:")}


@pytest.mark.parametrize(
    ("path", "figure", "other"),
    [
        ("frequencies", "frequencies_figure", "?method=paper"),
        ("mode?index=5&frames=4", "mode_figure", "&scale=2"),
        ("response?initial=frame.x=0.001&t_end=0.5&samples=51", "response_figure", "&quantity=v"),
    ],
)
def test_a_repeated_get_chart_is_the_stored_text(client, drawn, path, figure, other):
    first = client.get(f"/api/machines/1/charts/{path}")
    assert first.status_code == 200, first.text
    assert drawn[figure] == 1 and drawn["to_json"] == 1
    kind = path.split("?")[0]
    assert chart_rows(client) == {f"chart:{kind}": 1}
    again = client.get(f"/api/machines/1/charts/{path}")
    assert again.content == first.content
    assert drawn[figure] == 1 and drawn["to_json"] == 1  # neither drawn nor serialised
    # another parameter the figure depends on is another chart
    changed = client.get(f"/api/machines/1/charts/{path}{other}")
    assert changed.status_code == 200 and drawn[figure] == 2


@pytest.mark.parametrize(
    ("kind", "body", "figure"),
    [
        ("frf", FRF, "bode_figure"),
        ("unbalance", {"speeds": 40}, "unbalance_figure"),
        ("campbell", {"speeds": 20}, "campbell_figure"),
    ],
)
def test_a_repeated_post_chart_is_the_stored_text(client, drawn, kind, body, figure):
    first = client.post(f"/api/machines/1/charts/{kind}", json=body)
    assert first.status_code == 200, first.text
    assert drawn[figure] == 1 and drawn["to_json"] == 1
    again = client.post(f"/api/machines/1/charts/{kind}", json=body)
    assert again.content == first.content and drawn[figure] == 1 and drawn["to_json"] == 1
    # the analysis the chart drew is the cached analysis: asking for it computes nothing
    rows = client.app.state.engine.connect().execute(text("SELECT COUNT(*) FROM analysis_cache"))
    n = rows.scalar_one()
    assert client.post(f"/api/machines/1/{kind}", json=body).status_code == 200
    rows = client.app.state.engine.connect().execute(text("SELECT COUNT(*) FROM analysis_cache"))
    assert rows.scalar_one() == n


def test_an_edit_draws_anew_and_the_old_revision_keeps_its_chart(client, drawn):
    old = client.get("/api/machines/1/charts/frequencies")
    got = client.get("/api/machines/1")
    definition = got.json()["definition"]
    # C → 2C and B → √2·B: every root p of det(p²M + pB + C) = 0 becomes √2·p
    for e in definition["elements"]:
        e["stiffness"] = [2.0 * k for k in e["stiffness"]]
        e["damping"] = [2**0.5 * c for c in e["damping"]]
    r = client.put("/api/machines/1", json=definition, headers={"If-Match": got.headers["etag"]})
    assert r.status_code == 200, r.text
    new = client.get("/api/machines/1/charts/frequencies")
    assert drawn["frequencies_figure"] == 2
    f_old = old.json()["data"][0]["y"]
    f_new = new.json()["data"][0]["y"]
    # f_n = |p|/2π scales by √2; 1e-9 relative: two independent eigen-solves agree to round-off
    assert f_new == pytest.approx([2**0.5 * f for f in f_old], rel=1e-9)
    # revision 1's chart is still its own, from the cache
    again = client.get("/api/machines/1/charts/frequencies?revision=1")
    assert again.content == old.content and drawn["frequencies_figure"] == 2


def test_clearing_the_cache_clears_the_charts(client, drawn):
    client.get("/api/machines/1/charts/frequencies")
    with client.app.state.session_factory() as session:
        cache.clear(session)
    assert chart_rows(client) == {}
    client.get("/api/machines/1/charts/frequencies")
    assert drawn["frequencies_figure"] == 2


def test_a_failed_chart_caches_nothing(client, drawn):
    n = chart_rows(client)
    r = client.get("/api/machines/1/charts/mode?index=99")
    assert r.status_code == 422 and chart_rows(client) == n


def _decoded(value: Any) -> Any:
    """plotly's JSON with its base64 typed arrays decoded to number lists."""
    if isinstance(value, dict) and set(value) >= {"dtype", "bdata"}:
        return np.frombuffer(base64.b64decode(value["bdata"]), value["dtype"]).tolist()
    if isinstance(value, dict):
        return {k: _decoded(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_decoded(v) for v in value]
    return value


def test_figure_json_is_plotlys_own_json_with_lists(fd3):
    """figure_json writes what fig.to_json writes, but arrays as number lists: the same
    document once plotly's base64 arrays are decoded (exact: the same float64 values)."""
    modal = json.loads(dumps(modal_analysis(fd3).to_dict()))
    unb = json.loads(dumps(op.unbalance_response(fd3, None, 30).to_dict()))
    zones = json.loads(dumps(op.resonance_zones(fd3, None, 30).to_dict()))
    for fig in (charts.mode_figure(fd3, modal, 7, frames=3),
                charts.unbalance_figure(unb, zones, "FD-3")):  # fmt: skip
        ours = json.loads(charts.figure_json(fig))
        assert ours == _decoded(json.loads(fig.to_json()))
        assert isinstance(ours["data"][0]["x"], list)
    assert '"bdata"' in fig.to_json()  # the unbalance figure holds arrays: the case that differs


def test_the_unvalidated_bode_figure_is_what_plotly_validates(fd3):
    """bode_figure skips plotly's validation: its document is unchanged when plotly
    validates it (go.Figure raises on an invalid property), subplot axes included."""
    frf = json.loads(dumps(op.frf(fd3, FRF["input"], FRF["outputs"], 2.0, 150.0, 400)))
    ours = json.loads(charts.figure_json(charts.bode_figure(frf, "FD-3")))
    validated = go.Figure(ours)
    assert _decoded(json.loads(validated.to_json())) == ours
    assert ours["layout"]["xaxis2"]["title"]["text"] == "frequency, Hz"
    assert [t["yaxis"] for t in ours["data"]] == ["y", "y2"]
    assert len(ours["layout"]["shapes"]) == 2 * len(frf["natural_frequencies_hz"])
