"""Authentication, roles, browser sessions with CSRF, audit, and the hardening middleware."""

from __future__ import annotations

import hashlib
import logging
import os
import re
import sqlite3
import subprocess
import sys
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from app import admin, logs
from app.config import Settings
from app.db.models import ApiKeyRow, Base
from app.errors import Conflict
from app.main import create_app
from app.services import auth
from tests.conftest import bearer, make_client, new_key


@pytest.fixture
def client(db_client):
    """``db_client``: keys, sessions and sign-in tokens are rows, so every test here runs
    on both databases."""
    return db_client


RANK = {"viewer": 0, "engineer": 1, "admin": 2}
LOWER = {"engineer": "viewer", "admin": "engineer"}
KEY = re.compile(r"mvk_[A-Za-z0-9_-]{43}")  # 32 random bytes, URL-safe base64


def _operations(client: TestClient) -> list[tuple[str, str, dict]]:
    doc = client.get("/openapi.json").json()
    return [(m.upper(), p, op) for p, ops in doc["paths"].items() for m, op in ops.items()]


def _url(path: str) -> str:
    # an id that does not exist: an operation that lets the caller in answers 404 or 422
    return re.sub(r"\{[^}]+\}", "999999", path)


def test_every_operation_declares_a_role_and_refuses_no_key_and_a_lower_role(client):
    ops = _operations(client)
    assert len(ops) >= 36
    clients = {role: TestClient(client.app, headers=bearer(new_key(client, role))) for role in RANK}
    anonymous = TestClient(client.app)
    for method, path, op in ops:
        if path == "/api/health":
            assert "security" not in op
            continue
        security = op.get("security")
        assert security, f"{method} {path} declares no role"
        roles = {scope for requirement in security for scopes in requirement.values()
                 for scope in scopes}  # fmt: skip
        assert len(roles) == 1, (method, path, roles)
        role = roles.pop()
        assert f"**Role:** {role}" in op["description"], (method, path)
        assert {"401", "403"} <= set(op["responses"]), (method, path)
        url = _url(path)
        r = anonymous.request(method, url)
        assert r.status_code == 401, (method, path, r.status_code)
        assert r.json()["error"] == "unauthorized" and r.headers["www-authenticate"] == "Bearer"
        if role in LOWER:
            r = clients[LOWER[role]].request(method, url)
            assert r.status_code == 403, (method, path, r.status_code)
            assert role in r.json()["message"]
        # the declared role is enough (404/422 for the made-up id or the missing body)
        r = clients[role].request(method, url)
        assert r.status_code not in (401, 403), (method, path, r.status_code, r.text)


@pytest.mark.parametrize(
    ("method", "path", "role"),
    [
        ("GET", "/api/machines", "viewer"),
        ("POST", "/api/analysis/modal", "viewer"),
        ("POST", "/api/machines/{machine_id}/modal", "viewer"),
        ("POST", "/api/machines", "engineer"),
        ("PUT", "/api/machines/{machine_id}", "engineer"),
        ("POST", "/api/machines/{machine_id}/snapshots", "engineer"),
        ("PUT", "/api/snapshots/{snapshot_id}/measured", "engineer"),
        ("DELETE", "/api/machines/{machine_id}", "admin"),
        ("DELETE", "/api/snapshots/{snapshot_id}", "admin"),
        ("POST", "/api/keys", "admin"),
        ("GET", "/api/keys", "admin"),
    ],
)
def test_the_roles_of_the_issue(client, method, path, role):
    op = client.get("/openapi.json").json()["paths"][path][method.lower()]
    assert op["security"] == [{"bearer": [role]}, {"session": [role]}]


def test_an_anonymous_delete_of_fd3_is_refused(anonymous_client, client):
    assert anonymous_client.delete("/api/machines/1").status_code == 401
    assert client.get("/api/machines/1").status_code == 200


def test_health_is_public_and_says_only_ok(anonymous_client):
    r = anonymous_client.get("/api/health")
    assert r.status_code == 200 and r.json() == {"status": "ok", "database": "ok", "jobs": "ok"}


def test_a_bad_scheme_or_unknown_key_is_401(anonymous_client):
    for header in ("Basic dXNlcjpwYXNz", "Bearer mvk_not-a-key", "Bearer"):
        r = anonymous_client.get("/api/machines", headers={"Authorization": header})
        assert r.status_code == 401, header
        assert r.json()["detail"][0]["path"] == "Authorization"


