"""The cached-hit layer (app/api/hits.py): a repeated analysis is answered before the
routes, byte for byte as the route answers it, and every other request (a miss, a refused
key or cookie, a bad body, an unknown machine, a key due its last-used stamp) reaches the
routes, which answer it as before."""

import pytest
from fastapi.testclient import TestClient
from sqlalchemy.exc import OperationalError

from app.api import hits
from tests.conftest import bearer, make_client, new_key

MODAL = "/api/machines/1/modal"
RESPONSE = "/api/machines/1/response"
RESPONSE_BODY = {"initial": {"frame.x": 0.001}, "t_end": 0.5, "samples": 51}


@pytest.fixture
def served(monkeypatch) -> list[bool]:
    """Whether the layer answered each analysis request it looked at (True: a hit it
    served; False: it passed the request on to the routes)."""
    seen: list[bool] = []
    original = hits.CachedHits._hit

    async def spy(self, *args):
        text = await original(self, *args)
        seen.append(text is not None)
        return text

    monkeypatch.setattr(hits.CachedHits, "_hit", spy)
    return seen


@pytest.fixture
def client(tmp_path):
    with make_client(tmp_path) as c:
        yield c


@pytest.mark.parametrize(
    ("path", "body"), [(MODAL, {"method": "exact"}), (RESPONSE, RESPONSE_BODY)]
)
def test_a_repeat_is_served_by_the_layer_exactly_as_the_route_answered(client, served, path, body):
    first = client.post(path, json=body)
    again = client.post(path, json=body)
    assert first.status_code == again.status_code == 200
    assert served == [False, True]  # the miss went to the route, the repeat did not
    assert again.content == first.content
    assert again.headers["content-type"] == first.headers["content-type"] == "application/json"
    assert again.headers["content-length"] == first.headers["content-length"]
    for header in ("content-security-policy", "x-content-type-options", "server-timing"):
        assert header in again.headers  # the outer middleware still wraps a hit


def test_an_empty_body_is_the_default_request_on_both_paths(client, served):
    default = client.post(MODAL, json={"method": "exact"})
    empty = client.post(MODAL, content=b"", headers={"content-type": "application/json"})
    assert empty.status_code == 200 and empty.content == default.content
    assert served == [False, True]


def test_an_edit_is_never_answered_from_the_old_revision(client, served):
    before = client.post(MODAL, json={}).json()
    definition = client.get("/api/machines/1").json()["definition"]
    definition["bodies"][0]["mass"] *= 2
    etag = client.get("/api/machines/1").headers["etag"]
    edited = client.put("/api/machines/1", json=definition, headers={"If-Match": etag})
    assert edited.status_code == 200, edited.text
    after = client.post(MODAL, json={})
    assert after.status_code == 200
    assert served == [False, False]  # the new revision's first request is a miss
    assert after.json()["modes"] != before["modes"]


@pytest.mark.parametrize(
    ("body", "status", "path"),
    [
        ({"method": "nope"}, 422, "method"),
        ({"method": "exact", "extra": 1}, 422, "extra"),
        ({"revision": 999}, 404, "revision"),
    ],
)
def test_a_bad_request_after_a_hit_gets_the_routes_error(client, served, body, status, path):
    client.post(MODAL, json={})
    r = client.post(MODAL, json=body)
    assert r.status_code == status
    assert path in r.text
    assert served[-1] is False


def test_an_unknown_machine_is_the_routes_404(client, served):
    r = client.post("/api/machines/999/modal", json={})
    assert r.status_code == 404 and "machine 999" in r.json()["message"]
    assert served == [False]


def test_a_revoked_key_is_refused_even_for_a_cached_answer(client, served):
    key = client.post("/api/keys", json={"name": "poller", "role": "viewer"}).json()
    poller = TestClient(client.app, headers=bearer(key["key"]))
    assert poller.post(MODAL, json={}).status_code == 200
    assert poller.post(MODAL, json={}).status_code == 200
    assert served[-1] is True
    assert client.delete(f"/api/keys/{key['id']}").status_code == 204
    refused = poller.post(MODAL, json={})
    assert refused.status_code == 401 and refused.headers["www-authenticate"] == "Bearer"
    assert served[-1] is False
    anonymous = TestClient(client.app).post(MODAL, json={})
    assert anonymous.status_code == 401
    wrong = TestClient(client.app, headers={"Authorization": "Basic eDp5"}).post(MODAL, json={})
    assert wrong.status_code == 401 and "Bearer scheme" in wrong.json()["message"]


