"""Downloads of what a snapshot stored: measurements as UFF58, the modal estimate and the
identification as CSV or JSON (attachments)."""

from __future__ import annotations

from typing import Annotated, Any, Literal
from urllib.parse import quote

from fastapi import APIRouter, Path, Query, Response

from app.services import downloads

from .common import SnapshotId, errors
from .deps import VIEWER, SessionDep

router = APIRouter(prefix="/api/snapshots", tags=["downloads"])

MeasurementId = Annotated[int, Path(ge=1, le=2**62, description="measurement (file) id")]
FormatQuery = Annotated[
    downloads.Format, Query(description="csv: one row per mode or group; json: all fields")
]

_BINARY = {"schema": {"type": "string", "format": "binary"}}  # a file to save
_FILE: dict[int | str, dict[str, Any]] = {
    200: {"content": {"text/csv": _BINARY, "application/json": _BINARY}, "description": "the file"}
}


def _attachment(file: downloads.Download) -> Response:
    name, media_type, content = file
    # the name is already ASCII letters, digits, dots and dashes (services.downloads)
    disposition = f"attachment; filename=\"{name}\"; filename*=UTF-8''{quote(name)}"
    return Response(content, media_type=media_type, headers={"Content-Disposition": disposition})


@router.get(
    "/{snapshot_id}/measurements/{measurement_id}/uff",
    response_class=Response,
    responses={
        200: {"content": {"application/octet-stream": _BINARY}, "description": "UFF58, binary"},
        **errors(404, 422),
    },
    summary="Download an uploaded measurement as a universal file (UFF58: FRFs or time "
    "records), whatever format it was uploaded in",
    dependencies=[VIEWER],
)
def measurement_uff(
    snapshot_id: SnapshotId, measurement_id: MeasurementId, session: SessionDep
) -> Response:
    return _attachment(downloads.measurement_uff(session, snapshot_id, measurement_id))


ResultPath = Annotated[
    Literal["modal-estimate", "identification"],
    Path(description="which stored result: the modal estimate or the identification"),
]


@router.get(
    "/{snapshot_id}/{result}/download",
    response_class=Response,
    responses=_FILE | errors(404, 422),
    summary="Download the snapshot's modal estimate (CSV: one row per mode, with its shape) "
    "or identification (CSV: one row per group: factors, intervals, status, verdict); "
    "JSON: every field",
    dependencies=[VIEWER],
)
def result_download(
    snapshot_id: SnapshotId, result: ResultPath, session: SessionDep, format: FormatQuery = "csv"
) -> Response:
    if result == "modal-estimate":
        return _attachment(downloads.estimate_file(session, snapshot_id, format))
    return _attachment(downloads.identification_file(session, snapshot_id, format))