def test_only_the_hash_of_a_key_is_stored(client):
    r = client.post("/api/keys", json={"name": "CMMS", "role": "engineer"})
    assert r.status_code == 201
    created = r.json()
    secret = created["key"]
    assert KEY.fullmatch(secret) and created["role"] == "engineer"
    assert secret.startswith(created["prefix"]) and len(created["prefix"]) < len(secret) // 4
    digest = hashlib.sha256(secret.encode()).hexdigest()
    with client.app.state.engine.connect() as db:
        row = db.execute(select(ApiKeyRow.key_hash).where(ApiKeyRow.id == created["id"])).one()
        assert row[0] == digest
        # not in any column of any table (SQLite and PostgreSQL)
        for table in Base.metadata.sorted_tables:
            for values in db.execute(select(table)):
                assert not any(secret in str(v) for v in values), table.name
    url = client.app.state.settings.database_url
    if url.startswith("sqlite:///"):  # nor anywhere in the database files (WAL included)
        path = url.removeprefix("sqlite:///")
        with sqlite3.connect(path) as raw:
            raw.execute("PRAGMA wal_checkpoint(FULL)")
        for f in Path(path).parent.glob(Path(path).name + "*"):
            assert secret.encode() not in f.read_bytes(), f
    assert "key" not in client.get("/api/keys").json()[-1]
    viewer = TestClient(client.app, headers=bearer(secret))
    assert viewer.get("/api/whoami").json()["name"] == "CMMS"


def test_a_revoked_key_is_refused_and_stays_listed(client):
    created = client.post("/api/keys", json={"name": "old CMMS", "role": "viewer"}).json()
    other = TestClient(client.app, headers=bearer(created["key"]))
    assert other.get("/api/machines").status_code == 200
    browser = TestClient(client.app)
    assert _post_login(browser, created["key"]).status_code == 303
    assert browser.get("/api/machines").status_code == 200
    assert client.delete(f"/api/keys/{created['id']}").status_code == 204
    assert other.get("/api/machines").status_code == 401
    assert browser.get("/api/machines").status_code == 401  # its sessions ended too
    listed = {k["id"]: k for k in client.get("/api/keys").json()}
    assert listed[created["id"]]["revoked_at"] is not None
    assert client.delete("/api/keys/999999").status_code == 404


def _admin_ids(client: TestClient) -> list[int]:
    """The active admin keys' ids (the local one aside)."""
    keys = client.get("/api/keys").json()
    return [k["id"] for k in keys if k["role"] == "admin" and not k["revoked_at"]
            and k["prefix"] != "(local)"]  # fmt: skip


def test_the_last_admin_key_cannot_be_revoked(client):
    """Before: DELETE of the only admin key answered 204 and locked every admin out."""
    me = client.get("/api/whoami").json()["key_id"]
    assert _admin_ids(client) == [me]
    r = client.delete(f"/api/keys/{me}?confirm=true")
    assert r.status_code == 409, r.text
    assert "last admin key" in r.json()["message"] and "create another" in r.json()["message"]
    assert client.get("/api/whoami").status_code == 200  # still active
    other = client.post("/api/keys", json={"name": "second admin", "role": "admin"}).json()
    assert client.delete(f"/api/keys/{me}?confirm=true").status_code == 204  # now it may go
    second = TestClient(client.app, headers=bearer(other["key"]))
    r = second.delete(f"/api/keys/{other['id']}?confirm=true")
    assert r.status_code == 409 and "last admin key" in r.json()["message"]
    assert _admin_ids(second) == [other["id"]]


def test_revoking_your_own_key_needs_confirm(client):
    """Before: an admin's DELETE of its own key went through without a word."""
    client.post("/api/keys", json={"name": "another admin", "role": "admin"})
    me = client.get("/api/whoami").json()["key_id"]
    for query in ("", "?confirm=false"):
        r = client.delete(f"/api/keys/{me}{query}")
        assert r.status_code == 409, r.text
        assert r.json()["detail"][0]["path"] == "confirm" and "confirm=true" in r.json()["message"]
    assert client.get("/api/whoami").status_code == 200
    r = client.delete(f"/api/keys/{me}?confirm=maybe")
    assert r.status_code == 422 and "confirm" in r.text
    assert client.delete(f"/api/keys/{me}?confirm=true").status_code == 204
    assert client.get("/api/whoami").status_code == 401


def _revoke_both_at_once(client: TestClient, ids: list[int]) -> list[str]:
    """Revoke each of ``ids`` on its own thread and session, released together: 'ok' or
    the Conflict's message for each."""
    barrier = threading.Barrier(len(ids))

    def revoke(key_id: int) -> str:
        session = client.app.state.session_factory()  # type: ignore[attr-defined]
        try:
            barrier.wait(timeout=30)
            auth.revoke_key(session, key_id)
            return "ok"
        except Conflict as err:
            return err.message
        finally:
            session.close()

    with ThreadPoolExecutor(len(ids)) as pool:
        return list(pool.map(revoke, ids))