def test_a_browser_session_needs_its_csrf_token_for_a_cached_answer(client, served):
    client.post(MODAL, json={})
    browser = TestClient(client.app)
    login = browser.post(
        "/login",
        data={"key": new_key(client, "viewer")},
        headers={"Sec-Fetch-Site": "same-origin"},
        follow_redirects=False,
    )
    assert login.status_code == 303
    refused = browser.post(MODAL, json={})
    assert refused.status_code == 403 and "X-CSRF-Token" in refused.json()["message"]
    token = browser.cookies["mv_csrf"]
    for _ in range(2):  # the first use stamps the key (the routes), the second is served
        ok = browser.post(MODAL, json={}, headers={"X-CSRF-Token": token})
        assert ok.status_code == 200
    assert served[-3:] == [False, False, True]


def test_a_key_due_its_last_used_stamp_goes_to_the_routes_which_write_it(tmp_path, served):
    with make_client(tmp_path, key_last_used_resolution_s=0) as client:
        client.post(MODAL, json={})
        key = client.post("/api/keys", json={"name": "poller", "role": "viewer"}).json()
        poller = TestClient(client.app, headers=bearer(key["key"]))
        stamps = set()
        for _ in range(2):
            assert poller.post(MODAL, json={}).status_code == 200
            listed = {k["id"]: k for k in client.get("/api/keys").json()}
            stamps.add(listed[key["id"]]["last_used_at"])
        assert len(stamps) == 2 and None not in stamps
        assert served[-2:] == [False, False]


def test_another_content_type_or_a_large_body_goes_to_the_routes(client, served):
    first = client.post(MODAL, json={})
    text = client.post(MODAL, content=b"{}", headers={"content-type": "text/plain"})
    assert text.status_code == 422  # the route's own answer to a body that is not JSON
    padded = b"{" + b" " * (hits.MAX_BODY + 10) + b"}"
    big = client.post(MODAL, content=padded, headers={"content-type": "application/json"})
    assert big.status_code == 200 and big.content == first.content
    assert served == [False]  # neither was looked at: the first request's miss only


def test_a_failure_in_the_layer_leaves_the_answer_to_the_routes(client, served, monkeypatch):
    first = client.post(MODAL, json={})

    def down(*_args):
        raise OperationalError("SELECT", {}, Exception("database is locked"))

    monkeypatch.setattr(hits, "in_session", down)
    again = client.post(MODAL, json={})
    assert again.status_code == 200 and again.content == first.content
    assert served == [False, False]


async def _chunks(messages):
    async def receive():
        return messages.pop(0) if messages else {"type": "http.disconnect"}

    return receive


@pytest.mark.anyio
async def test_a_body_in_chunks_reaches_the_app_whole_and_in_order():
    seen = []

    async def app(scope, receive, send):
        while True:
            m = await receive()
            seen.append(m)
            if not m.get("more_body"):
                return

    parts = [b"x" * 40_000, b"y" * 40_000, b"z"]
    messages = [
        {"type": "http.request", "body": p, "more_body": i < 2} for i, p in enumerate(parts)
    ]
    scope = {
        "type": "http",
        "method": "POST",
        "path": MODAL,
        "headers": [(b"content-type", b"application/json")],
    }
    await hits.CachedHits(app)(scope, await _chunks(list(messages)), None)
    assert b"".join(m["body"] for m in seen) == b"".join(parts)
    assert [m.get("more_body") for m in seen] == [True, True, False]


def test_the_routes_it_serves_exist_and_need_the_viewer_role_it_checks(client):
    """The layer's paths are the routes' own, and their declared role is the one it
    checks (viewer): a change of either in app/api/machines.py fails here."""
    operations = client.get("/openapi.json").json()["paths"]
    for route in hits.ROUTES:
        op = operations[route.path.replace(":int", "")]["post"]
        roles = {s for requirement in op["security"] for v in requirement.values() for s in v}
        assert roles == {"viewer"}, (route.path, roles)
