"""Every error code with its message, a battery of malformed and hostile requests, the
configured limits — and the database unchanged after each."""

import copy
import json

import pytest

from app.dynamics import preset_dict
from tests.api_helpers import db_state
from tests.conftest import make_client


def _fd3(**changes) -> dict:
    d = copy.deepcopy(preset_dict("fd3"))
    d.update(changes)
    return d


def _broken(path: list, value) -> dict:
    d = _fd3(name="broken")
    target = d
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value
    return d


def _check(client, method, url, status, message, **kwargs):
    before = db_state(client)
    r = client.request(method, url, **kwargs)
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) == {"error", "message", "detail"}
    assert message in body["message"], body["message"]
    assert db_state(client) == before
    return body


def test_404s(client):
    _check(client, "GET", "/api/machines/42", 404, "id: machine 42 not found")
    _check(client, "PUT", "/api/machines/42", 404, "machine 42 not found",
           json=_fd3(), headers={"If-Match": '"42.1"'})  # fmt: skip
    _check(client, "DELETE", "/api/machines/42", 404, "machine 42 not found")
    _check(client, "POST", "/api/machines/42/modal", 404, "machine 42 not found", json={})
    _check(client, "GET", "/api/machines/1/revisions/9", 404,
           "revision: machine 1 has no revision 9 (latest is 1)")  # fmt: skip
    _check(client, "POST", "/api/machines/1/modal", 404, "no revision 3", json={"revision": 3})
    _check(client, "GET", "/api/snapshots/5", 404, "snapshot 5 not found")
    _check(client, "DELETE", "/api/snapshots/5", 404, "snapshot 5 not found")
    _check(client, "GET", "/api/machines/42/charts/frequencies", 404, "machine 42 not found")
    _check(client, "GET", "/api/nothing", 404, "Not Found")
    _check(client, "GET", "/api/machines/1/charts/compare?a=1&b=2", 404, "snapshot 1 not found")


def test_409_duplicate_name(client):
    _check(client, "POST", "/api/machines", 409,
           "name: a machine named 'FD-3' already exists (id 1)", json=_fd3())  # fmt: skip
    mid = client.post("/api/machines", json=_fd3(name="other")).json()["id"]
    _check(client, "PUT", f"/api/machines/{mid}", 409, "a machine named 'FD-3' already exists",
           json=_fd3(), headers={"If-Match": f'"{mid}.1"'})  # fmt: skip


def test_413_body_too_large(tmp_path):
    with make_client(tmp_path, max_request_bytes=10_000) as client:
        big = _fd3(description="x" * 20_000)
        _check(client, "POST", "/api/machines", 413,
               "exceeds the limit of 10000 bytes (MAX_REQUEST_BYTES)", json=big)  # fmt: skip

        def chunks():  # no Content-Length: counted as it streams
            for _ in range(20):
                yield b" " * 1000

        _check(client, "POST", "/api/analysis/modal", 413, "MAX_REQUEST_BYTES", content=chunks(),
               headers={"content-type": "application/json"})  # fmt: skip


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (["bodies", 1, "inertia"], [[1, 2, 0], [2, 1, 0], [0, 0, 1]],
         "bodies[1].inertia: not positive definite"),
        (["bodies", 0, "mass"], 0, "bodies[0].mass: must be > 0"),
        (["bodies", 0, "mass"], "heavy", "bodies[0].mass: Input should be a valid number"),
        (["bodies", 0, "mass"], True, "bodies[0].mass: Input should be a valid number"),
        (["bodies", 0, "inertia"], [[1, 0], [0, 1]], "bodies[0].inertia[0]: List should have at least 3"),
        (["elements", 0, "body_a"], "table", "elements[0].body_a: unknown body 'table'"),
        (["elements", 4, "body_b"], "frame", "elements[4].body_b: joins body 'frame' to itself"),
        (["elements", 2, "stiffness", 1], -5, "elements[2].stiffness[1]: must be >= 0"),
        (["elements", 1, "name"], "isolator-1", "elements[1].name: duplicate name 'isolator-1'"),
        (["bodies", 2, "name"], "", "bodies[2].name: String should have at least 1 character"),
        (["bodies", 2, "name"], "x" * 300, "bodies[2].name: String should have at most 200"),
        (["bodies", 0, "colour"], "red", "bodies[0].colour: Extra inputs are not permitted"),
        (["bodies"], [], "bodies: must contain at least one body"),
    ],
)  # fmt: skip
def test_422_names_the_field_and_rule(client, path, value, message):
    _check(client, "POST", "/api/machines", 422, message, json=_broken(path, value))
    # the same through PUT and inline analysis (paths prefixed by 'machine.')
    _check(client, "PUT", "/api/machines/1", 422, message, json=_broken(path, value),
           headers={"If-Match": '"1.1"'})  # fmt: skip
    _check(client, "POST", "/api/analysis/modal", 422, f"machine.{message}",
           json={"machine": _broken(path, value)})  # fmt: skip