def test_two_revocations_of_the_last_two_admins_at_once_leave_one(client):
    """The check and the revocation are one serialised transaction: of two revocations
    racing for the last two admin keys one wins and the other is refused, on SQLite and
    PostgreSQL (before: each saw the other admin still active, and both went)."""
    factory = client.app.state.session_factory

    def active_admins() -> list[int]:
        session = factory()
        try:
            keys = auth.list_keys(session)
            return sorted(k.id for k in keys if k.role == "admin" and not (k.revoked_at or k.local))
        finally:
            session.close()

    def add_admin(name: str) -> int:
        session = factory()
        try:
            return auth.create_key(session, name, "admin", "tests")[0].id
        finally:
            session.close()

    pair = [add_admin("A")]
    client.delete(f"/api/keys/{client.get('/api/whoami').json()['key_id']}?confirm=true")
    for round_ in range(4):  # each round: the last survivor and a new admin race
        pair.append(add_admin(f"B{round_}"))
        assert active_admins() == sorted(pair)
        outcomes = _revoke_both_at_once(client, pair)
        assert sorted(outcomes) == sorted(["ok", auth.LAST_ADMIN]), outcomes
        pair = [i for i, o in zip(pair, outcomes, strict=True) if o != "ok"]
        assert active_admins() == pair


BAD_KEY_REQUESTS = [
    {"name": "", "role": "viewer"},
    {"name": "a\x00b", "role": "viewer"},
    {"name": "x", "role": "root"},
    {"name": "x"},
]


@pytest.mark.parametrize("body", BAD_KEY_REQUESTS)
def test_a_bad_key_request_is_422_and_creates_nothing(client, body):
    before = len(client.get("/api/keys").json())
    r = client.post("/api/keys", json=body)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] in ("name", "role")
    assert len(client.get("/api/keys").json()) == before


def _last_used(client: TestClient, key_id: int) -> str | None:
    return {k["id"]: k for k in client.get("/api/keys").json()}[key_id]["last_used_at"]


def test_last_used_is_recorded_at_most_once_per_resolution(client):
    created = client.post("/api/keys", json={"name": "poller", "role": "viewer"}).json()
    assert _last_used(client, created["id"]) is None
    poller = TestClient(client.app, headers=bearer(created["key"]))
    poller.get("/api/machines")
    first = _last_used(client, created["id"])
    assert first is not None
    for _ in range(3):  # within the default 60 s: reads write nothing
        poller.get("/api/machines")
    assert _last_used(client, created["id"]) == first


def test_last_used_follows_each_use_without_throttling(tmp_path):
    with make_client(tmp_path, key_last_used_resolution_s=0) as client:
        created = client.post("/api/keys", json={"name": "poller", "role": "viewer"}).json()
        poller = TestClient(client.app, headers=bearer(created["key"]))
        seen = set()
        for _ in range(3):
            poller.get("/api/machines")
            seen.add(_last_used(client, created["id"]))
        assert len(seen) == 3  # one new timestamp a use


# ------------------------------------------------------------------------ command line


def _admin(db: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.admin", *args],
        env=os.environ | {"DATABASE_URL": f"sqlite:///{db}"},
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip


@pytest.mark.slow  # runs the CLI in processes of its own
def test_cli_creates_a_key_alone_on_stdout_lists_and_revokes_it(tmp_path):
    db = tmp_path / "new" / "cli.db"  # neither the folder nor the database exist yet
    out = _admin(db, "create-key", "--name", "CMMS", "--role", "engineer")
    assert out.returncode == 0, out.stderr
    assert KEY.fullmatch(out.stdout.removesuffix("\n")), repr(out.stdout)
    key = out.stdout.strip()
    listed = _admin(db, "list-keys")
    assert listed.returncode == 0 and "\tengineer\tCMMS\t" in listed.stdout
    assert key not in listed.stdout
    with make_client(tmp_path, database_url=f"sqlite:///{db}") as client:
        cmms = TestClient(client.app, headers=bearer(key))
        me = cmms.get("/api/whoami").json()
        assert (me["name"], me["role"]) == ("CMMS", "engineer")
        assert _admin(db, "revoke-key", str(me["key_id"])).returncode == 0
        assert cmms.get("/api/whoami").status_code == 401


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["create-key", "--name", "x", "--role", "root"], "invalid choice: 'root'"),
        (["create-key", "--role", "viewer"], "--name"),
        (["create-key", "--name", "", "--role", "viewer"], "printable"),
        (["revoke-key", "abc"], "not a key id"),
        (["make-coffee"], "invalid choice"),
    ],
)
def test_cli_bad_arguments_exit_2_with_a_message(capsys, args, message):
    # argparse refuses them before any database is opened: main in this process (the
    # tests around run `python -m app.admin` itself)
    with pytest.raises(SystemExit) as stop:
        admin.main(args)
    out = capsys.readouterr()
    assert stop.value.code == 2 and out.out == "" and message in out.err


