"""Webhooks (admin): URLs notified when a machine's status changes, and their deliveries."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response
from fastapi.concurrency import run_in_threadpool

from app.db.models import WebhookRow
from app.schemas.alarms import DeliveryOut, WebhookCreated, WebhookIn, WebhookOut
from app.services import webhooks

from .common import errors
from .deps import ADMIN, ActorDep, SessionDep, SettingsDep

router = APIRouter(prefix="/api/webhooks", tags=["webhooks"])

HookId = Annotated[int, Path(ge=1, le=2**62, description="webhook id")]


def _out(row: WebhookRow) -> WebhookOut:
    return WebhookOut(
        id=row.id,
        url=row.url,
        machine_id=row.machine_id,
        created_at=row.created_at,
        created_by=row.created_by,
    )


@router.get("", response_model=list[WebhookOut], summary="Every webhook", dependencies=[ADMIN])
def list_hooks(session: SessionDep) -> list[WebhookOut]:
    return [_out(r) for r in webhooks.list_hooks(session)]


@router.post(
    "",
    response_model=WebhookCreated,
    status_code=201,
    responses=errors(404, 422),
    summary="Add a webhook for one machine or all; the signing secret is shown once",
    dependencies=[ADMIN],
)
async def add_hook(
    body: WebhookIn, session: SessionDep, settings: SettingsDep, actor: ActorDep
) -> WebhookCreated:
    row = await run_in_threadpool(webhooks.create_hook, session, settings, body, actor)
    return WebhookCreated(**_out(row).model_dump(), secret=row.secret)


@router.delete(
    "/{hook_id}",
    status_code=204,
    responses=errors(404),
    summary="Remove a webhook",
    dependencies=[ADMIN],
)
def delete_hook(hook_id: HookId, session: SessionDep) -> Response:
    webhooks.delete_hook(session, hook_id)
    return Response(status_code=204)


@router.get(
    "/{hook_id}/deliveries",
    response_model=list[DeliveryOut],
    responses=errors(404),
    summary="Every delivery attempt to a webhook, oldest first",
    dependencies=[ADMIN],
)
def list_deliveries(hook_id: HookId, session: SessionDep) -> list[DeliveryOut]:
    return [
        DeliveryOut(
            id=d.id,
            webhook_id=d.webhook_id,
            event_id=d.event_id,
            machine_id=d.machine_id,
            attempt=d.attempt,
            status_code=d.status_code,
            ok=d.ok,
            error=d.error,
            at=d.at,
            body=d.body,
        )
        for d in webhooks.deliveries(session, hook_id)
    ]
