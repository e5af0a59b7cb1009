"""ORM models. Nothing SQLite-only: generic types, so PostgreSQL works as well."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Dialect,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
    text,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def utcnow() -> datetime:
    return datetime.now(UTC)


class UTCDateTime(TypeDecorator[datetime]):
    """A timezone-aware UTC timestamp on every backend (SQLite stores no offset)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is not None and value.tzinfo is not None:
            value = value.astimezone(UTC)
        return value

    def process_result_value(self, value: datetime | None, dialect: Dialect) -> datetime | None:
        if value is not None and value.tzinfo is None:
            value = value.replace(tzinfo=UTC)
        return value


class Base(DeclarativeBase):
    pass


class MachineRow(Base):
    """A machine: its name and its current revision number; definitions live in revisions."""

    __tablename__ = "machines"
    __table_args__ = ({"sqlite_autoincrement": True},)  # ids never reused: ETags name them

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    revision: Mapped[int] = mapped_column(Integer)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)

    revisions: Mapped[list[RevisionRow]] = relationship(
        back_populates="machine",
        cascade="all, delete-orphan",
        passive_deletes=True,
        order_by="RevisionRow.number",
    )


class RevisionRow(Base):
    """An immutable machine definition; an edit adds revision n + 1."""

    __tablename__ = "machine_revisions"
    __table_args__ = (
        UniqueConstraint("machine_id", "number", name="uq_revision_number"),
        {"sqlite_autoincrement": True},
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    machine_id: Mapped[int] = mapped_column(
        ForeignKey("machines.id", ondelete="CASCADE"), index=True
    )
    number: Mapped[int] = mapped_column(Integer)
    definition: Mapped[dict[str, Any]] = mapped_column(JSON)
    content_hash: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    created_by: Mapped[str | None] = mapped_column(String(300), nullable=True)
    comment: Mapped[str] = mapped_column(Text, default="", server_default="")

    machine: Mapped[MachineRow] = relationship(back_populates="revisions")


class SnapshotRow(Base):
    """A condition of a machine at a revision, with its computed modal results."""

    __tablename__ = "snapshots"
    __table_args__ = ({"sqlite_autoincrement": True},)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    machine_id: Mapped[int] = mapped_column(
        ForeignKey("machines.id", ondelete="CASCADE"), index=True
    )
    revision_id: Mapped[int] = mapped_column(
        ForeignKey("machine_revisions.id", ondelete="CASCADE"), index=True
    )
    label: Mapped[str] = mapped_column(String(200))
    taken_at: Mapped[datetime] = mapped_column(UTCDateTime())
    condition: Mapped[dict[str, Any]] = mapped_column(JSON)
    notes: Mapped[str] = mapped_column(Text, default="")
    measured: Mapped[Any | None] = mapped_column(JSON, nullable=True)
    results: Mapped[dict[str, Any]] = mapped_column(JSON)
    identification: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    created_by: Mapped[str | None] = mapped_column(String(300), nullable=True)
    measured_by: Mapped[str | None] = mapped_column(String(300), nullable=True)
    identified_by: Mapped[str | None] = mapped_column(String(300), nullable=True)
    #: when the measured data were taken (None: as taken_at, or no measured data)
    measured_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    # the last modal estimate from the snapshot's FRFs (EMA); its modes are `measured`
    modal_estimate: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)

    revision: Mapped[RevisionRow] = relationship()

    @property
    def measured_when(self) -> datetime | None:
        """When the measured data were taken: measured_at, else taken_at; None without data."""
        if self.measured is None:
            return None
        return self.measured_at or self.taken_at