def test_cli_refuses_the_last_admin_key_unless_told(tmp_path, monkeypatch, capsys):
    """admin.main in this process on the client's database: the last admin key is kept
    (exit 1, the reason on stderr) until --last-admin says otherwise."""
    with make_client(tmp_path) as client:
        me = str(client.get("/api/whoami").json()["key_id"])
        monkeypatch.setenv("DATABASE_URL", client.app.state.settings.database_url)
        assert admin.main(["revoke-key", me]) == 1
        assert "last admin key" in capsys.readouterr().err
        assert client.get("/api/whoami").status_code == 200
        assert admin.main(["revoke-key", me, "--last-admin"]) == 0
        assert client.get("/api/whoami").status_code == 401


@pytest.mark.slow  # runs the CLI in a process of its own
def test_cli_revoking_an_unknown_key_exits_1(tmp_path):
    out = _admin(tmp_path / "cli.db", "revoke-key", "42")
    assert out.returncode == 1 and "key 42 not found" in out.stderr


# --------------------------------------------------------------------- browser sessions


#: what a browser sends with the sign-in page's own POST
SAME_ORIGIN = {"Origin": "http://testserver"}


def _post_login(browser: TestClient, key: str, headers: dict[str, str] | None = None):
    """The sign-in page's POST (the key in the form body) from ``browser``."""
    sent = SAME_ORIGIN if headers is None else headers
    return browser.post("/login", data={"key": key}, headers=sent, follow_redirects=False)


def _signed_in(client: TestClient, role: auth.Role = "engineer", name: str = "Ann"):
    browser = TestClient(client.app)
    r = _post_login(browser, new_key(client, role, name))
    assert r.status_code == 303
    return browser, r


def test_login_sets_httponly_samesite_strict_cookies_and_redirects(client):
    _, r = _signed_in(client)
    assert r.headers["location"] == "/" and r.headers["cache-control"] == "no-store"
    cookies = {c.split("=", 1)[0]: c.lower() for c in r.headers.get_list("set-cookie")}
    session, csrf = cookies["mv_session"], cookies["mv_csrf"]
    for c in (session, csrf):
        assert "samesite=strict" in c and "path=/" in c and "max-age=43200" in c
    assert "httponly" in session and "httponly" not in csrf  # the page reads the CSRF cookie
    assert "secure" not in session  # COOKIE_SECURE off by default (plain http on localhost)


def test_secure_cookies_when_configured(tmp_path):
    with make_client(tmp_path, cookie_secure=True) as client:
        _, r = _signed_in(client)
        assert all("; secure" in c.lower() for c in r.headers.get_list("set-cookie"))


def test_login_without_a_key_shows_the_form_and_a_bad_key_says_so(anonymous_client):
    form = anonymous_client.get("/login")
    assert form.status_code == 200 and '<form method="post" action="/login">' in form.text
    assert 'method="get"' not in form.text  # the form never puts the key in a URL
    assert 'id="login-error" hidden' in form.text and 'id="login-confirm" hidden' in form.text
    for bad in (
        anonymous_client.get("/login?key=mvk_wrong", follow_redirects=False),
        _post_login(anonymous_client, "mvk_wrong"),
    ):
        assert bad.status_code == 401 and 'id="login-error"' in bad.text
        assert 'id="login-error" hidden' not in bad.text and "set-cookie" not in bad.headers
        assert 'id="login-confirm" hidden' in bad.text  # no holder named
    r = anonymous_client.post("/login", data={}, headers=SAME_ORIGIN)
    assert r.status_code == 422 and r.json()["detail"][0]["path"] == "key"


def test_a_sign_in_link_shows_whose_key_it_is_and_signs_nothing_in(client):
    """Before: GET /login?key=KEY set the session at once, so any page could sign a
    visitor's browser into the attacker's key (an <img> or a link was enough)."""
    key = new_key(client, "engineer", "Ann <b>&</b>")
    browser = TestClient(client.app)
    r = browser.get(f"/login?key={key}", follow_redirects=False)
    assert r.status_code == 200 and "set-cookie" not in r.headers
    assert r.headers["cache-control"] == "no-store"
    assert 'id="login-confirm"' in r.text and 'id="login-confirm" hidden' not in r.text
    assert "Ann &lt;b&gt;&amp;&lt;/b&gt;" in r.text and "<b>&</b>" not in r.text  # escaped
    assert '<strong id="login-role">engineer</strong>' in r.text
    assert f'name="key" value="{key}"' in r.text and '<button type="submit"' in r.text
    assert "<script>" not in r.text  # the CSP refuses inline script: login.js drops the query
    assert re.search(r'<script type="module" src="/static/[0-9a-f]{12}/js/login.js">', r.text)
    assert browser.get("/api/whoami").status_code == 401  # not signed in
    assert _post_login(browser, key).status_code == 303  # the page's button
    assert browser.get("/api/whoami").json()["name"] == "Ann <b>&</b>"


