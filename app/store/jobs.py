"""Jobs of the local backend: state, progress, heartbeat, cancel flag and result."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from sqlalchemy import func, or_, select, update
from sqlalchemy.orm import Session

from app.db.models import JobRow

from .rows import get_or_404


def add_job(session: Session, row: JobRow) -> None:
    session.add(row)


def get_job(session: Session, job_id: str) -> JobRow:
    return get_or_404(session, JobRow, job_id, f"job {job_id}", suffix=" (or expired)")


def set_job(session: Session, job_id: str, only: tuple[str, ...], **values: Any) -> bool:
    """Update the job when its state is one of ``only``; whether it was."""
    done = session.execute(
        update(JobRow).where(JobRow.id == job_id, JobRow.state.in_(only)).values(**values)
    )
    return bool(getattr(done, "rowcount", 0))


def cancel_flagged(session: Session, job_ids: Iterable[str]) -> list[str]:
    """Those of ``job_ids`` whose cancel was asked for (by any instance)."""
    return list(
        session.scalars(select(JobRow.id).where(JobRow.id.in_(job_ids), JobRow.cancel_requested))
    )


def count_active(session: Session, key_id: int) -> tuple[int, int]:
    """Queued and running jobs: (of the key ``key_id``, in all). A job's creator is its
    audit label, ``NAME (key N)`` or ``NAME (key N, browser)`` (Principal.actor)."""
    active = JobRow.state.in_(("queued", "running"))
    mine = or_(
        JobRow.created_by.like(f"%(key {key_id})"),
        JobRow.created_by.like(f"%(key {key_id}, browser)"),
    )
    total = session.scalar(select(func.count()).select_from(JobRow).where(active))
    own = session.scalar(select(func.count()).select_from(JobRow).where(active, mine))
    return int(own or 0), int(total or 0)
