"""Steps every store shares: a row by its key or NotFound, and a row added with its
defaults read back."""

from __future__ import annotations

from typing import Any, TypeVar

from sqlalchemy.orm import Session

from app.db.models import Base
from app.errors import NotFound

RowT = TypeVar("RowT", bound=Base)


def get_or_404(
    session: Session,
    model: type[RowT],
    key: Any,
    what: str,
    path: str = "id",
    *,
    for_update: bool = False,
    suffix: str = "",
) -> RowT:
    """The row of ``model`` with primary key ``key``; NotFound("<what> not found<suffix>",
    path) otherwise (``for_update``: locked until the transaction ends, PostgreSQL)."""
    row = session.get(model, key, with_for_update=for_update)
    if row is None:
        raise NotFound(f"{what} not found{suffix}", path)
    return row


def added(session: Session, row: RowT) -> RowT:
    """``row`` stored in the caller's transaction, its id and created_at read back."""
    session.add(row)
    session.flush()
    _ = getattr(row, "created_at", None)
    return row