class MeasurementRow(Base):
    """One upload of a snapshot, as parsed: FRFs (``kind`` "frf": UFF58 type 4 or CSV, or
    H1 from force/response time records) or running records (``kind`` "running").
    ``summary`` describes it (channels, axis, quantity); ``data`` holds the arrays (numpy
    .npz). Running records uploaded for analysis (…/running) also hold the files as
    received, the measurement points used and the analysis ``result``; those rows are the
    running measurements (:attr:`running_id`)."""

    __tablename__ = "measurements"
    __table_args__ = ({"sqlite_autoincrement": True},)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    snapshot_id: Mapped[int] = mapped_column(
        ForeignKey("snapshots.id", ondelete="CASCADE"), index=True
    )
    kind: Mapped[str] = mapped_column(String(16))
    filename: Mapped[str] = mapped_column(String(300))
    file_format: Mapped[str] = mapped_column(String(16))
    summary: Mapped[dict[str, Any]] = mapped_column(JSON)
    data: Mapped[bytes] = mapped_column(LargeBinary)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    created_by: Mapped[str | None] = mapped_column(String(300), nullable=True)
    # the running analysis (RunningResultOut): None for a file uploaded to …/measurements
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON(none_as_null=True), nullable=True)
    files: Mapped[list[dict[str, Any]] | None] = mapped_column(  # [{name, bytes, text}]
        JSON(none_as_null=True), nullable=True
    )
    points: Mapped[list[dict[str, Any]] | None] = mapped_column(  # the points analysed
        JSON(none_as_null=True), nullable=True
    )
    #: the id of a running measurement stored before the two tables became one (migration
    #: 0011): the running endpoints still answer it; None for every later row
    legacy_id: Mapped[int | None] = mapped_column(Integer, nullable=True, unique=True, index=True)

    @property
    def running_id(self) -> int:
        """The id the running endpoints name this row by: its legacy id, else its id (the
        migration started the ids above every legacy one, so the two never meet)."""
        return self.legacy_id if self.legacy_id is not None else self.id

    @property
    def running_result(self) -> dict[str, Any]:
        """The analysis of a running measurement (ValueError for a row without one)."""
        if self.result is None:
            raise ValueError(f"measurement {self.id} holds no running analysis")
        return self.result


class CacheRow(Base):
    """An analysis result, keyed by the content hash of the effective definition and a hash
    of the request (kind, parameters, core version)."""

    __tablename__ = "analysis_cache"

    definition_hash: Mapped[str] = mapped_column(String(64), primary_key=True)
    request_hash: Mapped[str] = mapped_column(String(64), primary_key=True)
    kind: Mapped[str] = mapped_column(String(32))
    result: Mapped[str] = mapped_column(Text)  # the JSON document, ready to send
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow, index=True)


class ApiKeyRow(Base):
    """An API key: only the SHA-256 of the secret is stored. Revoked keys stay (the audit
    names them) but no longer authenticate. At most one row is ``local`` (the first-start
    local user), revoked or not: a unique partial index says so."""

    __tablename__ = "api_keys"
    __table_args__ = (
        Index(
            "uq_api_keys_local",
            "local",
            unique=True,
            sqlite_where=text("local"),
            postgresql_where=text("local"),
        ),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    role: Mapped[str] = mapped_column(String(16))
    key_hash: Mapped[str] = mapped_column(String(64), unique=True)
    prefix: Mapped[str] = mapped_column(String(16))  # the first characters, to tell keys apart
    local: Mapped[bool] = mapped_column(Boolean, default=False)  # the first-start local user
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    created_by: Mapped[str | None] = mapped_column(String(300), nullable=True)
    last_used_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)
    revoked_at: Mapped[datetime | None] = mapped_column(UTCDateTime(), nullable=True)


class BrowserSessionRow(Base):
    """A signed-in browser: the SHA-256 of its session cookie, its CSRF token, its key."""

    __tablename__ = "browser_sessions"

    token_hash: Mapped[str] = mapped_column(String(64), primary_key=True)
    key_id: Mapped[int] = mapped_column(ForeignKey("api_keys.id", ondelete="CASCADE"), index=True)
    csrf_token: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    expires_at: Mapped[datetime] = mapped_column(UTCDateTime(), index=True)


