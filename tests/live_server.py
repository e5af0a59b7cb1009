"""The real server for tests: uvicorn in a subprocess on a free port and its own database."""

from __future__ import annotations

import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, suppress
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(
    database: Path, workers: int = 1, env: Mapping[str, str] | None = None
) -> tuple[subprocess.Popen[bytes], str]:
    """Start uvicorn on ``database`` (in its own process group) without waiting; returns
    the process and the base URL."""
    port = free_port()
    environment = os.environ | {"DATABASE_URL": f"sqlite:///{database}"} | dict(env or {})
    proc = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1",
         "--port", str(port), "--log-level", "warning", "--workers", str(workers)],
        env=environment, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        start_new_session=True,
    )  # fmt: skip
    return proc, f"http://127.0.0.1:{port}"


def wait_until(
    condition: Callable[[], bool],
    proc: subprocess.Popen[bytes],
    what: str,
    timeout: float = 60.0,
) -> None:
    """Poll ``condition`` until it holds; RuntimeError if ``proc`` exits or time runs out."""
    deadline = time.monotonic() + timeout
    while not condition():
        if proc.poll() is not None:
            output = proc.stdout.read().decode() if proc.stdout else ""
            raise RuntimeError(f"the server exited ({proc.returncode}) before {what}: {output}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        time.sleep(0.05)  # polling interval, not a wait for the condition


def healthy(base: str) -> bool:
    try:
        return httpx.get(f"{base}/api/health", timeout=2).status_code == 200
    except httpx.TransportError:
        return False


def stop_server(proc: subprocess.Popen[bytes], kill: bool = False) -> None:
    """SIGTERM (or SIGKILL) the server's process group, and wait for it."""
    with suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL if kill else signal.SIGTERM)
    try:
        proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        with suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=20)
    if proc.stdout:
        proc.stdout.close()


@contextmanager
def live_server(
    database: Path,
    timeout: float = 60.0,
    workers: int = 1,
    env: Mapping[str, str] | None = None,
) -> Iterator[str]:
    """Start uvicorn on ``database``, wait for /api/health, yield the base URL, stop it."""
    proc, base = start_server(database, workers, env)
    try:
        wait_until(lambda: healthy(base), proc, "/api/health answered", timeout)
        yield base
    finally:
        stop_server(proc)


def database_state(db: Path) -> tuple[str, set[str], list[str]]:
    """(``PRAGMA integrity_check``, table names, machine names) of a SQLite file."""
    conn = sqlite3.connect(db)
    try:
        integrity = str(conn.execute("PRAGMA integrity_check").fetchone()[0])
        query = "SELECT name FROM sqlite_master WHERE type = 'table'"
        tables = {str(r[0]) for r in conn.execute(query)}
        machines = []
        if "machines" in tables:
            machines = [str(r[0]) for r in conn.execute("SELECT name FROM machines ORDER BY id")]
    finally:
        conn.close()
    return integrity, tables, machines


def startup_steps(marker: Path) -> list[str]:
    """The steps that start-ups wrote to their APP_STARTUP_MARKER file (app.db.migrate)."""
    return marker.read_text().split() if marker.exists() else []
