"""Alembic migrations against the models (on SQLite and PostgreSQL), and the SQLite
connection settings."""

from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text

from app.db.migrate import downgrade, upgrade
from app.db.models import Base
from app.db.session import make_engine


def test_upgrade_head_and_downgrade_base(empty_database_url):
    url = empty_database_url
    upgrade(url)
    engine = make_engine(url)
    tables = set(inspect(engine).get_table_names())
    assert {"machines", "machine_revisions", "snapshots", "analysis_cache"} <= tables
    downgrade(url, "base")
    assert set(inspect(engine).get_table_names()) <= {"alembic_version"}
    upgrade(url)  # and up again
    assert "snapshots" in inspect(engine).get_table_names()
    engine.dispose()


def test_models_and_migrations_agree(empty_database_url):
    url = empty_database_url
    upgrade(url)
    engine = make_engine(url)
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True})
        assert compare_metadata(ctx, Base.metadata) == []
    engine.dispose()


def test_sqlite_pragmas_on_every_connection(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path}/p.db")
    for _ in range(2):
        with engine.connect() as conn:
            assert conn.execute(text("PRAGMA journal_mode")).scalar() == "wal"
            assert conn.execute(text("PRAGMA foreign_keys")).scalar() == 1
            assert conn.execute(text("PRAGMA busy_timeout")).scalar() == 5000
        engine.dispose()  # a new connection next time


def test_app_start_migrates_and_seeds_once(tmp_path, empty_database_url):
    from .conftest import make_client

    for _ in range(2):  # a restart on the same database neither re-migrates nor re-seeds
        with make_client(tmp_path, database_url=empty_database_url) as client:
            assert [m["name"] for m in client.get("/api/machines").json()] == ["FD-3"]
