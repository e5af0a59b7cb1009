"""/api/snapshots/{id}/measurements and /modal-estimate: uploaded files and EMA."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Response, UploadFile
from fastapi.concurrency import run_in_threadpool

from app.db.models import MeasurementRow
from app.schemas.measurements import MeasurementOut, ModalEstimateOut, ModalEstimateRequest
from app.services import measurements
from app.services.offer import Accepted

from .common import SnapshotId, errors
from .deps import (
    ENGINEER,
    VIEWER,
    ActorDep,
    EngineerOffer,
    SessionDep,
    SessionFactoryDep,
    SettingsDep,
    json_text,
)
from .jobs import ACCEPTED, accepted
from .uploads import spooled

router = APIRouter(prefix="/api/snapshots", tags=["measurements"])


def _out(row: MeasurementRow) -> MeasurementOut:
    return MeasurementOut.model_validate(row, from_attributes=True)


@router.post(
    "/{snapshot_id}/measurements",
    status_code=201,
    response_model=list[MeasurementOut],
    responses=errors(404, 413, 422, 503, 507),
    summary="Upload measured data: UFF58 FRFs or time records, or CSV (multipart, files)",
    dependencies=[ENGINEER],
)
async def upload(
    snapshot_id: SnapshotId,
    files: Annotated[
        list[UploadFile],
        File(
            description="one or more files: UFF58 FRFs (function type 4), force/response "
            "time records (type 1: H1 FRFs), running records (type 1, no force), or CSV"
        ),
    ],
    session: SessionDep,
    settings: SettingsDep,
    factory: SessionFactoryDep,
    actor: ActorDep,
    speed_rpm: Annotated[
        float | None,
        Form(ge=0, le=1e6, allow_inf_nan=False, description="drive speed of running records, rpm"),
    ] = None,
) -> list[MeasurementOut]:
    async with spooled(files) as paths:
        rows = await run_in_threadpool(
            measurements.store_measurements,
            session,
            settings,
            factory,
            snapshot_id,
            paths,
            actor,
            speed_rpm,
        )
    return [_out(r) for r in rows]


@router.get(
    "/{snapshot_id}/measurements",
    response_model=list[MeasurementOut],
    responses=errors(404),
    summary="A snapshot's uploaded measurements",
    dependencies=[VIEWER],
)
def list_measurements(snapshot_id: SnapshotId, session: SessionDep) -> list[MeasurementOut]:
    return [_out(r) for r in measurements.list_measurements(session, snapshot_id)]


@router.post(
    "/{snapshot_id}/modal-estimate",
    response_model=ModalEstimateOut,
    responses={**errors(404, 413, 422, 503), **ACCEPTED},
    summary="Modal parameters from the snapshot's FRFs (pLSCF, weighted LSFD), stored as its "
    "measured data; a job (202, progress by band and model order) with Prefer: respond-async",
    dependencies=[ENGINEER],
)
def modal_estimate(
    snapshot_id: SnapshotId,
    request: ModalEstimateRequest,
    session: SessionDep,
    settings: SettingsDep,
    actor: ActorDep,
    offer: EngineerOffer,
) -> Response:
    result = measurements.estimate_or_submit(
        session, settings, snapshot_id, request.model_dump(), actor, offer
    )
    if isinstance(result, Accepted):
        return accepted(result)
    return json_text(ModalEstimateOut.model_validate(result).model_dump_json())


@router.get(
    "/{snapshot_id}/modal-estimate",
    response_model=ModalEstimateOut,
    responses=errors(404),
    summary="The snapshot's stored modal estimate",
    dependencies=[VIEWER],
)
def get_modal_estimate(snapshot_id: SnapshotId, session: SessionDep) -> Response:
    stored = measurements.stored_estimate(session, snapshot_id)
    return json_text(ModalEstimateOut.model_validate(stored).model_dump_json())
