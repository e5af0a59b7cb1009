"""The real server: uvicorn in a subprocess on a free port with a temporary database."""

import hashlib
import sqlite3
import subprocess
from collections.abc import Mapping
from pathlib import Path

import httpx
import pytest
from sqlalchemy import create_engine, text

from tests.live_server import (
    SIGNIN_URL,
    create_key,
    healthy,
    link_sign_in,
    live_server,
    poll,
    server_output,
    start_server,
    stop_server,
)
from tests.pg_server import TEMPLATE


@pytest.mark.slow  # starts uvicorn in a process of its own
def test_uvicorn_serves_the_api(tmp_path):
    db = tmp_path / "server.db"
    auth = {"Authorization": f"Bearer {create_key(db, 'viewer')}"}
    with live_server(db) as srv:
        base = srv.base
        machines = httpx.get(f"{base}/api/machines", headers=auth, timeout=10).json()
        assert machines[0]["name"] == "FD-3"
        r = httpx.post(
            f"{base}/api/machines/{machines[0]['id']}/modal", json={}, headers=auth, timeout=60
        )
        assert r.status_code == 200 and r.json()["rigid_body_modes"] == 2
        assert "app;dur=" in r.headers["server-timing"]
        assert httpx.get(f"{base}/", timeout=10).status_code == 200
        # a key exists: no first-start sign-in link is printed
        assert SIGNIN_URL.search(srv.output()) is None


@pytest.mark.slow  # starts uvicorn in a process of its own
def test_the_real_server_logs_no_key_names_no_server_and_sends_hsts(tmp_path):
    """uvicorn as the project starts it, its access log on: a sign-in link's key and a key
    put in any query are logged as key=[redacted] (before: the whole URL, key included);
    no ``server: uvicorn`` header; HSTS with COOKIE_SECURE on."""
    db = tmp_path / "server.db"
    key = create_key(db, "viewer", "logged")
    env = {"COOKIE_SECURE": "true"}
    with live_server(db, env=env, log_level="info") as srv:
        shown = httpx.get(f"{srv.base}/login?key={key}", timeout=10)
        assert shown.status_code == 200 and "logged" in shown.text
        stray = httpx.get(f"{srv.base}/api/machines?x=1&key={key}&y=2", timeout=10)
        assert stray.status_code == 401
        for r in (shown, stray):
            assert "server" not in r.headers, r.headers.get("server")
            assert r.headers["strict-transport-security"] == "max-age=31536000; includeSubDomains"
        poll(lambda: "/api/machines?x=1" in srv.output(), "the access log's lines", 30)
        out = srv.output()
        assert key not in out and key[:12] not in out
        assert '"GET /login?key=[redacted] HTTP/1.1" 200' in out, out
        assert '"GET /api/machines?x=1&key=[redacted]&y=2 HTTP/1.1" 401' in out, out


@pytest.mark.slow  # starts uvicorn in a process of its own
def test_first_start_prints_a_sign_in_link_that_works_once(tmp_path):
    """As Jupyter does: a fresh database, no key; the printed URL signs a browser in once."""
    with live_server(tmp_path / "fresh.db") as srv:
        match = SIGNIN_URL.search(srv.output())
        assert match is not None, srv.output()
        url = match.group(0)
        assert url.startswith(srv.base + "/login?key=")
        assert httpx.get(f"{srv.base}/api/machines", timeout=10).status_code == 401
        shown = httpx.get(url, timeout=10)  # the link's page: whose it is, a Sign in button
        assert shown.status_code == 200 and "local user" in shown.text
        assert "mv_session" not in shown.cookies
        first = link_sign_in(url)
        assert first.status_code == 303 and first.headers["location"] == "/"
        with httpx.Client(base_url=srv.base, cookies=first.cookies, timeout=10) as browser:
            me = browser.get("/api/whoami").json()
            assert me["role"] == "admin" and me["via"] == "session"
        again = link_sign_in(url)
        assert again.status_code == 401 and "mv_session" not in again.cookies


