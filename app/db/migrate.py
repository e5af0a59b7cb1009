"""Alembic, driven from code: the app upgrades to head (and seeds) at start-up.

Start-up is atomic and serialised across processes: the migration to head and the seeding
run in one transaction (transactional DDL, see :func:`app.db.session.migration_engine`),
under a lock that any number of workers starting together take in turn — an exclusive
``fcntl`` lock on a file next to a SQLite database, ``pg_advisory_xact_lock`` on
PostgreSQL. A process killed at any moment leaves the database as it was before the
transaction, and the next start does the whole of it.

Test hook: with ``APP_STARTUP_MARKER=path`` each step appends its name to that file (one a
line: ``locked``, each migration revision, ``seeded``); with ``APP_STARTUP_PAUSE_AT=step``
as well, the process stops at that step (before the commit) until it is killed.
"""

from __future__ import annotations

import fcntl
import os
import signal
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from sqlalchemy import Connection
from sqlalchemy.orm import Session

from .session import (
    check_foreign_keys,
    ensure_sqlite_folder,
    migration_engine,
    postgresql_lock,
    sqlite_file,
)

ROOT = Path(__file__).resolve().parents[2]

#: pg_advisory_xact_lock key of the start-up (any fixed 64-bit number; "machines" in ASCII)
PG_STARTUP_LOCK = 0x6D616368696E6573


def alembic_config(url: str, connection: Connection | None = None) -> Config:
    cfg = Config(str(ROOT / "alembic.ini"))
    cfg.set_main_option("script_location", str(ROOT / "migrations"))
    cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    cfg.attributes["configure_logger"] = False
    if connection is not None:
        cfg.attributes["connection"] = connection
        cfg.attributes["on_version_apply"] = _on_version_apply
    return cfg


def startup_step(step: str) -> None:
    """The test hook (see the module's docstring); nothing without its variables."""
    marker = os.environ.get("APP_STARTUP_MARKER")
    if not marker:
        return
    with open(marker, "a") as f:
        f.write(step + "\n")
    if os.environ.get("APP_STARTUP_PAUSE_AT") == step:
        while True:  # until killed: the test kills the process here
            signal.pause()


def _on_version_apply(*, step: Any, **_: Any) -> None:
    startup_step(str(step.up_revision_id if step.is_upgrade else step.down_revision_ids))


@contextmanager
def _file_lock(path: Path | None) -> Iterator[None]:
    """An exclusive lock on ``path`` + ".lock" (released by the kernel if the process dies)."""
    if path is None:  # in-memory SQLite: one process
        yield
        return
    with open(path.with_name(path.name + ".lock"), "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def migrate(
    url: str,
    revision: str = "head",
    seed: Callable[[Session], None] | None = None,
    downgrade: bool = False,
) -> None:
    """Upgrade (or downgrade) to ``revision`` and run ``seed``, in one transaction under
    the start-up lock."""
    ensure_sqlite_folder(url)
    with _file_lock(sqlite_file(url)):
        engine = migration_engine(url)
        try:
            with engine.begin() as connection:
                postgresql_lock(connection, PG_STARTUP_LOCK)
                startup_step("locked")
                cfg = alembic_config(url, connection)
                if downgrade:
                    command.downgrade(cfg, revision)
                else:
                    command.upgrade(cfg, revision)
                check_foreign_keys(connection)
                if seed is not None:
                    with Session(bind=connection) as session:
                        seed(session)
                startup_step("seeded")
        finally:
            engine.dispose()


def upgrade(url: str, revision: str = "head") -> None:
    migrate(url, revision)


def downgrade(url: str, revision: str = "base") -> None:
    migrate(url, revision, downgrade=True)
