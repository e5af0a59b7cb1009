"""Persistence: SQLAlchemy 2 typed ORM models, engine and sessions, Alembic migration."""
