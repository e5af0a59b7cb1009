"""/api/snapshots/{id}: read or delete one condition snapshot."""

from __future__ import annotations

from fastapi import APIRouter, Response

from app.schemas import SnapshotOut
from app.services import snapshots

from .common import SnapshotId, errors
from .deps import ADMIN, VIEWER, SessionDep, SessionFactoryDep, SettingsDep
from .machines import snapshot_detail

router = APIRouter(prefix="/api/snapshots", tags=["snapshots"])


@router.get(
    "/{snapshot_id}",
    response_model=SnapshotOut,
    responses=errors(404),
    summary="A snapshot with its results (the modal JSON)",
    dependencies=[VIEWER],
)
def get_snapshot(snapshot_id: SnapshotId, session: SessionDep) -> SnapshotOut:
    return snapshot_detail(snapshots.get_snapshot(session, snapshot_id))


@router.delete("/{snapshot_id}", status_code=204, responses=errors(404), dependencies=[ADMIN])
def delete_snapshot(
    snapshot_id: SnapshotId, session: SessionDep, settings: SettingsDep, factory: SessionFactoryDep
) -> Response:
    """Delete the snapshot; its machine's status is re-judged without it."""
    snapshots.delete_snapshot(session, settings, factory, snapshot_id)
    return Response(status_code=204)