@pytest.mark.parametrize(
    ("url", "body", "message"),
    [
        ("/api/machines/1/modal", {"method": "approximate"}, "method: Input should be 'exact' or 'paper'"),
        ("/api/machines/1/modal", {"modes": 0}, "modes: Input should be greater than or equal to 1"),
        ("/api/machines/1/modal", {"modes": 19}, "modes: must be between 1 and 18"),
        ("/api/machines/1/modal", {"modes": "3"}, "modes: Input should be a valid integer"),
        ("/api/machines/1/modal", {"revision": 10**30}, "revision: Input should be less than or equal"),
        ("/api/machines/1/modal", {"turbo": True}, "turbo: Extra inputs are not permitted"),
        ("/api/machines/1/response", {"t_end": 1, "samples": 10, "initial": {"frame.w": 1}},
         "initial[frame.w]: unknown DOF label"),
        ("/api/machines/1/response", {"t_end": 1, "samples": 1}, "samples: Input should be greater than or equal to 2"),
        ("/api/machines/1/response", {"t_end": -1, "samples": 10}, "t_end: Input should be greater than 0"),
        ("/api/machines/1/response", {"samples": 10}, "t_end: Field required"),
        ("/api/machines/1/response", {"t_end": 1e9, "samples": 10}, "t_end: must be ≤ 600.0 s (MAX_T_END)"),
        ("/api/machines/1/response", {"t_end": 1, "samples": 10**8},
         "samples: samples × DOF = 100000000 × 18 = 1800000000 exceeds the limit of 2000000 (MAX_RESPONSE_VALUES)"),
        ("/api/machines/1/snapshots", {"label": "x", "condition": {"isolator-9": {"stiffness": 0.5}}},
         "condition.isolator-9: unknown element"),
        ("/api/machines/1/snapshots", {"label": "x", "condition": {"isolator-1": {"stiffness": -0.5}}},
         "condition.isolator-1.stiffness: must be >= 0"),
        ("/api/machines/1/snapshots", {"label": "x", "condition": {"isolator-1": {"stifness": 0.5}}},
         "condition.isolator-1.stifness: Extra inputs are not permitted"),
        ("/api/machines/1/snapshots", {"condition": {}}, "label: Field required"),
        ("/api/machines/1/snapshots", {"label": "x", "taken_at": "yesterday"}, "taken_at: Input should be a valid datetime"),
        ("/api/machines/1/snapshots", {"label": "x", "revision": 2}, "machine 1 has no revision 2"),
    ],
)  # fmt: skip
def test_422_analysis_and_snapshot_requests(client, url, body, message):
    status = 404 if "no revision" in message else 422
    _check(client, "POST", url, status, message, json=body)


@pytest.mark.parametrize(
    ("query", "message"),
    [
        ("mode?index=40", "index: must be between 1 and 18"),
        ("mode?index=0", "index: Input should be greater than or equal to 1"),
        ("mode?scale=-1", "scale: Input should be greater than 0"),
        ("response?initial=frame.x", "initial[0]: 'frame.x': expected LABEL=NUMBER"),
        ("response?initial=frame.x=abc", "expected LABEL=NUMBER"),
        ("response?initial=frame.x=1&dofs=frame.q", "dofs: unknown DOF label(s): frame.q"),
        (
            "spectrum",
            "kind: Input should be 'frequencies', 'mode', 'energy', 'response', 'snapshots', 'compare', 'mac', 'trend' or 'identification'",
        ),
        ("compare", "a: required: a snapshot id of this machine"),
        ("mode?frames=500", "frames: Input should be less than or equal to 120"),
    ],
)
def test_422_chart_queries(client, query, message):
    _check(client, "GET", f"/api/machines/1/charts/{query}", 422, message)


