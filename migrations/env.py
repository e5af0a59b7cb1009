"""Alembic environment: the URL comes from the caller or from the app's settings."""

from __future__ import annotations

from logging.config import fileConfig
from typing import Any

from alembic import context

from app.config import get_settings
from app.db.models import Base, UTCDateTime
from app.db.session import check_foreign_keys, ensure_sqlite_folder, migration_engine

config = context.config
if config.config_file_name and config.attributes.get("configure_logger", True):
    fileConfig(config.config_file_name)

target_metadata = Base.metadata


def _render_item(type_: str, obj: Any, autogen_context: Any) -> str | bool:
    """Migrations stay self-contained: the app's UTCDateTime is rendered as its impl."""
    if type_ == "type" and isinstance(obj, UTCDateTime):
        return "sa.DateTime(timezone=True)"
    return False


def _url() -> str:
    return config.get_main_option("sqlalchemy.url") or get_settings().database_url


def run_migrations_offline() -> None:
    context.configure(
        url=_url(),
        target_metadata=target_metadata,
        literal_binds=True,
        render_as_batch=True,
        render_item=_render_item,
    )
    with context.begin_transaction():
        context.run_migrations()


def _configure(connection: Any) -> None:
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=True,
        render_item=_render_item,
        transaction_per_migration=False,  # all revisions in one transaction
        on_version_apply=config.attributes.get("on_version_apply", ()),
    )


def run_migrations_online() -> None:
    """On the caller's connection inside its transaction (the app: app.db.migrate), or,
    from the alembic command line, in one transaction of a migration engine."""
    connection = config.attributes.get("connection")
    if connection is not None:
        _configure(connection)
        with context.begin_transaction():  # a no-op inside the caller's transaction
            context.run_migrations()
        return
    ensure_sqlite_folder(_url())
    engine = migration_engine(_url())
    try:
        with engine.begin() as conn:
            _configure(conn)
            context.run_migrations()
            check_foreign_keys(conn)
    finally:
        engine.dispose()


if context.is_offline_mode():
    run_migrations_offline()
else:
    run_migrations_online()