def _signs_in_once(link: str) -> None:
    """The link opens a session of the local admin, and a second time it is refused."""
    first = link_sign_in(link)
    assert first.status_code == 303, f"{link}: {first.status_code}"
    base = link.split("/login?")[0]
    with httpx.Client(base_url=base, cookies=first.cookies, timeout=10) as browser:
        me = browser.get("/api/whoami").json()
        assert me["name"] == "local user" and me["role"] == "admin" and me["via"] == "session"
    assert link_sign_in(link).status_code == 401


def _started(
    database: Path, workers: int = 1, env: Mapping[str, str] | None = None
) -> tuple[subprocess.Popen[bytes], str]:
    """A server started without waiting (so several start together)."""
    return start_server(database, workers, env)


def _links(proc: subprocess.Popen[bytes], base: str, count: int) -> list[str]:
    """The ``count`` sign-in links the server prints, once it answers and has printed them."""
    poll(lambda: healthy(base), "/api/health answered", 60, proc)
    poll(
        lambda: len(SIGNIN_URL.findall(server_output(proc))) >= count,
        f"{count} sign-in links printed",
        60,
        proc,
    )
    links = SIGNIN_URL.findall(server_output(proc))
    assert len(links) == count, server_output(proc)
    return links


@pytest.mark.slow  # starts a multi-worker server (about a minute under load)
def test_every_worker_of_one_start_prints_a_link_that_works_and_one_local_key(tmp_path):
    """uvicorn --workers 3 on a fresh SQLite file: three links, none voided by another
    worker, each signing in once; the racing first starts made one local key."""
    db = tmp_path / "fresh.db"
    proc, base = _started(db, workers=3)
    try:
        links = _links(proc, base, 3)
        assert len(set(links)) == 3
        for link in links:
            _signs_in_once(link)
    finally:
        stop_server(proc)
    conn = sqlite3.connect(db)
    try:
        local = conn.execute("SELECT count(*) FROM api_keys WHERE local").fetchone()[0]
        other = conn.execute("SELECT count(*) FROM api_keys WHERE NOT local").fetchone()[0]
    finally:
        conn.close()
    assert (local, other) == (1, 0)


def test_two_instances_on_postgresql_start_together_and_a_restart_voids_old_links(pg, tmp_path):
    """Two instances (one with 2 workers) on one fresh PostgreSQL database start at once:
    one local key, three links, each signing in once. A later start (the window set to 0:
    any restart is a new start) voids the unused link of the one before it."""
    with pg.database(TEMPLATE) as url:
        env = {"DATABASE_URL": url}
        engine = create_engine(url)
        try:
            a, a_base = _started(tmp_path / "a.db", 1, env)
            b, b_base = _started(tmp_path / "b.db", 2, env)
            try:
                links = _links(a, a_base, 1) + _links(b, b_base, 2)
                assert len(set(links)) == 3
                for link in links:
                    _signs_in_once(link)
            finally:
                stop_server(a)
            with engine.connect() as db:
                local = db.scalar(text("SELECT count(*) FROM api_keys WHERE local"))
                other = db.scalar(text("SELECT count(*) FROM api_keys WHERE NOT local"))
            assert (local, other) == (1, 0)

            later = env | {"SIGNIN_START_WINDOW_S": "0"}
            stop_server(b)
            b, b_base = _started(tmp_path / "b.db", 1, later)
            [old], old_base = _links(b, b_base, 1), b_base
            token = old.split("key=")[1]
            with engine.connect() as db:  # valid, unused: sign_in would take it
                hashes = db.scalars(text("SELECT token_hash FROM signin_tokens")).all()
            assert hashes == [hashlib.sha256(token.encode()).hexdigest()]
            stop_server(b)
            b, b_base = _started(tmp_path / "b.db", 1, later)
            [new] = _links(b, b_base, 1)
            # void: the old link's path, on the new instance (another port)
            assert httpx.get(b_base + old.removeprefix(old_base), timeout=10).status_code == 401
            _signs_in_once(new)
        finally:
            stop_server(b)
            engine.dispose()
