"""The real server for tests: uvicorn in a subprocess on a free port and its own database."""

from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx

SIGNIN_URL = re.compile(r"http://\S+/login\?key=\S+")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def create_key(database: Path, role: str = "admin", name: str = "tests") -> str:
    """A key made by the CLI on ``database`` (which it migrates first)."""
    out = subprocess.run(
        [sys.executable, "-m", "app.admin", "create-key", "--name", name, "--role", role],
        env=os.environ | {"DATABASE_URL": f"sqlite:///{database}"},
        capture_output=True, text=True, check=True, timeout=60,
    )  # fmt: skip
    return out.stdout.strip()


@dataclass
class Server:
    base: str
    log: Path

    def output(self) -> str:
        return self.log.read_text()


@contextmanager
def live_server(database: Path, timeout: float = 60.0) -> Iterator[Server]:
    """Start uvicorn on ``database``, wait for /api/health, yield it, stop it. Its output
    goes to a file beside the database (a pipe nobody reads could fill and block it)."""
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    env = os.environ | {"DATABASE_URL": f"sqlite:///{database}", "PUBLIC_URL": base}
    log = database.with_suffix(".log")
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1",
             "--port", str(port), "--log-level", "warning"],
            env=env, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    try:
        deadline = time.monotonic() + timeout
        while True:
            try:
                if httpx.get(f"{base}/api/health", timeout=2).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            if proc.poll() is not None:
                raise RuntimeError(f"the server exited: {log.read_text()}")
            if time.monotonic() > deadline:
                raise RuntimeError("the server did not come up")
            time.sleep(0.2)
        yield Server(base, log)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
