"""/api/keys: API keys (admin), and /api/whoami: the caller."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Response

from app.db.models import ApiKeyRow
from app.schemas import KeyCreate, KeyCreated, KeyOut, WhoAmI
from app.services import auth

from .common import errors
from .deps import ADMIN, VIEWER, ActorDep, PrincipalDep, SessionDep

router = APIRouter(prefix="/api", tags=["keys"])

KeyId = Annotated[int, Path(ge=1, le=2**62, description="key id")]
Confirm = Annotated[
    bool, Query(description="true to revoke the caller's own key (it signs the caller out)")
]


def key_out(row: ApiKeyRow) -> KeyOut:
    return KeyOut.model_validate(row, from_attributes=True)


@router.get("/keys", response_model=list[KeyOut], summary="List API keys", dependencies=[ADMIN])
def list_keys(session: SessionDep) -> list[KeyOut]:
    return [key_out(k) for k in auth.list_keys(session)]


@router.post(
    "/keys",
    status_code=201,
    response_model=KeyCreated,
    responses=errors(422),
    summary="Create an API key; the answer holds the key, shown this once",
    dependencies=[ADMIN],
)
def create_key(request: KeyCreate, session: SessionDep, actor: ActorDep) -> KeyCreated:
    row, secret = auth.create_key(session, request.name, request.role, actor)
    return KeyCreated(**key_out(row).model_dump(), key=secret)


@router.delete(
    "/keys/{key_id}",
    status_code=204,
    responses=errors(404, 409),
    summary="Revoke an API key (it stays listed, with revoked_at); ends its browser sessions",
    description="Refused (409) for the last admin key (create another admin key first), "
    "and for the caller's own key unless `confirm=true`.",
    dependencies=[ADMIN],
)
def revoke_key(
    key_id: KeyId,
    session: SessionDep,
    principal: PrincipalDep,
    confirm: Confirm = False,
) -> Response:
    auth.revoke_key(session, key_id, caller=principal.key_id, confirm=confirm)
    return Response(status_code=204)


@router.get(
    "/whoami", response_model=WhoAmI, summary="The caller: key, role", dependencies=[VIEWER]
)
def whoami(principal: PrincipalDep) -> WhoAmI:
    return WhoAmI(
        key_id=principal.key_id,
        name=principal.name,
        role=principal.role,
        via=principal.via,
        actor=principal.actor,
    )