class SignInTokenRow(Base):
    """A one-time sign-in token (the first-start URL): the SHA-256 of it, for a key."""

    __tablename__ = "signin_tokens"

    token_hash: Mapped[str] = mapped_column(String(64), primary_key=True)
    key_id: Mapped[int] = mapped_column(ForeignKey("api_keys.id", ondelete="CASCADE"), index=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class JobRow(Base):
    """A job of the local backend (the Redis backend keeps its jobs in Redis): its state,
    progress and result, readable by every app instance sharing the database."""

    __tablename__ = "jobs"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    kind: Mapped[str] = mapped_column(String(40))
    state: Mapped[str] = mapped_column(String(16), index=True)
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    message: Mapped[str] = mapped_column(Text, default="")
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    result: Mapped[str | None] = mapped_column(Text, nullable=True, deferred=True)  # read apart
    role: Mapped[str] = mapped_column(String(16))
    created_by: Mapped[str] = mapped_column(String(200))
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    pid: Mapped[int | None] = mapped_column(Integer, nullable=True)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    heartbeat_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class AlarmLimitRow(Base):
    """A limit of one machine: kind severity (mm/s at a channel), factor (identified
    stiffness factor of a group, below) or mode_shift (|%| of a tracked baseline mode)."""

    __tablename__ = "alarm_limits"
    __table_args__ = ({"sqlite_autoincrement": True},)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    machine_id: Mapped[int] = mapped_column(
        ForeignKey("machines.id", ondelete="CASCADE"), index=True
    )
    kind: Mapped[str] = mapped_column(String(16))
    target: Mapped[str] = mapped_column(String(200))
    warning: Mapped[float] = mapped_column(Float)
    alarm: Mapped[float] = mapped_column(Float)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    created_by: Mapped[str | None] = mapped_column(String(300), nullable=True)


class MachineStatusRow(Base):
    """The last status computed for a machine (ok | warning | alarm) and its reasons."""

    __tablename__ = "machine_status"

    machine_id: Mapped[int] = mapped_column(
        ForeignKey("machines.id", ondelete="CASCADE"), primary_key=True
    )
    status: Mapped[str] = mapped_column(String(16))
    reasons: Mapped[list[dict[str, Any]]] = mapped_column(JSON)
    updated_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class WebhookRow(Base):
    """A URL notified when a machine's status changes (machine_id None: every machine);
    the secret signs each body (HMAC-SHA256)."""

    __tablename__ = "webhooks"
    __table_args__ = ({"sqlite_autoincrement": True},)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    machine_id: Mapped[int | None] = mapped_column(
        ForeignKey("machines.id", ondelete="CASCADE"), index=True, nullable=True
    )
    url: Mapped[str] = mapped_column(String(2000))
    secret: Mapped[str] = mapped_column(String(200))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    created_by: Mapped[str | None] = mapped_column(String(300), nullable=True)


class WebhookEventRow(Base):
    """The outbox: one event to deliver to one hook, written with the status change that
    caused it and read by the dispatcher until it is delivered or has failed for good.
    ``next_attempt_at`` is when it is due (while an attempt runs: the end of its lease)."""

    __tablename__ = "webhook_events"
    __table_args__ = (
        Index("ix_webhook_events_due", "state", "next_attempt_at"),
        {"sqlite_autoincrement": True},
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    webhook_id: Mapped[int] = mapped_column(
        ForeignKey("webhooks.id", ondelete="CASCADE"), index=True
    )
    event_id: Mapped[str] = mapped_column(String(64), unique=True)
    machine_id: Mapped[int] = mapped_column(Integer)
    body: Mapped[str] = mapped_column(Text)
    #: pending (an attempt is due at next_attempt_at), delivered, or failed (no more attempts)
    state: Mapped[str] = mapped_column(String(16), default="pending")
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    next_attempt_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)


class WebhookDeliveryRow(Base):
    """One delivery attempt of one event to one hook, with its outcome."""

    __tablename__ = "webhook_deliveries"
    __table_args__ = ({"sqlite_autoincrement": True},)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    webhook_id: Mapped[int] = mapped_column(
        ForeignKey("webhooks.id", ondelete="CASCADE"), index=True
    )
    event_id: Mapped[str] = mapped_column(String(64), index=True)
    machine_id: Mapped[int] = mapped_column(Integer)
    attempt: Mapped[int] = mapped_column(Integer)
    body: Mapped[str] = mapped_column(Text)
    status_code: Mapped[int | None] = mapped_column(Integer, nullable=True)
    ok: Mapped[bool] = mapped_column(Boolean)
    error: Mapped[str] = mapped_column(Text, default="")
    at: Mapped[datetime] = mapped_column(UTCDateTime(), default=utcnow)
