"""The real server: uvicorn in a subprocess on a free port with a temporary database."""

import httpx

from .live_server import SIGNIN_URL, create_key, live_server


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


def test_first_start_prints_a_sign_in_link_that_works_once(tmp_path):
    """As Jupyter does: a fresh database, no key; the printed URL signs a browser in once."""
    with live_server(tmp_path / "fresh.db") as srv:
        match = SIGNIN_URL.search(srv.output())
        assert match is not None, srv.output()
        url = match.group(0)
        assert url.startswith(srv.base + "/login?key=")
        assert httpx.get(f"{srv.base}/api/machines", timeout=10).status_code == 401
        first = httpx.get(url, timeout=10)
        assert first.status_code == 303 and first.headers["location"] == "/"
        with httpx.Client(base_url=srv.base, cookies=first.cookies, timeout=10) as browser:
            me = browser.get("/api/whoami").json()
            assert me["role"] == "admin" and me["via"] == "session"
        again = httpx.get(url, timeout=10)
        assert again.status_code == 401 and "mv_session" not in again.cookies
