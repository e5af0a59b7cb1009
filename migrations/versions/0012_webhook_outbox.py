"""the webhook outbox: each event to each hook is a row before it is sent

An event is written with the status change that caused it (one transaction), then read by
the dispatcher: ``state`` pending (an attempt is due at ``next_attempt_at``), delivered or
failed; ``attempts`` counts the attempts made, each of which is also a webhook_deliveries
row. A restart finds the pending rows again. Events of deliveries made before this
revision are not rebuilt (they were sent or lost already).

Revision ID: 0012_webhook_outbox
Revises: 0011_one_running_store
Create Date: 2026-12-24 15:50:00
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0012_webhook_outbox"
down_revision: str | None = "0011_one_running_store"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    op.create_table(
        "webhook_events",
        sa.Column("id", sa.Integer(), primary_key=True),
        sa.Column(
            "webhook_id",
            sa.Integer(),
            sa.ForeignKey("webhooks.id", ondelete="CASCADE"),
            nullable=False,
            index=True,
        ),
        sa.Column("event_id", sa.String(64), nullable=False, unique=True),
        sa.Column("machine_id", sa.Integer(), nullable=False),
        sa.Column("body", sa.Text(), nullable=False),
        sa.Column("state", sa.String(16), nullable=False),
        sa.Column("attempts", sa.Integer(), nullable=False),
        sa.Column("next_attempt_at", sa.DateTime(timezone=True), nullable=False),
        sa.Column("created_at", sa.DateTime(timezone=True), nullable=False),
        sqlite_autoincrement=True,
    )
    op.create_index("ix_webhook_events_due", "webhook_events", ["state", "next_attempt_at"])


def downgrade() -> None:
    op.drop_index("ix_webhook_events_due", table_name="webhook_events")
    op.drop_table("webhook_events")
