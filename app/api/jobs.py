"""/api/jobs: the state, progress and result of long analyses, and their cancellation;
the batch jobs; and what the analysis routes need to answer 202 Accepted."""

# no `from __future__ import annotations`: the dependency closures need real annotations

from typing import Annotated, Any, Literal

from fastapi import APIRouter, Path, Response
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from app.errors import Conflict
from app.schemas import (
    CampbellResultOut,
    FrfResultOut,
    HarmonicResultOut,
    IdentificationOut,
    ModalResultOut,
    PlotlyFigure,
    ResponseResultOut,
    UnbalanceResultOut,
    ZonesResultOut,
)
from app.schemas.design import IsolatorDesignOut, ToleranceOut
from app.schemas.measurements import ModalEstimateOut
from app.schemas.statics import TransmittedResultOut
from app.services.machines import machine_with_definition
from app.services.offer import Accepted, JobStatus

from .common import MachineId, errors
from .deps import ENGINEER, VIEWER, BackendDep, EngineerOffer, PrincipalDep, SessionDep, json_text
from .security import Forbidden

router = APIRouter(tags=["jobs"])

JobId = Annotated[
    str, Path(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9-]+$", description="job id")
]


class JobOut(BaseModel):
    """A job: its state, progress and, when done, where its result is."""

    id: str
    kind: str = Field(description="the analysis (modal, unbalance, …) or batch it runs")
    state: Literal["queued", "running", "done", "failed", "cancelled"]
    progress: float = Field(ge=0, le=1, description="fraction done")
    message: str = Field(description="what it is doing now")
    result_url: str | None = Field(None, description="GET it for the result (state done)")
    error: str | None = Field(None, description="why it failed (state failed)")


class BatchItem(BaseModel):
    """One item of a batch job: what it was, whether it worked, and its figures."""

    model_config = {"extra": "allow"}

    item: str = Field(description="the machine or snapshot, in words")
    ok: bool
    error: str | None = Field(None, description="why this item failed")


class BatchOut(BaseModel):
    """A batch job's summary."""

    items: list[BatchItem]
    done: int = Field(description="items that worked")
    failed: int = Field(description="items that failed")


#: A job's result: the body of the synchronous analysis (or chart) it ran, or a batch's
#: summary.
JobResult = (
    ModalResultOut
    | ResponseResultOut
    | HarmonicResultOut
    | FrfResultOut
    | UnbalanceResultOut
    | ZonesResultOut
    | CampbellResultOut
    | IdentificationOut
    | ModalEstimateOut
    | TransmittedResultOut
    | ToleranceOut
    | IsolatorDesignOut
    | BatchOut
    | PlotlyFigure
)


def job_out(status: JobStatus) -> JobOut:
    return JobOut(
        id=status.id,
        kind=status.kind,
        state=status.state,
        progress=min(1.0, max(0.0, status.progress)),
        message=status.message,
        result_url=f"/api/jobs/{status.id}/result" if status.state == "done" else None,
        error=status.error,
    )


#: The 202 answer in the OpenAPI document of a route that may become a job, and the 429
#: of a job cap.
ACCEPTED: dict[int | str, dict[str, Any]] = {
    202: {
        "model": JobOut,
        "description": "taken as a job (Prefer: respond-async, or a cost over "
        "JOB_SYNC_MAX_COST): poll Location",
    },
    **errors(429),
}


def accepted(job: Accepted) -> Response:
    """202 Accepted with Location: the job (and Preference-Applied when it was asked for)."""
    headers = {"Location": f"/api/jobs/{job.job.id}"}
    if job.prefer_async:
        headers["Preference-Applied"] = "respond-async"
    response = json_text(job_out(job.job).model_dump_json(), status_code=202)
    response.headers.update(headers)
    return response


def answer(result: str | Accepted) -> Response:
    """An analysis route's answer: its JSON, or 202 for a job."""
    return accepted(result) if isinstance(result, Accepted) else json_text(result)


@router.get(
    "/api/jobs/{job_id}",
    response_model=JobOut,
    responses=errors(404, 422),
    summary="A job's state and progress",
    dependencies=[VIEWER],
)
def get_job(job_id: JobId, backend: BackendDep) -> JobOut:
    return job_out(backend.status(job_id))


@router.get(
    "/api/jobs/{job_id}/result",
    response_model=JobResult,
    responses={**errors(404, 409, 422), 200: {"description": "the analysis's own answer"}},
    summary="A finished job's result: the body the synchronous analysis answers",
    dependencies=[VIEWER],
)
def get_result(job_id: JobId, backend: BackendDep) -> Response:
    text = backend.result(job_id)
    if text is None:
        state = backend.status(job_id)
        raise Conflict(f"job {job_id} is {state.state}: it has no result", "state")
    return json_text(text)


@router.delete(
    "/api/jobs/{job_id}",
    response_model=JobOut,
    responses=errors(403, 404, 422),
    summary="Cancel a job: its work stops (a finished job stays as it is)",
    dependencies=[VIEWER],
)
def cancel_job(job_id: JobId, backend: BackendDep, principal: PrincipalDep) -> JobOut:
    status = backend.status(job_id)
    if not principal.allows(status.role):
        raise Forbidden(f"cancelling this job needs the {status.role} role", "")
    return job_out(backend.cancel(job_id))


@router.post(
    "/api/batch/reanalyse",
    status_code=202,
    response_model=JobOut,
    responses=errors(429, 503),
    summary="Re-analyse every machine's current revision (e.g. after a solver upgrade): a job",
    dependencies=[ENGINEER],
)
async def batch_reanalyse(offer: EngineerOffer) -> Response:
    return accepted(await run_in_threadpool(offer.submit, {"task": "reanalyse"}, "reanalyse"))


@router.post(
    "/api/machines/{machine_id}/batch/reidentify",
    status_code=202,
    response_model=JobOut,
    responses=errors(404, 422, 429, 503),
    summary="Re-identify every snapshot of a machine that has measured data: a job",
    dependencies=[ENGINEER],
)
def batch_reidentify(
    machine_id: MachineId, offer: EngineerOffer, principal: PrincipalDep, session: SessionDep
) -> Response:
    machine_with_definition(session, machine_id)  # 404 now, not a failed job
    spec = {"task": "reidentify", "machine_id": machine_id, "actor": principal.actor}
    return accepted(offer.submit(spec, "reidentify"))
