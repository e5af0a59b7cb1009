"""The REST API through httpx (TestClient) on a temporary SQLite file."""

import copy
import json

import pytest

from app.dynamics import load_preset, modal_analysis, preset_dict
from app.services import workers
from tests.api_helpers import count, db_state


def _definition(name: str = "bench") -> dict:
    d = copy.deepcopy(preset_dict("fd3"))
    d["name"] = name
    return d


def test_health_and_presets(client):
    assert client.get("/api/health").json() == {"status": "ok", "database": "ok", "jobs": "ok"}
    presets = client.get("/api/presets").json()
    assert presets[0]["name"] == "fd3" and presets[0]["machine"] == "FD-3"
    assert client.get("/api/presets/fd3").json() == preset_dict("fd3")
    r = client.get("/api/presets/nope")
    assert r.status_code == 404 and "unknown preset 'nope'" in r.json()["message"]


def test_first_start_seeds_fd3(db_client):
    machines = db_client.get("/api/machines").json()
    assert [(m["id"], m["name"], m["revision"]) for m in machines] == [(1, "FD-3", 1)]
    assert set(machines[0]) == {"id", "name", "revision", "created_at", "updated_at"}
    m = db_client.get("/api/machines/1").json()
    assert set(m) == {
        "id",
        "name",
        "revision",
        "definition",
        "dof_labels",
        "created_at",
        "updated_at",
    }
    assert m["definition"] == load_preset("fd3").to_dict()
    assert m["created_at"].endswith(("Z", "+00:00"))  # timestamps carry their zone


def test_crud_and_revisions(db_client):
    r = db_client.post("/api/machines", json=_definition())
    assert r.status_code == 201
    mid = r.json()["id"]
    assert r.headers["location"] == f"/api/machines/{mid}"
    assert r.headers["etag"] == f'"{mid}.1"'
    got = db_client.get(f"/api/machines/{mid}")
    assert got.json()["revision"] == 1 and got.headers["etag"] == f'"{mid}.1"'

    edited = got.json()["definition"]
    edited["bodies"][0]["mass"] = 400.0
    r = db_client.put(
        f"/api/machines/{mid}", json=edited, headers={"If-Match": got.headers["etag"]}
    )
    assert r.status_code == 200 and r.json()["revision"] == 2
    assert r.headers["etag"] == f'"{mid}.2"'
    # the same definition again makes no new revision
    r = db_client.put(f"/api/machines/{mid}", json=edited, headers={"If-Match": f'"{mid}.2"'})
    assert r.json()["revision"] == 2

    revs = db_client.get(f"/api/machines/{mid}/revisions").json()
    assert [x["revision"] for x in revs] == [1, 2]
    assert revs[0]["content_hash"] != revs[1]["content_hash"]
    first = db_client.get(f"/api/machines/{mid}/revisions/1").json()
    assert first["definition"]["bodies"][0]["mass"] == 391.52
    assert db_client.get(f"/api/machines/{mid}/revisions/2").json()["definition"] == edited | {
        "description": edited["description"]
    }
    # an older revision can still be analysed
    old = db_client.post(f"/api/machines/{mid}/modal", json={"revision": 1}).json()
    new = db_client.post(f"/api/machines/{mid}/modal", json={}).json()
    assert old["modes"][2]["frequency_hz"] != new["modes"][2]["frequency_hz"]

    assert db_client.delete(f"/api/machines/{mid}").status_code == 204
    assert db_client.get(f"/api/machines/{mid}").status_code == 404
    assert count(db_client, "machine_revisions") == 1  # only FD-3's


def test_rename_through_put(db_client):
    g = db_client.get("/api/machines/1")
    d = g.json()["definition"] | {"name": "FD-3 (shop 2)"}
    r = db_client.put("/api/machines/1", json=d, headers={"If-Match": g.headers["etag"]})
    assert r.json()["name"] == "FD-3 (shop 2)"
    assert db_client.get("/api/machines").json()[0]["name"] == "FD-3 (shop 2)"


