"""Real PostgreSQL and Redis servers for the tests, started from Debian's packages.

Each server gets a temporary folder and a free loopback port and is stopped afterwards; no
system service is used. PostgreSQL refuses to run as root, so as root it runs as the
``postgres`` user (the Debian package creates it). A missing package is a clear error that
names the package, never a silently skipped test.
"""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from .live_server import free_port

START_TIMEOUT_S = 60.0


class ServerMissing(RuntimeError):
    """A server binary is not installed."""


def _pg_bin(name: str) -> str:
    found = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    if found:
        return found[-1]
    path = shutil.which(name)
    if path is None:
        raise ServerMissing(f"{name} not found: apt-get install postgresql")
    return path


def _as_postgres(cmd: list[str]) -> list[str]:
    return ["runuser", "-u", "postgres", "--", *cmd] if os.geteuid() == 0 else cmd


def _wait(
    ready: Callable[[], bool], what: str, proc: subprocess.Popen[bytes] | None = None
) -> None:
    """Poll ``ready()`` until it is true; fail if the server process exits or time runs out."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while not ready():
        if proc is not None and proc.poll() is not None:
            raise RuntimeError(f"{what} exited with code {proc.returncode}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"{what} did not come up in {START_TIMEOUT_S:.0f} s")
        time.sleep(0.1)  # polling interval of a condition wait, not a fixed wait


class Postgres:
    """A running PostgreSQL server on loopback: makes databases and their SQLAlchemy URLs."""

    def __init__(self, port: int) -> None:
        self.port = port
        self._count = 0

    def url(self, database: str) -> str:
        return f"postgresql+psycopg://postgres@127.0.0.1:{self.port}/{database}"

    def sql(self, statement: str) -> None:
        """Run one statement as the superuser on the maintenance database."""
        subprocess.run(
            [_pg_bin("psql"), "-h", "127.0.0.1", "-p", str(self.port), "-U", "postgres",
             "-d", "postgres", "-v", "ON_ERROR_STOP=1", "-c", statement],
            check=True, capture_output=True,
        )  # fmt: skip

    def create_database(self, template: str | None = None) -> str:
        """A new empty database (or a copy of ``template``, which must have no connections);
        returns its URL."""
        self._count += 1
        name = f"t{os.getpid()}_{self._count}"
        self.sql(f"CREATE DATABASE {name}" + (f" TEMPLATE {template}" if template else ""))
        return self.url(name)


@contextmanager
def postgres_server() -> Iterator[Postgres]:
    """initdb into a temporary folder, start on a free loopback port (trust auth, user
    ``postgres``), yield the server, then stop it and remove the folder."""
    folder = Path(tempfile.mkdtemp(prefix="mv-pg-"))
    data = folder / "data"
    if os.geteuid() == 0:
        shutil.chown(folder, "postgres", "postgres")
    port = free_port()
    subprocess.run(
        _as_postgres([_pg_bin("initdb"), "-D", str(data), "-U", "postgres", "-A", "trust",
                      "-E", "UTF8", "--no-sync"]),
        check=True, capture_output=True,
    )  # fmt: skip
    log = folder / "server.log"
    # fsync off: a test database need not survive a power cut, and it is much faster
    subprocess.run(
        _as_postgres([_pg_bin("pg_ctl"), "-D", str(data), "-l", str(log), "-w", "-t", "60",
                      "-o", f"-p {port} -k {folder} -c listen_addresses=127.0.0.1 -c fsync=off"
                            " -c max_connections=200",
                      "start"]),
        check=True, capture_output=True,
    )  # fmt: skip
    try:
        yield Postgres(port)
    finally:
        subprocess.run(
            _as_postgres([_pg_bin("pg_ctl"), "-D", str(data), "-m", "immediate", "stop"]),
            capture_output=True,
        )
        shutil.rmtree(folder, ignore_errors=True)


@contextmanager
def redis_server() -> Iterator[str]:
    """A redis-server on a free loopback port with no persistence; yields its URL."""
    binary = shutil.which("redis-server")
    if binary is None:
        raise ServerMissing("redis-server not found: apt-get install redis-server")
    folder = Path(tempfile.mkdtemp(prefix="mv-redis-"))
    port = free_port()
    proc = subprocess.Popen(
        [binary, "--port", str(port), "--bind", "127.0.0.1", "--save", "", "--appendonly", "no",
         "--dir", str(folder)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    cli = shutil.which("redis-cli")

    def ready() -> bool:
        if cli is None:
            return True
        out = subprocess.run([cli, "-p", str(port), "ping"], capture_output=True, text=True)
        return out.stdout.strip() == "PONG"

    try:
        _wait(ready, "redis-server", proc)
        yield f"redis://127.0.0.1:{port}/0"
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        shutil.rmtree(folder, ignore_errors=True)