@pytest.mark.parametrize(
    "headers",
    [
        {},  # neither header: not the sign-in page of a browser
        {"Origin": "http://attacker.example"},
        {"Origin": "null"},
        {"Origin": "http://testserver.attacker.example"},
        {"Sec-Fetch-Site": "cross-site", "Origin": "http://attacker.example"},
        {"Sec-Fetch-Site": "same-site"},
    ],
)
def test_a_cross_site_sign_in_post_is_refused(client, headers):
    key = new_key(client, "viewer", "victim's key")
    browser = TestClient(client.app)
    r = _post_login(browser, key, headers)
    assert r.status_code == 403, r.text
    assert r.json()["detail"][0]["path"] == "Origin" and "sign-in page" in r.json()["message"]
    assert "set-cookie" not in r.headers and browser.get("/api/whoami").status_code == 401


def test_a_same_origin_sign_in_post_is_accepted(tmp_path):
    """Origin equal to the request's own (scheme and Host) or PUBLIC_URL's (behind a
    proxy that rewrites Host), or Sec-Fetch-Site: same-origin."""
    with make_client(tmp_path, public_url="https://vib.plant.example/") as client:
        key = new_key(client, "viewer")
        for headers in (
            {"Origin": "http://testserver"},
            {"Origin": "https://vib.plant.example"},
            {"Sec-Fetch-Site": "same-origin"},
        ):
            browser = TestClient(client.app)
            assert _post_login(browser, key, headers).status_code == 303, headers
            assert browser.get("/api/whoami").status_code == 200


def test_a_cookie_write_needs_the_csrf_token(client):
    browser, r = _signed_in(client)
    assert browser.get("/api/machines").status_code == 200  # reads need no token
    fd3 = browser.get("/api/presets/fd3").json()
    count = len(client.get("/api/machines").json())
    for headers in ({}, {"X-CSRF-Token": "forged"}, {"X-CSRF-Token": ""}):
        refused = browser.post("/api/machines", json=fd3 | {"name": "csrf"}, headers=headers)
        assert refused.status_code == 403 and refused.json()["detail"][0]["path"] == "X-CSRF-Token"
    assert len(client.get("/api/machines").json()) == count  # nothing written
    token = browser.cookies["mv_csrf"]
    ok = browser.post("/api/machines", json=fd3 | {"name": "csrf"}, headers={"X-CSRF-Token": token})
    assert ok.status_code == 201
    # a cookie the attacker planted does not help: the token is checked against the session
    browser.cookies.set("mv_csrf", "planted")
    r = browser.put("/api/machines/1", json=fd3, headers={"X-CSRF-Token": "planted"})
    assert r.status_code == 403


def test_a_bearer_write_needs_no_csrf_token(engineer_client):
    fd3 = engineer_client.get("/api/presets/fd3").json()
    assert engineer_client.post("/api/machines", json=fd3 | {"name": "k"}).status_code == 201


def test_logout_ends_the_session(client):
    browser, _ = _signed_in(client)
    assert browser.post("/logout").status_code == 403  # without the token
    token = browser.cookies["mv_csrf"]
    r = browser.post("/logout", headers={"X-CSRF-Token": token})
    assert r.status_code == 204 and "mv_session" not in browser.cookies
    assert browser.get("/api/machines").status_code == 401


def test_an_ended_session_cookie_is_refused(client):
    browser, _ = _signed_in(client)
    old = browser.cookies["mv_session"]
    browser.post("/logout", headers={"X-CSRF-Token": browser.cookies["mv_csrf"]})
    replay = TestClient(client.app, cookies={"mv_session": old})
    r = replay.get("/api/machines")
    assert r.status_code == 401 and "sign in again" in r.json()["message"]


def test_the_first_start_token_signs_in_once_and_stops_once_keys_exist(client):
    session = client.app.state.session_factory()
    try:
        # the client's fixture already made an admin key: no link any more
        assert auth.first_start_token(session) is None
    finally:
        session.close()


@contextmanager
def _first_start_app(database_url: str) -> Iterator[TestClient]:
    """The app started on ``database_url`` (no key in it), printing no link itself."""
    with TestClient(
        create_app(Settings(database_url=database_url, signin_link_at_start=False))
    ) as app_client:
        yield app_client