def test_if_match_required_stale_and_success(db_client):
    g = db_client.get("/api/machines/1")
    d = g.json()["definition"]
    d["elements"][0]["stiffness"] = [3e5, 3e5, 7e5]
    before = db_state(db_client)
    r = db_client.put("/api/machines/1", json=d)
    assert r.status_code == 428
    assert 'If-Match: send If-Match: "1.1"' in r.json()["message"]
    assert db_state(db_client) == before
    # two editors: the first wins, the second is stale
    ok = db_client.put("/api/machines/1", json=d, headers={"If-Match": g.headers["etag"]})
    assert ok.status_code == 200
    d2 = g.json()["definition"]
    d2["bodies"][0]["mass"] = 10.0
    before = db_state(db_client)
    stale = db_client.put("/api/machines/1", json=d2, headers={"If-Match": g.headers["etag"]})
    assert stale.status_code == 412
    assert "stale" in stale.json()["message"] and '"1.2"' in stale.json()["message"]
    assert db_state(db_client) == before
    # only the strong comparison (RFC 9110 §13.1.1): the weak form of the current tag is
    # a false precondition, 412, and its message says why; nothing is written
    d["bodies"][0]["mass"] = 392.0
    before = db_state(db_client)
    weak = db_client.put("/api/machines/1", json=d, headers={"If-Match": 'W/"1.2"'})
    assert weak.status_code == 412 and weak.json()["detail"][0]["path"] == "If-Match"
    assert "weak ETag never matches" in weak.json()["message"]
    assert '"1.2"' in weak.json()["message"] and db_state(db_client) == before
    # a list matches when one of its strong tags does
    r = db_client.put("/api/machines/1", json=d, headers={"If-Match": 'W/"1.2", "1.0", "1.2"'})
    assert r.status_code == 200 and r.json()["revision"] == 3
    d["bodies"][0]["mass"] = 393.0
    r = db_client.put("/api/machines/1", json=d, headers={"If-Match": "*"})
    assert r.status_code == 200 and r.json()["revision"] == 4


def test_fd3_through_the_api_equals_the_core(client):
    core = json.loads(json.dumps(modal_analysis(load_preset("fd3")).to_dict()))
    assert client.post("/api/machines/1/modal", json={}).json() == core
    paper = modal_analysis(load_preset("fd3"), method="paper", modes=6).to_dict()
    got = client.post("/api/machines/1/modal", json={"method": "paper", "modes": 6}).json()
    assert got == json.loads(json.dumps(paper))
    inline = client.post("/api/analysis/modal", json={"machine": preset_dict("fd3")}).json()
    assert inline == core


def test_modal_without_body(client):
    r = client.post("/api/machines/1/modal")
    assert r.status_code == 200 and r.json()["rigid_body_modes"] == 2


def test_cache_hit_on_repeated_analysis(db_client, monkeypatch):
    first = db_client.post("/api/machines/1/modal", json={"modes": 10})
    assert count(db_client, "analysis_cache") == 1

    def boom(*args, **kwargs):
        raise AssertionError("computed again: cache missed")

    monkeypatch.setattr(workers, "execute", boom)  # every computation goes through it
    second = db_client.post("/api/machines/1/modal", json={"modes": 10})
    assert second.content == first.content
    assert count(db_client, "analysis_cache") == 1
    monkeypatch.undo()
    db_client.post("/api/machines/1/modal", json={"modes": 9})  # another request, another entry
    assert count(db_client, "analysis_cache") == 2


def test_response_endpoint_and_cache(client):
    body = {"initial": {"frame.x": 1e-3}, "initial_velocity": {"spindle.rz": 10.0},
            "t_end": 1.0, "samples": 101}  # fmt: skip
    r = client.post("/api/machines/1/response", json=body)
    doc = r.json()
    assert set(doc) == {"t", "dof_labels", "q", "v"} and len(doc["t"]) == 101
    assert doc["q"]["spindle.rz"][-1] == pytest.approx(10.0)
    assert client.post("/api/machines/1/response", json=body).content == r.content
    assert count(client, "analysis_cache") == 1


