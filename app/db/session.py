"""Engine and session factory; SQLite connections get WAL, foreign keys and a busy timeout.

Transactions on SQLite: pysqlite (Python 3.11) begins a transaction only before an INSERT,
UPDATE or DELETE, so the SELECTs before it, and any DDL, run outside it. A unit of work
that reads and then writes opens its transaction itself with :func:`write_transaction`
(``BEGIN IMMEDIATE``: the write lock from the first statement, so what it reads cannot
change before it writes). Migrations use :func:`migration_engine`, whose connections leave
every transaction to SQLAlchemy (the "Serializable isolation / Savepoints / Transactional
DDL" recipe of SQLAlchemy's pysqlite documentation), so DDL is transactional.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import orjson
from sqlalchemy import Connection, Engine, create_engine, event, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

SQLITE_BUSY_TIMEOUT_MS = 5000

#: What opens a new session (a sessionmaker): the jobs and webhooks use their own.
SessionFactory = Callable[[], Session]


def _sqlite_pragmas(dbapi_connection: Any, foreign_keys: bool) -> None:
    cursor = dbapi_connection.cursor()
    # first: the switch to WAL needs a lock that another process may hold on a new file
    cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute(f"PRAGMA foreign_keys={'ON' if foreign_keys else 'OFF'}")
    cursor.execute("PRAGMA synchronous=NORMAL")  # safe with WAL: no loss on app crash
    cursor.close()


def _app_connection(dbapi_connection: Any, _record: Any) -> None:
    _sqlite_pragmas(dbapi_connection, foreign_keys=True)


def _migration_connection(dbapi_connection: Any, _record: Any) -> None:
    # foreign keys off: a batch migration recreates a table by DROP and RENAME, and a DROP
    # with foreign keys on would first delete the rows and cascade into the child tables
    # (the pragma is a no-op inside a transaction, so it is set here, before any)
    _sqlite_pragmas(dbapi_connection, foreign_keys=False)
    dbapi_connection.isolation_level = None  # pysqlite emits no BEGIN and no implicit COMMIT


def _begin_immediate(connection: Connection) -> None:
    connection.exec_driver_sql("BEGIN IMMEDIATE")


@contextmanager
def reading(session: Session) -> Iterator[Connection]:
    """A connection for one short read by a Core statement, outside the session's ORM
    machinery (about a quarter of the cost of ``session.execute``: it matters on the paths
    that answer from the cache). The session's own connection when it is bound to one."""
    bind = session.get_bind()
    if isinstance(bind, Engine):
        with bind.connect() as connection:
            yield connection
    else:
        yield bind


def postgresql_lock(connection: Connection, key: int) -> None:
    """Take PostgreSQL's transaction-scoped advisory lock ``key`` (a fixed 64-bit number),
    held until the transaction ends; nothing on other databases (SQLite serialises
    writers by BEGIN IMMEDIATE or a file lock instead)."""
    if connection.dialect.name == "postgresql":
        connection.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": key})


def is_sqlite(url: str) -> bool:
    return make_url(url).get_backend_name() == "sqlite"


def sqlite_file(url: str) -> Path | None:
    """The database file of a SQLite URL (None for other backends and in-memory ones)."""
    parsed = make_url(url)
    if parsed.get_backend_name() == "sqlite" and parsed.database not in (None, "", ":memory:"):
        return Path(str(parsed.database))
    return None


def ensure_sqlite_folder(url: str) -> None:
    """Create the folder of a SQLite database file (no-op for other backends)."""
    path = sqlite_file(url)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)


def json_text(value: Any) -> str:
    """JSON text of a column's value: orjson (a running result of 1.3 MB: ~20× the
    standard library), the standard library for what orjson refuses (keys not strings)."""
    try:
        return orjson.dumps(value).decode()
    except TypeError:
        return json.dumps(value)


def json_value(text: str | bytes) -> Any:
    """A JSON column's value from its text (orjson; the standard library for what orjson
    refuses, such as NaN written by an older serialiser)."""
    try:
        return orjson.loads(text)
    except orjson.JSONDecodeError:
        return json.loads(text)


def make_engine(url: str) -> Engine:
    """An engine for ``url`` (connections are opened lazily); JSON columns through
    :func:`json_text` and :func:`json_value`."""
    kwargs: dict[str, Any] = {"json_serializer": json_text, "json_deserializer": json_value}
    if is_sqlite(url):
        kwargs["connect_args"] = {"check_same_thread": False}
    else:
        # a server that restarted leaves dead pooled connections: each checkout is tested
        # (one round trip) so the first request after an outage succeeds; a connect that
        # hangs ends after 5 s (a 503), never holding a thread for minutes
        kwargs["pool_pre_ping"] = True
        kwargs["connect_args"] = {"connect_timeout": 5}
    engine = create_engine(url, **kwargs)
    if is_sqlite(url):
        event.listen(engine, "connect", _app_connection)
    return engine


def migration_engine(url: str) -> Engine:
    """An engine for schema changes: on SQLite every transaction is ``BEGIN IMMEDIATE``
    and takes the DDL in it, with foreign keys off (check them before the commit with
    :func:`check_foreign_keys`); PostgreSQL has transactional DDL as it is. JSON columns
    as :func:`make_engine`'s (the start-up seed writes through it)."""
    engine = create_engine(url, json_serializer=json_text, json_deserializer=json_value)
    if is_sqlite(url):
        event.listen(engine, "connect", _migration_connection)
        event.listen(engine, "begin", _begin_immediate)
    return engine


def check_foreign_keys(connection: Connection) -> None:
    """Raise if a row references a missing one (SQLite, where the migration ran with
    foreign keys off); no-op elsewhere."""
    if connection.dialect.name == "sqlite":
        broken = connection.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
        if broken:
            raise RuntimeError(f"foreign keys broken by the migration: {broken[:5]}")


def make_session_factory(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


@contextmanager
def write_transaction(session: Session) -> Iterator[Session]:
    """``session.begin()`` for a unit that reads and then writes: on SQLite it starts with
    ``BEGIN IMMEDIATE``, so its reads see the latest commit and no other writer commits
    before it does (a deferred transaction would fail with SQLITE_BUSY on its first write
    if another had); within an enclosing transaction (start-up seeding) it joins that one.
    On PostgreSQL callers lock the rows they read (``with_for_update``)."""
    with session.begin():
        connection = session.connection()
        if connection.dialect.name == "sqlite":
            dbapi = connection.connection.dbapi_connection
            if dbapi is not None and not dbapi.in_transaction:
                connection.exec_driver_sql("BEGIN IMMEDIATE")
        yield session


def ping(session: Session) -> None:
    """One ``SELECT 1``: raises when the database is unreachable."""
    session.execute(text("SELECT 1"))
