"""The real server: uvicorn in a subprocess on a free port with a temporary database."""

import os
import socket
import subprocess
import sys
import time

import httpx


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_uvicorn_serves_the_api(tmp_path):
    port = _free_port()
    env = os.environ | {"DATABASE_URL": f"sqlite:///{tmp_path}/server.db"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1",
         "--port", str(port), "--log-level", "warning"],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
    )  # fmt: skip
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert proc.poll() is None, proc.stdout.read().decode() if proc.stdout else ""
            assert time.monotonic() < deadline, "server did not come up"
            time.sleep(0.2)
        machines = httpx.get(f"{base}/api/machines", timeout=10).json()
        assert machines[0]["name"] == "FD-3"
        r = httpx.post(f"{base}/api/machines/{machines[0]['id']}/modal", json={}, timeout=60)
        assert r.status_code == 200 and r.json()["rigid_body_modes"] == 2
        assert "app;dur=" in r.headers["server-timing"]
        assert httpx.get(f"{base}/", timeout=10).status_code == 200
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
