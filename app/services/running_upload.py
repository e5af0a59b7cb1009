"""The upload of running records: parsed, analysed and stored with their snapshot, then the
machine's status re-judged (a new severity can change it; the webhooks hear of a change)."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime
from typing import Any

from sqlalchemy.orm import Session

from app.config import Settings
from app.db.models import RunningRow
from app.db.session import SessionFactory

from .running import Upload, create_running, get_running
from .status import update_status


def upload_running(
    session: Session,
    settings: Settings,
    factory: SessionFactory,
    snapshot_id: int,
    files: Sequence[Upload],
    *,
    speed_rpm: float | None,
    standard: str,
    reference: str | None,
    points: Any | None,
    created_by: str,
) -> tuple[RunningRow, datetime]:
    """The stored running measurement (see :func:`~app.services.running.create_running`)
    and its snapshot's taken_at, after the status was re-evaluated."""
    row = create_running(
        session,
        settings,
        snapshot_id,
        files,
        speed_rpm=speed_rpm,
        standard=standard,
        reference=reference,
        points=points,
        created_by=created_by,
    )
    update_status(session, settings, factory, row.machine_id)
    got, taken = get_running(session, row.id)
    return got, taken
