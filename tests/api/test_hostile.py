"""Hostile input of the campaign: each a 4xx naming the field, never a 500, nothing written;
races and half-done work (a delete during a snapshot, identify with save_as)."""

import copy
import json

import pytest

from app.dynamics import preset_dict
from app.errors import NotFound
from app.services import compute
from app.services import condition as condition_service
from app.services import snapshots as snapshot_service
from tests.api_helpers import count, db_state
from tests.conftest import make_client


def _fd3(path=None, value=None, name="hostile"):
    d = copy.deepcopy(preset_dict("fd3"))
    d["name"] = name
    if path:
        target = d
        for key in path[:-1]:
            target = target[key]
        target[path[-1]] = value
    return d


def _refused(client, method, url, field, rule="", **kw):
    """A 422 whose detail names ``field`` (and ``rule``), with the database unchanged."""
    before = db_state(client)
    r = client.request(method, url, **kw)
    assert r.status_code == 422, r.text[:500]
    body = r.json()
    assert set(body) == {"error", "message", "detail"}
    assert any(d["path"] == field and rule in d["rule"] for d in body["detail"]), body
    assert db_state(client) == before
    return body


def _nested(depth):
    value: object = 1.0
    for _ in range(depth):
        value = {"a": value}
    return value


def test_deeply_nested_measured_is_refused_and_nothing_stored(client):
    """Measured JSON nested 500 deep: a 422 for the field (it was stored, and GET of the
    snapshot was a 500 forever)."""
    _refused(client, "POST", "/api/machines/1/snapshots", "measured", "nested deeper than 16",
             json={"label": "deep", "measured": _nested(500)})  # fmt: skip
    ok = client.post("/api/machines/1/snapshots", json={"label": "ok", "measured": _nested(10)})
    assert ok.status_code == 201
    assert client.get(f"/api/snapshots/{ok.json()['id']}").status_code == 200
    _refused(client, "PUT", f"/api/snapshots/{ok.json()['id']}/measured", "body",
             "nested deeper than 16", json={"frequencies_hz": [4.5], "note": _nested(100)})  # fmt: skip


@pytest.mark.parametrize(
    "raw",
    [b'{"label": "n", "measured": {"frequencies_hz": [NaN]}}',
     b'{"label": "n", "measured": {"x": Infinity}}',
     b'{"label": "n", "measured": [1, -Infinity]}'],
)  # fmt: skip
def test_nan_in_measured_json_is_refused(client, raw):
    r = client.post("/api/machines/1/snapshots", content=raw,
                    headers={"content-type": "application/json"})  # fmt: skip
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["path"].startswith("measured")
    assert count(client, "snapshots") == 0


def test_nan_in_put_measured_is_refused(client):
    snap = client.post("/api/machines/1/snapshots", json={"label": "s"}).json()
    _refused(client, "PUT", f"/api/snapshots/{snap['id']}/measured", "body", "NaN",
             content=b'{"frequencies_hz": [4.5, NaN]}',
             headers={"content-type": "application/json"})  # fmt: skip


IDENTITY = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]


@pytest.mark.parametrize(
    ("path", "value", "field", "rule"),
    [
        (["bodies", 0, "inertia"], [[1e308, 0, 0], [0, 1e308, 0], [0, 0, 1e308]],
         "bodies[0].inertia", "plausible inertia"),
        (["bodies", 0, "inertia"], [[1e-30, 0, 0], [0, 1e-30, 0], [0, 0, 1e-30]],
         "bodies[0].inertia", "plausible inertia"),
        (["bodies", 0, "mass"], 5e-324, "bodies[0].mass", "plausible mass"),
        (["bodies", 0, "mass"], 1e300, "bodies[0].mass", "plausible mass"),
        (["bodies", 1, "position"], [0.0, 1e200, 0.0], "bodies[1].position", "plausible coordinate"),
        (["elements", 0, "point_a"], [1e200, 0.0, 0.0], "elements[0].point_a", "plausible coordinate"),
        (["elements", 0, "stiffness"], [1e308, 1e5, 1e5], "elements[0].stiffness", "plausible stiffness"),
        (["elements", 0, "damping"], [1e300, 0, 0], "elements[0].damping", "plausible damping"),
        (["rotors", 0, "speed_rpm"], {"min": 0, "max": 1e308, "nominal": 1000},
         "rotors[0].speed_rpm", "plausible speed_rpm"),
        (["rotors", 0, "unbalance_kg_m"], 1e200, "rotors[0].unbalance_kg_m", "plausible unbalance"),
        (["rotors", 1, "orders"], [1.0, 1e9], "rotors[1].orders", "plausible order"),
        (["rotors", 1, "tied_to", "ratio"], 1e-200, "rotors[1].tied_to.ratio", "plausible ratio"),
    ],
)  # fmt: skip
def test_extreme_finite_numbers_are_refused(client, path, value, field, rule):
    """Finite but extreme numbers (the campaign's 1e308, 5e-324, 1e200): a named
    plausibility rule, for a stored machine, an edit and an inline analysis."""
    bad = _fd3(path, value)
    _refused(client, "POST", "/api/machines", field, rule, json=bad)
    _refused(client, "PUT", "/api/machines/1", field, rule, json=bad,
             headers={"If-Match": '"1.1"'})  # fmt: skip
    _refused(client, "POST", "/api/analysis/modal", f"machine.{field}", rule,
             json={"machine": bad})  # fmt: skip