def _token(app_client: TestClient, window_s: float = 60.0, now: datetime | None = None) -> str:
    session = app_client.app.state.session_factory()  # type: ignore[attr-defined]
    try:
        token = auth.first_start_token(session, window_s, now)
    finally:
        session.close()
    assert token is not None
    return token


def _signs_in(app_client: TestClient, token: str) -> bool:
    """Whether /login?key=TOKEN opens a session of the local user (a fresh browser)."""
    browser = TestClient(app_client.app)
    shown = browser.get(f"/login?key={token}", follow_redirects=False)  # claims nothing
    r = _post_login(browser, token)
    if r.status_code == 401:
        assert shown.status_code == 401 and 'id="login-confirm" hidden' in shown.text
        return False
    holder = f'<strong id="login-holder">{auth.LOCAL_NAME}</strong>'
    assert shown.status_code == 200 and holder in shown.text
    assert r.status_code == 303, r.text
    me = browser.get("/api/whoami").json()
    assert me["name"] == auth.LOCAL_NAME and me["role"] == "admin" and me["via"] == "session"
    return True


def _local_keys(app_client: TestClient) -> list[ApiKeyRow]:
    session = app_client.app.state.session_factory()  # type: ignore[attr-defined]
    try:
        return [k for k in auth.list_keys(session) if k.local]
    finally:
        session.close()


def test_first_start_token_is_one_time_and_a_restart_voids_the_old_one(database_url):
    t0 = datetime.now(UTC)
    with _first_start_app(database_url) as app_client:
        old = _token(app_client, 60.0, t0)
        new = _token(app_client, 60.0, t0 + timedelta(seconds=61))  # as at the next start
        assert old != new
        assert not _signs_in(app_client, old)
        assert _signs_in(app_client, new)
        assert not _signs_in(app_client, new)  # once


def test_the_processes_of_one_start_each_get_a_working_link(database_url):
    """Calls within the window of the first are one start: none voids another's token;
    the window is anchored at the first call, so the next start after it voids them all."""
    t0 = datetime.now(UTC)
    with _first_start_app(database_url) as app_client:
        same = [_token(app_client, 60.0, t0 + timedelta(seconds=s)) for s in (0, 30, 59)]
        assert len(set(same)) == 3
        assert _signs_in(app_client, same[0])
        # 61 s after the start's first call (2 s after its last): a new start
        later = _token(app_client, 60.0, t0 + timedelta(seconds=61))
        assert not _signs_in(app_client, same[1]) and not _signs_in(app_client, same[2])
        assert _signs_in(app_client, later) and not _signs_in(app_client, later)
        assert len(_local_keys(app_client)) == 1


def test_concurrent_first_starts_make_one_local_key_and_every_link_works(database_url):
    """Threads with their own sessions call first_start_token at once (a barrier)."""
    n = 6
    with _first_start_app(database_url) as app_client:
        barrier = threading.Barrier(n)

        def start(_: int) -> str:
            session = app_client.app.state.session_factory()  # type: ignore[attr-defined]
            try:
                barrier.wait(timeout=30)
                token = auth.first_start_token(session)
            finally:
                session.close()
            assert token is not None
            return token

        with ThreadPoolExecutor(n) as pool:
            tokens = list(pool.map(start, range(n)))
        assert len(set(tokens)) == n
        assert len(_local_keys(app_client)) == 1
        assert all(_signs_in(app_client, t) for t in tokens)
        assert not any(_signs_in(app_client, t) for t in tokens)  # each once


def test_the_database_refuses_a_second_local_key(database_url):
    with _first_start_app(database_url) as app_client:
        _token(app_client)
        session = app_client.app.state.session_factory()
        try:
            with pytest.raises(IntegrityError):
                auth.create_key(session, "another local", "admin", "tests", local=True)
        finally:
            session.close()
        assert len(_local_keys(app_client)) == 1


def test_a_revoked_local_user_stays_revoked_across_restarts(database_url):
    with _first_start_app(database_url) as app_client:
        token = _token(app_client)
        [local] = _local_keys(app_client)
        session = app_client.app.state.session_factory()
        try:
            with pytest.raises(Conflict, match="last admin key"):
                auth.revoke_key(session, local.id)  # the only admin: refused
            auth.revoke_key(session, local.id, last_admin=True)  # as the CLI's --last-admin
            assert auth.first_start_token(session) is None  # no new local admin
        finally:
            session.close()
        assert not _signs_in(app_client, token)
        assert [k.id for k in _local_keys(app_client)] == [local.id]


# -------------------------------------------------------------------------------- audit


