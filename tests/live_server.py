"""The real server for tests: uvicorn in a subprocess on a free port and its own database."""

from __future__ import annotations

import os
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

import httpx

ROOT = Path(__file__).resolve().parents[1]
SIGNIN_URL = re.compile(r"http://\S+/login\?key=\S+")
#: Output file of each started server process, by pid (read when a server dies early).
_LOGS: dict[int, Path] = {}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def create_key(
    database: Path, role: str = "admin", name: str = "tests", url: str | None = None
) -> str:
    """A key made by the CLI on the SQLite file ``database`` or on the database ``url``
    (which it migrates first)."""
    out = subprocess.run(
        [sys.executable, "-m", "app.admin", "create-key", "--name", name, "--role", role],
        env=os.environ | {"DATABASE_URL": url or f"sqlite:///{database}"},
        capture_output=True, text=True, check=True, timeout=60, cwd=ROOT,
    )  # fmt: skip
    return out.stdout.strip()


def key_on(url: str, role: str = "admin", name: str = "tests") -> str:
    """A key made in this process on the migrated database ``url``, as the CLI makes it:
    without the CLI's process (its import of the app and its migration were about 2.5 s
    of each key). Tests of the CLI itself use :func:`create_key`."""
    from app.admin import CLI_ACTOR
    from app.db.session import make_engine, make_session_factory
    from app.services import auth

    engine = make_engine(url)
    try:
        with make_session_factory(engine)() as session:
            return auth.create_key(session, name, role, CLI_ACTOR)[1]  # type: ignore[arg-type]
    finally:
        engine.dispose()


def seeded_with_key(database: Path, role: str = "admin", name: str = "tests") -> str:
    """``database``, a copy of the tests' migrated, FD-3-seeded SQLite template (what a
    first start makes of an empty file), and a key on it (:func:`key_on`)."""
    from tests.conftest import copy_template

    copy_template(database)
    return key_on(f"sqlite:///{database}", role, name)


def start_server(
    database: Path,
    workers: int = 1,
    env: Mapping[str, str] | None = None,
    port: int | None = None,
    log_level: str = "warning",
) -> tuple[subprocess.Popen[bytes], str]:
    """Start uvicorn on the SQLite file ``database`` (in its own process group) without
    waiting; returns the process and the base URL. Its output goes to a file beside the
    database (a pipe nobody reads could fill up and block the server). ``DATABASE_URL`` in
    ``env`` puts it on another database (PostgreSQL), the log still beside ``database``.
    ``port``: a given one (to start a server again where a page expects it), else a free
    one. ``log_level`` "info" keeps uvicorn's access log in that file."""
    port = port or free_port()
    base = f"http://127.0.0.1:{port}"
    environment = (
        os.environ
        # the demo history only where a test asks for it (it slows the first start)
        | {"DATABASE_URL": f"sqlite:///{database}", "PUBLIC_URL": base}
        | {"SEED_DEMO_HISTORY": "false"}
        | dict(env or {})
    )
    log = database.parent / f"{database.stem}.{port}.log"
    with log.open("wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1",
             "--port", str(port), "--log-level", log_level, "--workers", str(workers),
             "--no-server-header"],
            env=environment, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT,
            start_new_session=True,
        )  # fmt: skip
    _LOGS[proc.pid] = log
    return proc, base


def link_sign_in(link: str) -> httpx.Response:
    """What the Sign in button of a sign-in link's page sends: the link's key in a POST
    body, with the page's Origin."""
    base, _, query = link.partition("/login?")
    key = parse_qs(query)["key"][0]
    return httpx.post(f"{base}/login", data={"key": key}, headers={"Origin": base}, timeout=10)


def server_output(proc: subprocess.Popen[bytes]) -> str:
    log = _LOGS.get(proc.pid)
    return log.read_text(errors="replace") if log and log.exists() else ""


def poll(
    condition: Callable[[], Any],
    what: str,
    timeout: float = 60.0,
    proc: subprocess.Popen[bytes] | None = None,
) -> Any:
    """Poll ``condition`` until it returns a true value (returned): a wait on a state, not
    on a time. RuntimeError if ``proc`` exits first or ``timeout`` s run out."""
    deadline = time.monotonic() + timeout
    while not (value := condition()):
        if proc is not None and proc.poll() is not None:
            output = server_output(proc)
            raise RuntimeError(f"the server exited ({proc.returncode}) before {what}: {output}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        time.sleep(0.05)  # polling interval, not a wait for the condition
    return value


def wait_until(
    condition: Callable[[], Any],
    proc: subprocess.Popen[bytes],
    what: str,
    timeout: float = 60.0,
) -> None:
    """Poll ``condition`` until it holds; RuntimeError if ``proc`` exits or time runs out."""
    poll(condition, what, timeout, proc)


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


@dataclass
class Server:
    """A running test server: its base URL and its output file."""

    base: str
    log: Path

    def output(self) -> str:
        return self.log.read_text(errors="replace")


@contextmanager
def live_server(
    database: Path,
    timeout: float = 60.0,
    workers: int = 1,
    env: Mapping[str, str] | None = None,
    log_level: str = "warning",
) -> Iterator[Server]:
    """Start uvicorn on ``database``, wait for /api/health, yield the server, stop it."""
    proc, base = start_server(database, workers, env, log_level=log_level)
    try:
        wait_until(lambda: healthy(base), proc, "/api/health answered", timeout)
        yield Server(base, _LOGS[proc.pid])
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