def test_configured_limits_name_the_setting(tmp_path):
    with make_client(tmp_path, max_bodies=2, max_elements=5, max_dense_dof=6) as client:
        _check(client, "POST", "/api/machines", 422,
               "bodies: 3 bodies exceed the limit of 2 (MAX_BODIES)", json=_fd3(name="big"))  # fmt: skip
        small = _fd3(name="small")
        small["bodies"] = small["bodies"][:2]
        small["rotors"] = []
        small["measurement_points"] = [
            p for p in small["measurement_points"] if p["body"] in ("frame", "spindle")
        ]
        small["elements"] = small["elements"][:6]
        _check(client, "POST", "/api/analysis/modal", 422,
               "machine.elements: 6 elements exceed the limit of 5 (MAX_ELEMENTS)",
               json={"machine": small})  # fmt: skip
        small["elements"] = small["elements"][:5]
        _check(client, "POST", "/api/analysis/modal", 422,
               "modes: a machine of 12 DOF needs modes ≤ 4", json={"machine": small})  # fmt: skip
        assert (
            client.post("/api/analysis/modal", json={"machine": small, "modes": 4}).status_code
            == 200
        )


HOSTILE = [
    (b"", "request body required (a JSON object)"),
    (b"{not json", "invalid JSON"),
    (b"[1, 2, 3]", "request body must be a JSON object"),
    (b"null", "request body must be a JSON object"),
    (b'"FD-3"', "request body must be a JSON object"),
    (b"[" * 100_000 + b"]" * 100_000, ""),
    (b'{"name": "x", "bodies": [{"name": "b", "mass": 1e999, "inertia": [[1,0,0],[0,1,0],[0,0,1]]}]}',
     "bodies[0].mass: Input should be a finite number"),
    (b'{"name": "x", "bodies": [{"name": "b", "mass": NaN, "inertia": [[1,0,0],[0,1,0],[0,0,1]]}]}',
     "bodies[0].mass: Input should be a finite number"),
    (b'{"name": "x", "bodies": [{"name": "b", "mass": ' + b"9" * 5000 + b', "inertia": [[1,0,0],[0,1,0],[0,0,1]]}]}', ""),
    (b'{"name": "x", "bodies": "lots"}', "bodies: Input should be a valid list"),
    (b'{"name": {"$gt": ""}, "bodies": []}', "name: Input should be a valid string"),
    (b'{"name": "\\u0000\\ud800", "bodies": []}', ""),
    (json.dumps({"name": "x", "bodies": [{"name": "b", "mass": 1, "inertia": [[1, 0, 0]] * 3}] * 3000}).encode(),
     "MAX_BODIES"),
    (json.dumps({"name": "x' OR 1=1; DROP TABLE machines; --", "bodies": []}).encode(),
     "bodies: must contain at least one body"),
]  # fmt: skip


@pytest.mark.parametrize(("payload", "message"), HOSTILE, ids=range(len(HOSTILE)))
@pytest.mark.parametrize("url", ["/api/machines", "/api/analysis/modal", "/api/machines/1/modal",
                                 "/api/machines/1/snapshots", "/api/machines/1/response"])  # fmt: skip
def test_hostile_bodies_never_give_500(client, payload, message, url):
    before = db_state(client)
    r = client.post(url, content=payload, headers={"content-type": "application/json"})
    if url.endswith("/modal") and url != "/api/analysis/modal" and payload in (b"", b"null"):
        assert r.status_code == 200  # the modal request body is optional: defaults
        return
    assert r.status_code in (400, 413, 422), r.text
    body = r.json()
    assert body["error"] and body["message"] is not None
    if url == "/api/machines" and message:
        assert message in body["message"]
    assert db_state(client) == before


@pytest.mark.parametrize(
    "url",
    ["/api/machines/99999999999999999999999", "/api/machines/-1", "/api/machines/abc",
     "/api/machines/1/revisions/0", "/api/snapshots/1e3", "/api/machines/1/charts/mode?index=1e9",
     "/api/machines/1/charts/response?t_end=nan", "/api/machines/1/charts/response?samples=999999999999"],
)  # fmt: skip
def test_hostile_paths_and_queries(client, url):
    r = client.get(url)
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["path"]


def test_wrong_content_type_and_method(client):
    before = db_state(client)
    r = client.post("/api/machines", content=json.dumps(_fd3(name="x")),
                    headers={"content-type": "text/plain"})  # fmt: skip
    assert r.status_code == 422
    assert client.delete("/api/machines").status_code == 405
    assert db_state(client) == before
