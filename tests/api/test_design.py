"""The design studies through the API: the core's numbers, the cache, a job, errors that
name the field and store nothing, and a design saved as a revision."""

from __future__ import annotations

import json
from typing import Any

import pytest

from app.dynamics import Machine, load_preset
from app.dynamics.tolerance import tolerance_study
from app.dynamics.zones import resonance_zones
from app.schemas.design import IsolatorDesignOut, ToleranceOut
from tests.api_helpers import count, db_state
from tests.live_server import poll

TOLERANCE = {"tolerances": {"isolator": 0.2}, "correlated": True, "samples": 64, "seed": 1}
#: One group (the four bearings) at nominal: a one-dimensional search, seconds
BEARINGS = ["spindle-bearing-1", "spindle-bearing-2", "rotor-bearing-1", "rotor-bearing-2"]
DESIGN = {"groups": {"bearing": BEARINGS}, "scope": "nominal"}
#: Generous: a job of seconds may queue behind a worker's start-up on a loaded machine
TIMEOUT_S = 240.0


def test_tolerance_is_the_cores_and_cached(client: Any) -> None:
    r = client.post("/api/machines/1/tolerance", json=TOLERANCE)
    assert r.status_code == 200, r.text
    ToleranceOut.model_validate(r.json())
    core = tolerance_study(load_preset("fd3"), {"isolator": 0.2}, True, 64, 1)
    assert r.json() == json.loads(json.dumps(core.to_dict()))
    assert r.json()["verdict"].startswith("With isolator ±20 %, the nominal speed is in a zone")
    n = count(client, "analysis_cache")
    again = client.post("/api/machines/1/tolerance", json=TOLERANCE)
    assert again.content == r.content and count(client, "analysis_cache") == n


def test_isolator_design_saved_as_a_revision(client: Any) -> None:
    """PUT the design's definition with a comment: the new revision carries the factors,
    and its exact zones at ±15 %, computed again, leave the nominal speed clear."""
    r = client.post("/api/machines/1/isolator-design", json=DESIGN)
    assert r.status_code == 200, r.text
    body = r.json()
    IsolatorDesignOut.model_validate(body)
    assert body["verdict"].startswith("Bearing ") and body["groups"] == DESIGN["groups"]
    assert body["feasible"] and body["zones_clear"] and body["nominal_margin"] >= 0.15
    assert body["severity_after_mm_s"] < body["severity_before_mm_s"]
    chart = client.post("/api/machines/1/charts/isolator-design", json=DESIGN)
    assert chart.status_code == 200, chart.text
    names = [t["name"] for t in chart.json()["data"]]
    assert any(n.endswith(" before") for n in names) and "critical speeds" in names
    assert "before (grey) and after" in chart.json()["layout"]["title"]["text"]
    etag = client.get("/api/machines/1").headers["ETag"]
    saved = client.put(
        "/api/machines/1",
        params={"comment": "suggested isolators"},
        json=body["definition"],
        headers={"If-Match": etag},
    )
    assert saved.status_code == 200, saved.text
    revisions = client.get("/api/machines/1/revisions").json()
    assert revisions[-1]["comment"] == "suggested isolators"
    stored = Machine.from_dict(client.get("/api/machines/1").json()["definition"])
    k = {e.name: e.stiffness for e in stored.elements}
    theta = body["factors"]["bearing"]
    assert k["spindle-bearing-1"][0] == pytest.approx(2.25e6 * theta, rel=1e-12)
    assert not resonance_zones(stored, margin_percent=15).nominal.inside


def test_prefer_respond_async_makes_a_job(client: Any) -> None:
    r = client.post(
        "/api/machines/1/tolerance",
        json=TOLERANCE | {"seed": 2},
        headers={"Prefer": "respond-async"},
    )
    assert r.status_code == 202, r.text
    location = r.headers["Location"]
    done = poll(
        lambda: (s := client.get(location).json())["state"] in ("done", "failed") and s,
        f"{location} to finish",
        TIMEOUT_S,
    )
    assert done["state"] == "done", done
    result = client.get(f"{location}/result")
    sync = client.post("/api/machines/1/tolerance", json=TOLERANCE | {"seed": 2})
    assert result.text == sync.text  # the job filled the cache: the same bytes


@pytest.mark.parametrize(
    ("path", "body", "message"),
    [
        ("tolerance", {"tolerances": {"nothing": 0.1}}, "tolerances.nothing: unknown group or element"),  # noqa: E501
        ("tolerance", {"tolerances": {"isolator": 1.2}}, "tolerances.isolator"),
        ("tolerance", {"tolerances": {}}, "tolerances"),
        ("tolerance", TOLERANCE | {"samples": 1}, "samples: Input should be greater than or equal to 2"),  # noqa: E501
        ("isolator-design", {"stiffness_factor_range": [2, 1]}, "stiffness_factor_range: must be [low, high]"),  # noqa: E501
        ("isolator-design", {"groups": {"isolator": ["isolator-9"]}}, "groups.isolator: unknown element 'isolator-9'"),  # noqa: E501
        ("isolator-design", {"margin": 1.5}, "margin: Input should be less than 1"),
        ("isolator-design", {"scope": "all"}, "scope: Input should be 'range' or 'nominal'"),
        ("isolator-design", {"objective": "cost"}, "objective: Input should be"),
    ],
)  # fmt: skip
def test_errors_name_the_field_and_store_nothing(
    client: Any, path: str, body: dict[str, Any], message: str
) -> None:
    before = db_state(client)
    r = client.post(f"/api/machines/1/{path}", json=body)
    assert r.status_code == 422 and message in r.json()["message"], r.text
    assert db_state(client) == before


def test_unknown_machine_is_404(client: Any) -> None:
    assert client.post("/api/machines/99/tolerance", json=TOLERANCE).status_code == 404
