"""The real server: uvicorn in a subprocess on a free port with a temporary database."""

import httpx

from .live_server import live_server


def test_uvicorn_serves_the_api(tmp_path):
    with live_server(tmp_path / "server.db") as base:
        machines = httpx.get(f"{base}/api/machines", timeout=10).json()
        assert machines[0]["name"] == "FD-3"
        r = httpx.post(f"{base}/api/machines/{machines[0]['id']}/modal", json={}, timeout=60)
        assert r.status_code == 200 and r.json()["rigid_body_modes"] == 2
        assert "app;dur=" in r.headers["server-timing"]
        assert httpx.get(f"{base}/", timeout=10).status_code == 200