def test_plausible_extremes_are_accepted(client):
    """The counterpart at the edges of the ranges: accepted and analysed."""
    d = _fd3(["bodies", 0, "mass"], 1e6)
    d["elements"][0]["stiffness"] = [1e12, 1e12, 1e12]
    r = client.post("/api/analysis/modal", json={"machine": d})
    assert r.status_code == 200, r.text[:500]
    assert all(m["frequency_hz"] >= 0 for m in r.json()["modes"])


@pytest.mark.parametrize(
    ("url", "body", "field", "rule"),
    [
        ("/api/machines/1/harmonic",
         {"frequency_hz": 1e-200, "loads": [{"body": "spindle", "force": [1, 0, 0]}],
          "outputs": [{"body": "frame"}]}, "frequency_hz", "plausible frequency_hz"),
        ("/api/machines/1/harmonic",
         {"frequency_hz": 50, "loads": [{"body": "spindle", "force": [1e300, 0, 0]}],
          "outputs": [{"body": "frame"}]}, "loads[0].force[0]", "less than or equal"),
        ("/api/machines/1/harmonic",
         {"frequency_hz": 50, "loads": [{"body": "spindle", "point": [0, 0, 1e200]}],
          "outputs": [{"body": "frame"}]}, "loads[0].point[2]", "less than or equal"),
        ("/api/machines/1/harmonic",
         {"frequency_hz": 50, "speed_rpm": 1e308, "loads": [{"body": "spindle"}],
          "outputs": [{"body": "frame"}]}, "speed_rpm", "less than or equal"),
        ("/api/machines/1/frf",
         {"input": {"body": "spindle", "direction": "x"}, "outputs": [{"body": "frame", "direction": "x"}],
          "f_min_hz": 1e-200}, "f_min_hz", "plausible frequency_hz"),
        ("/api/machines/1/campbell", {"speeds": 10, "max_frequency_hz": 1e300},
         "max_frequency_hz", "plausible frequency_hz"),
        ("/api/machines/1/response", {"t_end": 1, "samples": 10, "initial": {"frame.x": 1e200}},
         "initial.frame.x", "less than or equal"),
        ("/api/machines/1/snapshots", {"label": "x", "condition": {"isolator-1": {"stiffness": 1e300}}},
         "condition.isolator-1.stiffness", "plausible factor"),
        ("/api/machines/1/identify", {"measured": {"frequencies_hz": [4.5]}, "damping": 0},
         "damping", "valid boolean"),
    ],
)  # fmt: skip
def test_extreme_request_numbers_are_refused(client, url, body, field, rule):
    _refused(client, "POST", url, field, rule, json=body)


@pytest.mark.parametrize(
    ("name", "rule"),
    [("FD\x00-3", "U+0000"), ("FD\u200b-3", "U+200B"), ("FD\u202e-3", "U+202E"),
     ("FD\ufeff3", "U+FEFF"), ("FD\x1b[31m", "U+001B"), ("FD\u2028x", "U+2028")],
)  # fmt: skip
def test_control_and_invisible_characters_in_names(client, name, rule):
    _refused(client, "POST", "/api/machines", "name", rule, json=_fd3(name=name))
    bad = _fd3()
    bad["bodies"][0]["name"] = name
    _refused(client, "POST", "/api/machines", "bodies[0].name", rule, json=bad)
    _refused(client, "POST", "/api/machines/1/snapshots", "label", rule, json={"label": name})


def test_names_are_nfc_normalised(client):
    """'é' as e + combining acute is stored as the one code point: one name, one machine."""
    decomposed, composed = "Fräse e\u0301", "Fräse \u00e9"
    r = client.post("/api/machines", json=_fd3(name=decomposed))
    assert r.status_code == 201 and r.json()["name"] == composed
    again = client.post("/api/machines", json=_fd3(name=composed))
    assert again.status_code == 409


def test_description_may_have_newlines_not_nul(client):
    assert (
        client.post("/api/machines", json=_fd3(name="a") | {"description": "x\ny\tz"}).status_code
        == 201
    )
    _refused(client, "POST", "/api/machines", "description", "U+0000",
             json=_fd3(name="b") | {"description": "x\x00y"})  # fmt: skip