def test_inline_analysis_stores_nothing(db_client):
    before = db_state(db_client)
    r = db_client.post("/api/analysis/modal", json={"machine": _definition("inline"), "modes": 4})
    assert r.status_code == 200 and len(r.json()["modes"]) == 4
    r = db_client.post(
        "/api/analysis/response",
        json={"machine": _definition("inline"), "initial": {"frame.z": 1e-3}, "t_end": 0.5,
              "samples": 51},
    )  # fmt: skip
    assert r.status_code == 200 and len(r.json()["t"]) == 51
    assert db_state(db_client) == before


def test_snapshots_store_their_results(db_client):
    baseline = db_client.post("/api/machines/1/modal", json={}).json()
    r = db_client.post(
        "/api/machines/1/snapshots",
        json={"label": "worn isolators", "taken_at": "2026-06-01T10:00:00Z",
              "condition": {f"isolator-{i}": {"stiffness": 0.6} for i in range(1, 5)},
              "notes": "rubber hardened", "measured": {"frame.z": [0.1, 0.2]}},
    )  # fmt: skip
    assert r.status_code == 201
    snap = r.json()
    assert r.headers["location"] == f"/api/snapshots/{snap['id']}"
    assert snap["revision"] == 1 and snap["measured"] == {"frame.z": [0.1, 0.2]}
    assert snap["taken_at"].startswith("2026-06-01T10:00:00")
    # softer isolators: every isolation mode (3–8) drops by about √0.6
    for m0, m1 in zip(baseline["modes"][2:8], snap["results"]["modes"][2:8], strict=True):
        assert m1["frequency_hz"] < m0["frequency_hz"]
    assert snap["results"]["modes"][4]["frequency_hz"] == pytest.approx(
        baseline["modes"][4]["frequency_hz"] * 0.6**0.5, rel=0.02
    )
    got = db_client.get(f"/api/snapshots/{snap['id']}").json()
    assert got["results"] == snap["results"] and got["condition"] == snap["condition"]
    # a loose bearing, one axis only
    r2 = db_client.post(
        "/api/machines/1/snapshots",
        json={
            "label": "loose bearing",
            "condition": {"spindle-bearing-1": {"stiffness": [0.2, 1, 1]}},
        },
    )
    assert r2.status_code == 201
    listed = db_client.get("/api/machines/1/snapshots").json()
    assert [s["label"] for s in listed] == ["worn isolators", "loose bearing"]
    assert "results" not in listed[0]
    assert db_client.delete(f"/api/snapshots/{snap['id']}").status_code == 204
    assert db_client.get(f"/api/snapshots/{snap['id']}").status_code == 404
    assert len(db_client.get("/api/machines/1/snapshots").json()) == 1


def test_deleting_a_machine_deletes_its_snapshots(db_client):
    mid = db_client.post("/api/machines", json=_definition()).json()["id"]
    db_client.post(f"/api/machines/{mid}/snapshots", json={"label": "x"})
    assert count(db_client, "snapshots") == 1
    db_client.delete(f"/api/machines/{mid}")
    assert count(db_client, "snapshots") == 0