def test_audit_names_who_made_each_revision_snapshot_measurement_and_identification(client):
    cmms_key = new_key(client, "engineer", "CMMS")
    cmms = TestClient(client.app, headers=bearer(cmms_key))
    cmms_id = TestClient(client.app, headers=bearer(cmms_key)).get("/api/whoami").json()["key_id"]
    ann, _ = _signed_in(client, "engineer", "Ann")
    ann_id = ann.get("/api/whoami").json()["key_id"]
    csrf = {"X-CSRF-Token": ann.cookies["mv_csrf"]}
    by_cmms, by_ann = f"CMMS (key {cmms_id})", f"Ann (key {ann_id}, browser)"

    assert client.get("/api/machines/1/revisions").json()[0]["created_by"] == "system (seed)"
    fd3 = cmms.get("/api/presets/fd3").json()
    created = cmms.post("/api/machines", json=fd3 | {"name": "audited"})
    mid = created.json()["id"]
    edited = dict(fd3, name="audited", description="edited by Ann")
    etag = {"If-Match": created.headers["etag"]}
    assert ann.put(f"/api/machines/{mid}", json=edited, headers=csrf | etag).status_code == 200
    revisions = cmms.get(f"/api/machines/{mid}/revisions").json()
    assert [r["created_by"] for r in revisions] == [by_cmms, by_ann]
    assert cmms.get(f"/api/machines/{mid}/revisions/2").json()["created_by"] == by_ann

    snap = cmms.post(f"/api/machines/{mid}/snapshots", json={"label": "s1"}).json()
    assert snap["created_by"] == by_cmms and snap["measured_by"] is None
    measured = {"frequencies_hz": [f["frequency_hz"] for f in
                cmms.post(f"/api/machines/{mid}/modal", json={}).json()["modes"][2:5]]}  # fmt: skip
    r = ann.put(f"/api/snapshots/{snap['id']}/measured", json=measured, headers=csrf)
    assert r.status_code == 200 and r.json()["measured_by"] == by_ann
    report = cmms.post(f"/api/machines/{mid}/identify",
                       json={"snapshot": snap["id"], "save_as": "identified"}).json()  # fmt: skip
    assert report["identified_by"] == by_cmms
    stored = cmms.get(f"/api/snapshots/{snap['id']}").json()
    assert (stored["created_by"], stored["measured_by"], stored["identified_by"]) == (
        by_cmms, by_ann, by_cmms)  # fmt: skip
    saved = cmms.get(f"/api/snapshots/{report['saved_snapshot']}").json()
    assert saved["created_by"] == by_cmms and saved["measured_by"] == by_cmms
    listed = cmms.get(f"/api/machines/{mid}/snapshots").json()
    assert [s["created_by"] for s in listed] == [by_cmms, by_cmms]


# ---------------------------------------------------------------------------- hardening


def test_an_unknown_host_is_refused(client):
    r = client.get("/api/machines", headers={"Host": "rebound.attacker.example"})
    assert r.status_code == 400 and r.json()["error"] == "bad_host"
    assert "ALLOWED_HOSTS" in r.json()["message"]
    for host in ("localhost:8000", "127.0.0.1:8000", "LOCALHOST"):
        assert client.get("/api/machines", headers={"Host": host}).status_code == 200, host


def test_allowed_hosts_are_configurable(tmp_path, monkeypatch):
    monkeypatch.setenv("ALLOWED_HOSTS", "vib.plant.example, *.lab.example")
    settings = Settings(database_url=f"sqlite:///{tmp_path}/h.db")
    assert settings.allowed_hosts == ["vib.plant.example", "*.lab.example"]
    with make_client(tmp_path, allowed_hosts=settings.allowed_hosts) as client:
        assert client.get("/api/health").status_code == 400  # 'testserver' no longer served
        ok = {"Host": "vib.plant.example"}
        assert client.get("/api/health", headers=ok).status_code == 200
        assert client.get("/api/health", headers={"Host": "a.lab.example"}).status_code == 200
        assert client.get("/api/health", headers={"Host": "lab.example.evil"}).status_code == 400


HEADERS = {
    "x-content-type-options": "nosniff",
    "referrer-policy": "no-referrer",
    "x-frame-options": "DENY",
}


