"""A throw-away PostgreSQL server for tests and benchmarks: initdb into a temporary folder,
pg_ctl on a free local port, stopped and removed at the end. No root-owned service: when
run as root (PostgreSQL refuses to), the server runs as the ``postgres`` user (Debian's
``postgresql`` package creates it) through ``runuser``.

Per-test databases are cheap copies: :meth:`PgServer.template` migrates and seeds a
database once, and :meth:`PgServer.create_database` copies it with
``CREATE DATABASE … TEMPLATE``.
"""

from __future__ import annotations

import glob
import itertools
import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psycopg

from .live_server import free_port

#: The migrated, seeded database that per-test databases copy (:meth:`PgServer.template`).
TEMPLATE = "tmpl"
#: The cluster's superuser (initdb's default is the OS user: made explicit here).
SUPERUSER = "postgres"
#: Options for a throw-away cluster: durability off (a crash loses nothing we keep).
FAST = "-c fsync=off -c synchronous_commit=off -c full_page_writes=off"


def find_bin(name: str) -> str:
    """The newest /usr/lib/postgresql/*/bin/``name``, else ``name`` on PATH; RuntimeError
    (not a skip: CI installs Debian's ``postgresql``) when there is none."""
    versions = sorted(
        glob.glob(f"/usr/lib/postgresql/[0-9]*/bin/{name}"), key=lambda p: int(p.split("/")[4])
    )
    if versions:
        return versions[-1]
    found = shutil.which(name)
    if found:
        return found
    raise RuntimeError(
        f"PostgreSQL's {name} not found (in /usr/lib/postgresql/*/bin or on PATH): "
        "install Debian's postgresql package (apt-get install postgresql)"
    )


def _as_server_user(argv: list[str]) -> list[str]:
    """``argv`` run as ``postgres`` when we are root (PostgreSQL refuses to run as root)."""
    if os.geteuid() != 0:
        return argv
    return ["runuser", "-u", SUPERUSER, "--", *argv]


class PgServer:
    """A running cluster on 127.0.0.1:``port`` with a trust login for ``postgres``."""

    def __init__(self, root: Path, port: int) -> None:
        self.root = root
        self.data = root / "data"
        self.port = port
        self._names = itertools.count(1)

    def start(self) -> None:
        """Start the cluster (again) on its port; returns once it accepts connections."""
        options = (
            f"-p {self.port} -c listen_addresses=127.0.0.1 -k {self.root} {FAST} "
            "-c max_connections=200"
        )
        _run(
            [find_bin("pg_ctl"), "-D", str(self.data), "-l", str(self.root / "server.log"),
             "-o", options, "-w", "-t", "60", "start"],
            "pg_ctl start",
        )  # fmt: skip

    def stop(self) -> None:
        """Stop the cluster at once (connections are cut, as in a crash)."""
        _run(
            [find_bin("pg_ctl"), "-D", str(self.data), "-m", "immediate", "-w", "stop"],
            "pg_ctl stop",
        )

    def url(self, database: str = "postgres", driver: str = "postgresql+psycopg") -> str:
        """A SQLAlchemy URL of ``database`` on this server."""
        return f"{driver}://{SUPERUSER}@127.0.0.1:{self.port}/{database}"

    def dsn(self, database: str = "postgres") -> str:
        return self.url(database, driver="postgresql")

    def execute(self, sql: str) -> None:
        """One statement outside a transaction (CREATE/DROP DATABASE), on ``postgres``."""
        with psycopg.connect(self.dsn(), autocommit=True) as conn:
            conn.execute(sql)

    def create_database(self, template: str | None = None) -> str:
        """A new empty database (or a copy of ``template``); returns its name."""
        name = f"t_{os.getpid()}_{next(self._names)}"
        self.execute(f'CREATE DATABASE "{name}"' + (f' TEMPLATE "{template}"' if template else ""))
        return name

    def drop_database(self, name: str) -> None:
        """Drop ``name``, closing any connection still open to it (PostgreSQL ≥ 13)."""
        self.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')

    def template(self, name: str = TEMPLATE) -> str:
        """A database ``name`` migrated to head with FD-3 seeded, for copies; once."""
        from app.db.migrate import migrate
        from app.services.machines import seed_presets

        self.execute(f'CREATE DATABASE "{name}"')
        migrate(self.url(name), seed=seed_presets)  # disposes its engine: no session stays
        return name

    @contextmanager
    def database(self, template: str | None = None) -> Iterator[str]:
        """A fresh database for one test (a copy of ``template``): its URL; dropped after."""
        name = self.create_database(template)
        try:
            yield self.url(name)
        finally:
            self.drop_database(name)


def _run(argv: list[str], what: str) -> None:
    done = subprocess.run(_as_server_user(argv), capture_output=True, text=True, timeout=120)
    if done.returncode != 0:
        raise RuntimeError(f"{what} failed ({done.returncode}): {done.stdout}{done.stderr}")


@contextmanager
def pg_server() -> Iterator[PgServer]:
    """Start a throw-away PostgreSQL cluster, yield it, stop it and delete its folder."""
    initdb = find_bin("initdb")
    root = Path(tempfile.mkdtemp(prefix="pgtest-"))
    try:
        if os.geteuid() == 0:
            user = pwd.getpwnam(SUPERUSER)  # KeyError: no postgres user, the package is missing
            os.chown(root, user.pw_uid, user.pw_gid)
        server = PgServer(root, free_port())
        _run(
            [initdb, "-D", str(server.data), "-A", "trust", "-U", SUPERUSER, "-E", "UTF8",
             "--no-instructions", "--no-sync"],
            "initdb",
        )  # fmt: skip
        server.start()
        try:
            yield server
        finally:
            server.stop()
    finally:
        shutil.rmtree(root, ignore_errors=True)