@pytest.mark.parametrize(
    ("path", "axis_titles"),
    [
        ("frequencies", ["mode number", "natural frequency, Hz", "damping ratio, %"]),
        ("mode?index=5", ["x, m", "y, m", "z, m"]),
        ("mode?index=1&method=paper&scale=2", ["x, m", "y, m", "z, m"]),
        ("response?initial=frame.x=0.001&initial_velocity=frame.rz=0.01&t_end=1&samples=201",
         ["time, s", "displacement, m", "rotation, rad"]),
        ("response?initial=frame.x=0.001&t_end=0.5&samples=51&dofs=frame.x&quantity=v",
         ["time, s", "velocity, m/s", "angular velocity, rad/s"]),
        ("snapshots", ["taken at (UTC)", "natural frequency, Hz"]),
        ("energy?index=9", ["body", "kinetic energy share, %"]),
        ("compare?a=1&b=2", ["mode (a", "frequency shift, %"]),
        ("compare?a=2", ["mode (a", "frequency shift, %", "baseline"]),
        ("mac?a=1&b=2", ["mode of 'now'", "mode of 'worn'"]),
        (
            "trend",
            ["taken at (UTC)", "natural frequency shift from baseline, %", "damping ratio, %"],
        ),
        ("response?initial=frame.z=0.001&t_end=1&samples=101&envelope=true",
         ["time, s", "displacement, m", "envelope of the dominant mode"]),
    ],
)  # fmt: skip
def test_charts_are_plotly_figures_with_units(client, path, axis_titles):
    client.post("/api/machines/1/snapshots", json={"label": "now"})
    worn = {"label": "worn", "condition": {"isolator-1": {"stiffness": 0.5}}}
    client.post("/api/machines/1/snapshots", json=worn)
    r = client.get(f"/api/machines/1/charts/{path}")
    assert r.status_code == 200, r.text
    assert "bdata" not in r.text  # plain JSON arrays, readable by any client
    fig = r.json()
    assert set(fig) >= {"data", "layout"} and isinstance(fig["data"], list) and fig["data"]
    text = json.dumps(fig["layout"])
    for title in axis_titles:
        assert title in text


def test_mode_chart_draws_bodies_and_elements(client):
    fig = client.get("/api/machines/1/charts/mode?index=3").json()
    names = [t["name"] for t in fig["data"]]
    assert names == ["bodies at rest", "elements at rest", "bodies, displaced", "body edges",
                     "elements, displaced", "body names", "measurement points (node)",
                     "floor"]  # fmt: skip
    # animated over one period: the displaced traces move from frame to frame
    assert len(fig["frames"]) == 24
    assert fig["frames"][0]["data"][0]["x"] != fig["frames"][6]["data"][0]["x"]
    assert fig["frames"][0]["traces"] == [2, 3, 4, 5, 6]
    assert "updatemenus" not in fig["layout"]  # one set of controls: the page's
    still = client.get("/api/machines/1/charts/mode?index=3&frames=0").json()
    assert "frames" not in still or not still["frames"]
    boxes = fig["data"][2]
    assert len(boxes["x"]) == 3 * 8 and len(boxes["i"]) == 3 * 12  # a box per body
    assert len(fig["data"][3]["x"]) == 3 * 12 * 3  # the boxes' edges
    assert fig["data"][5]["text"] == ["frame", "spindle", "rotor"]
    lines = fig["data"][4]
    assert len(lines["x"]) == 3 * 8  # two points and a break per element
    assert "mode 3" in fig["layout"]["title"]["text"]


def test_static_page_plotly_and_docs(client):
    r = client.get("/")
    assert r.status_code == 200 and "<html" in r.text and "/plotly.min.js" in r.text
    js = client.get("/vendor/plotly.min.js")
    assert js.status_code == 200 and js.headers["content-type"].startswith("text/javascript")
    assert len(js.content) > 1_000_000  # the full bundle, served locally
    assert client.get("/static/js/main.js").status_code == 200
    assert client.get("/docs").status_code == 200


def test_openapi_has_examples_for_each_request_body(client):
    spec = client.get("/openapi.json").json()
    schemas = spec["components"]["schemas"]
    for name in ("MachineDefinition", "ModalRequest", "ResponseRequest", "InlineModalRequest",
                 "InlineResponseRequest", "SnapshotCreate"):  # fmt: skip
        assert schemas[name].get("examples"), name
    assert schemas["MachineDefinition"]["examples"][0]["name"] == "FD-3"
    for path, ops in spec["paths"].items():
        for method, op in ops.items():
            if "requestBody" in op:
                body = json.dumps(op["requestBody"])
                # a documented model (with its examples) or an inline example
                assert "#/components/schemas/" in body or '"example"' in body, (method, path)