def test_delete_racing_snapshot_creation_is_404(client, monkeypatch):
    """The machine is deleted while the snapshot's modes are computed: 404, no snapshot."""
    real = snapshot_service.exact_modal

    def delete_meanwhile(*args, **kwargs):
        results = real(*args, **kwargs)
        assert client.delete("/api/machines/1").status_code == 204
        return results

    monkeypatch.setattr(snapshot_service, "exact_modal", delete_meanwhile)
    r = client.post("/api/machines/1/snapshots", json={"label": "late"})
    assert r.status_code == 404, r.text
    assert "machine 1 not found" in r.json()["message"]
    assert count(client, "snapshots") == 0


def test_identify_with_save_as_is_all_or_nothing(client, monkeypatch):
    """The identified snapshot cannot be stored: the report is not stored either."""
    snap = client.post("/api/machines/1/snapshots", json={"label": "measured"}).json()
    put = client.put(f"/api/snapshots/{snap['id']}/measured",
                     json={"frequencies_hz": [4.5, 4.52, 10.9, 12.7, 20.2, 20.6]})  # fmt: skip
    assert put.status_code == 200
    before = db_state(client)

    def fail(*args, **kwargs):
        raise NotFound("machine 1 not found", "id")

    monkeypatch.setattr(condition_service, "insert_snapshot", fail)
    r = client.post("/api/machines/1/identify", json={"snapshot": snap["id"], "save_as": "id"})
    assert r.status_code == 404
    assert db_state(client) == before  # no report on the snapshot, no new snapshot
    monkeypatch.undo()
    ok = client.post("/api/machines/1/identify", json={"snapshot": snap["id"], "save_as": "id"})
    assert ok.status_code == 200, ok.text[:500]
    stored = client.get(f"/api/snapshots/{snap['id']}").json()["identification"]
    assert stored["saved_snapshot"] == ok.json()["saved_snapshot"]
    assert count(client, "snapshots") == 2


def test_core_value_errors_are_422(tmp_path, monkeypatch):
    """A ValueError of the core (e.g. tracking roots whose number changes with speed) is
    a 422 naming the analysis, never a 500 — in a worker or in the request's thread."""

    def degenerate(*args, **kwargs):
        raise ValueError("operands could not be broadcast together with shapes (16,) (14,)")

    assert compute.run("campbell", _fd3(), {"speeds": 5})[0] == "ok"
    monkeypatch.setattr(compute, "campbell", degenerate)
    status, message = compute.run("campbell", _fd3(), {"speeds": 5})
    assert status == "value_error" and "broadcast" in message
    with make_client(tmp_path, analysis_workers=0) as client:  # in-process: sees the patch
        r = client.post("/api/machines/1/campbell", json={"speeds": 5})
        assert r.status_code == 422, r.text
        assert "the campbell analysis is not defined for this input" in r.json()["message"]
        assert count(client, "analysis_cache") == 0


def test_json_bodies_are_one_json(client):
    """Every answer above is JSON in the project's format (the error handler's own output)."""
    r = client.post(
        "/api/machines", content=b"\xff\xfe", headers={"content-type": "application/json"}
    )
    assert r.status_code in (400, 422)
    assert set(json.loads(r.content)) == {"error", "message", "detail"}


def test_openapi_documents_what_the_service_answers(client):
    """The 422 body is the project's ErrorBody everywhere (not FastAPI's default), 428 is
    documented on the edit, damping is a strict boolean (0 is refused), and a wrong method
    is a 405 listing every allowed one."""
    doc = client.get("/openapi.json").json()
    text = json.dumps(doc)
    assert (
        "HTTPValidationError" not in text and "ValidationError" not in doc["components"]["schemas"]
    )
    for path, item in doc["paths"].items():
        for method, op in item.items():
            ref = op["responses"]["422"]["content"]["application/json"]["schema"]["$ref"]
            assert ref == "#/components/schemas/ErrorBody", (method, path)
    put = doc["paths"]["/api/machines/{machine_id}"]["put"]["responses"]
    assert {"412", "428"} <= set(put)
    r = client.put("/api/machines/1", json=preset_dict("fd3"))
    assert r.status_code == 428 and r.json()["detail"][0]["path"] == "If-Match"
    damping = doc["components"]["schemas"]["IdentifyRequest"]["properties"]["damping"]
    assert {"type": "boolean"} in damping["anyOf"]
    r = client.post(
        "/api/machines/1/identify", json={"measured": {"frequencies_hz": [4.5]}, "damping": 1}
    )
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "damping"
    r = client.request("PATCH", "/api/machines")
    assert r.status_code == 405 and r.headers["Allow"] == "GET, POST"
    r = client.get("/api/machines/1/charts/frf")  # a POST-only chart, not the GET charts' {kind}
    assert r.status_code == 405 and r.headers["Allow"] == "POST"