@pytest.mark.parametrize(
    ("method", "path", "status", "extra"),
    [
        ("GET", "/", 200, {}),
        ("GET", "/static/style.css", 200, {}),
        ("GET", "/static/nothing.css", 404, {}),
        ("GET", "/vendor/plotly.min.js", 200, {}),
        ("GET", "/docs", 200, {}),
        ("GET", "/login", 200, {}),
        ("GET", "/api/health", 200, {}),
        ("GET", "/api/machines", 401, {"Authorization": ""}),
        ("GET", "/api/machines/999", 404, {}),
        ("PATCH", "/api/machines/1", 405, {}),
        ("POST", "/api/analysis/modal", 422, {}),
        ("POST", "/api/analysis/modal", 413, {"Content-Length": "99999999"}),
        ("GET", "/api/health", 400, {"Host": "evil.example"}),
    ],
)
def test_security_headers_on_every_response(client, method, path, status, extra):
    r = client.request(method, path, headers=extra)
    assert r.status_code == status
    for name, value in HEADERS.items():
        assert r.headers[name] == value, name
    csp = dict(d.strip().split(" ", 1) for d in r.headers["content-security-policy"].split(";"))
    assert csp["frame-ancestors"] == "'none'" and csp["script-src"] == "'self'"
    assert csp["default-src"] == "'self'" and csp["object-src"] == "'none'"


def test_cors_is_off_by_default(client):
    origin = {"Origin": "http://elsewhere.example"}
    r = client.get("/api/machines", headers=origin)
    assert r.status_code == 200 and "access-control-allow-origin" not in r.headers
    pre = client.options("/api/machines", headers=origin | {
        "Access-Control-Request-Method": "POST"})  # fmt: skip
    assert "access-control-allow-origin" not in pre.headers


def test_cors_when_configured(tmp_path, monkeypatch):
    monkeypatch.setenv("CORS_ORIGINS", "http://cmms.plant.example")
    origins = Settings(database_url="sqlite://").cors_origins
    with make_client(tmp_path, cors_origins=origins) as client:
        pre = client.options("/api/machines", headers={
            "Origin": "http://cmms.plant.example", "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "authorization, content-type"})  # fmt: skip
        assert pre.status_code == 200
        assert pre.headers["access-control-allow-origin"] == "http://cmms.plant.example"
        assert "authorization" in pre.headers["access-control-allow-headers"].lower()
        r = client.get("/api/machines", headers={"Origin": "http://cmms.plant.example"})
        assert r.headers["access-control-allow-origin"] == "http://cmms.plant.example"
        other = client.get("/api/machines", headers={"Origin": "http://other.example"})
        assert "access-control-allow-origin" not in other.headers


def test_docs_assets_are_served_locally(anonymous_client):
    for page, name in (("/docs", "swagger-ui-bundle.js"), ("/redoc", "redoc.standalone.js")):
        html = anonymous_client.get(page).text
        # the versioned URL of the vendor file (app.assets)
        (asset,) = re.findall(rf'src="(/vendor/[0-9a-f]{{12}}/{re.escape(name)})"', html)
        assert "http" not in html.split("<body>")[1]
        assert "<script>" not in html  # no inline script: the CSP forbids it
        r = anonymous_client.get(asset)
        assert r.status_code == 200 and len(r.content) > 100_000
    assert anonymous_client.get("/vendor/swagger-ui.css").status_code == 200
    assert anonymous_client.get("/vendor/../app/main.py").status_code == 404


def test_hsts_only_when_cookies_are_secure(tmp_path, client):
    """COOKIE_SECURE says the service is behind HTTPS: then browsers are told to use HTTPS
    only (before: no Strict-Transport-Security at all)."""
    assert "strict-transport-security" not in client.get("/api/health").headers
    with make_client(tmp_path / "secure", cookie_secure=True) as secure:
        for path in ("/api/health", "/login", "/static/nothing.css"):
            r = secure.get(path)
            assert r.headers["strict-transport-security"] == "max-age=31536000; includeSubDomains"


@pytest.mark.parametrize(
    ("line", "logged"),
    [
        ("/login?key=mvk_secret", "/login?key=[redacted]"),
        ("/login?a=1&key=mvk_secret&b=2", "/login?a=1&key=[redacted]&b=2"),
        ("/x?KEY=s1&api_key=s2", "/x?KEY=[redacted]&api_key=[redacted]"),
        ("/login", "/login"),
    ],
)
def test_the_access_log_redacts_keys(caplog, line, logged):
    """uvicorn's access logger (its message and arguments, as it logs them) shows no key."""
    logs.install()
    logs.install()  # idempotent: one filter
    access = logging.getLogger("uvicorn.access")
    assert sum(isinstance(f, logs.RedactKeys) for f in access.filters) == 1
    with caplog.at_level(logging.INFO, logger="uvicorn.access"):
        access.info('%s - "%s %s HTTP/%s" %d', "127.0.0.1:5", "GET", line, "1.1", 200)
    (record,) = caplog.records
    assert record.getMessage() == f'127.0.0.1:5 - "GET {logged} HTTP/1.1" 200'
    assert len(record.args) == 5  # uvicorn's access formatter unpacks them
