"""/api/machines: CRUD with revisions and ETags, analyses and snapshots of stored machines."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Body, Header, Query, Response
from fastapi.concurrency import run_in_threadpool

from app.db.models import MachineRow, RevisionRow, SnapshotRow
from app.dynamics.model import dof_labels
from app.schemas import (
    MachineDefinition,
    MachineOut,
    MachineSummary,
    ModalRequest,
    ModalResultOut,
    ResponseRequest,
    ResponseResultOut,
    RevisionDiffOut,
    RevisionOut,
    RevisionSummary,
    SnapshotCreate,
    SnapshotOut,
    SnapshotSummary,
)
from app.services import analysis, machines, revisions, snapshots

from .common import MachineId, RevisionNumber, errors
from .deps import (
    ADMIN,
    ENGINEER,
    VIEWER,
    ActorDep,
    SessionDep,
    SessionFactoryDep,
    SettingsDep,
    ViewerOffer,
    in_session,
    json_text,
)
from .jobs import ACCEPTED, answer
from .probes import off_loop

router = APIRouter(prefix="/api/machines", tags=["machines"])

COMMENT_MAX = 500
Comment = Annotated[
    str,
    Query(max_length=COMMENT_MAX, description="why this revision is made (optional)"),
]


def summary(m: MachineRow) -> MachineSummary:
    return MachineSummary(
        id=m.id, name=m.name, revision=m.revision, created_at=m.created_at, updated_at=m.updated_at
    )


def labels_of(definition: dict[str, Any]) -> list[str]:
    return dof_labels([b["name"] for b in definition["bodies"]])


def detail(m: MachineRow, rev: RevisionRow) -> MachineOut:
    return MachineOut(
        **summary(m).model_dump(), definition=rev.definition, dof_labels=labels_of(rev.definition)
    )


def revision_summary(r: RevisionRow) -> RevisionSummary:
    return RevisionSummary(
        revision=r.number,
        name=r.definition["name"],
        content_hash=r.content_hash,
        created_at=r.created_at,
        created_by=r.created_by,
        comment=r.comment,
    )


def snapshot_summary(s: SnapshotRow) -> SnapshotSummary:
    return SnapshotSummary(
        id=s.id,
        machine_id=s.machine_id,
        revision=s.revision.number,
        label=s.label,
        taken_at=s.taken_at,
        notes=s.notes,
        created_at=s.created_at,
        created_by=s.created_by,
    )


def snapshot_detail(s: SnapshotRow) -> SnapshotOut:
    return SnapshotOut(
        **snapshot_summary(s).model_dump(),
        condition=s.condition,
        measured=s.measured,
        results=s.results,
        identification=s.identification,
        measured_by=s.measured_by,
        measured_at=s.measured_when,
        identified_by=s.identified_by,
    )


def _headers(response: Response, m: MachineRow) -> None:
    response.headers["ETag"] = machines.etag(m)


@router.get("", response_model=list[MachineSummary], summary="List machines", dependencies=[VIEWER])
def list_machines(session: SessionDep) -> list[MachineSummary]:
    return [summary(m) for m in machines.list_machines(session)]


@router.post(
    "",
    status_code=201,
    response_model=MachineOut,
    responses=errors(409, 413, 422),
    summary="Store a new machine (revision 1)",
    dependencies=[ENGINEER],
)
def create_machine(
    definition: MachineDefinition,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
    actor: ActorDep,
    comment: Comment = "",
) -> MachineOut:
    m, rev = machines.create_machine(session, definition.core_dict(), settings, actor, comment)
    _headers(response, m)
    response.headers["Location"] = f"/api/machines/{m.id}"
    return detail(m, rev)


@router.get(
    "/{machine_id}",
    response_model=MachineOut,
    responses=errors(404),
    summary="A machine and its current definition; ETag for If-Match",
    dependencies=[VIEWER],
)
def get_machine(machine_id: MachineId, response: Response, session: SessionDep) -> MachineOut:
    m, rev = machines.machine_with_definition(session, machine_id)
    _headers(response, m)
    return detail(m, rev)


@router.put(
    "/{machine_id}",
    response_model=MachineOut,
    responses=errors(404, 409, 412, 413, 422, 428),
    summary="Edit a machine: revision n + 1; needs If-Match",
    dependencies=[ENGINEER],
)
def update_machine(
    machine_id: MachineId,
    definition: MachineDefinition,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
    actor: ActorDep,
    if_match: Annotated[str | None, Header(description="the ETag of GET")] = None,
    comment: Comment = "",
) -> MachineOut:
    m, rev = machines.update_machine(
        session, machine_id, definition.core_dict(), if_match, settings, actor, comment
    )
    _headers(response, m)
    return detail(m, rev)


@router.delete(
    "/{machine_id}",
    status_code=204,
    responses=errors(404),
    summary="Delete a machine with its revisions and snapshots",
    dependencies=[ADMIN],
)
def delete_machine(machine_id: MachineId, session: SessionDep) -> Response:
    machines.delete_machine(session, machine_id)
    return Response(status_code=204)


@router.get(
    "/{machine_id}/revisions",
    response_model=list[RevisionSummary],
    responses=errors(404),
    summary="The revision history",
    dependencies=[VIEWER],
)
def list_revisions(machine_id: MachineId, session: SessionDep) -> list[RevisionSummary]:
    return [revision_summary(r) for r in machines.list_revisions(session, machine_id)]


@router.get(
    "/{machine_id}/revisions/{number}",
    response_model=RevisionOut,
    responses=errors(404),
    summary="One revision's definition",
    dependencies=[VIEWER],
)
def get_revision(machine_id: MachineId, number: RevisionNumber, session: SessionDep) -> RevisionOut:
    r = machines.read_revision(session, machine_id, number)
    return RevisionOut(
        **revision_summary(r).model_dump(),
        definition=r.definition,
        dof_labels=labels_of(r.definition),
    )


@router.get(
    "/{machine_id}/revisions/{a}/diff/{b}",
    response_model=RevisionDiffOut,
    responses=errors(404, 422),
    summary="Revision a → b: the fields changed (old → new, in words) and the modal shift",
    dependencies=[VIEWER],
)
def diff_revisions(
    machine_id: MachineId,
    a: RevisionNumber,
    b: RevisionNumber,
    session: SessionDep,
    settings: SettingsDep,
) -> RevisionDiffOut:
    return RevisionDiffOut.model_validate(revisions.diff(session, settings, machine_id, a, b))


@router.post(
    "/{machine_id}/modal",
    response_model=ModalResultOut,
    responses={**errors(404, 413, 422, 503), **ACCEPTED},
    summary="Modal analysis: undamped and damped modes (cached)",
    dependencies=[VIEWER],
)
async def modal(
    machine_id: MachineId,
    factory: SessionFactoryDep,
    offer: ViewerOffer,
    request: Annotated[ModalRequest | None, Body()] = None,
) -> Response:
    req = request or ModalRequest()
    # a cache hit is one indexed read on a probe thread (off the event loop, not queued
    # behind analyses); a miss computes in a worker thread
    look = await off_loop(in_session, factory, analysis.lookup_modal, machine_id, req)
    if look.hit is not None:
        return json_text(look.hit)
    compute = analysis.compute_modal
    return answer(
        await run_in_threadpool(in_session, factory, compute, offer.settings, look, req, offer)
    )


@router.post(
    "/{machine_id}/response",
    response_model=ResponseResultOut,
    responses={**errors(404, 413, 422, 503), **ACCEPTED},
    summary="Free damped response q(t), v(t) (cached)",
    dependencies=[VIEWER],
)
async def response(
    machine_id: MachineId,
    request: ResponseRequest,
    factory: SessionFactoryDep,
    offer: ViewerOffer,
) -> Response:
    look = await off_loop(in_session, factory, analysis.lookup_response, machine_id, request)
    if look.hit is not None:
        return json_text(look.hit)
    compute, settings = analysis.compute_response, offer.settings
    return answer(
        await run_in_threadpool(in_session, factory, compute, settings, look, request, offer)
    )


@router.post(
    "/{machine_id}/snapshots",
    status_code=201,
    response_model=SnapshotOut,
    responses=errors(404, 413, 422, 503),
    summary="Store a condition snapshot with its computed modal results",
    dependencies=[ENGINEER],
)
def create_snapshot(
    machine_id: MachineId,
    snapshot: SnapshotCreate,
    response: Response,
    session: SessionDep,
    settings: SettingsDep,
    factory: SessionFactoryDep,
    actor: ActorDep,
) -> SnapshotOut:
    row = snapshots.create_snapshot(session, settings, factory, machine_id, snapshot, actor)
    response.headers["Location"] = f"/api/snapshots/{row.id}"
    return snapshot_detail(row)


@router.get(
    "/{machine_id}/snapshots",
    response_model=list[SnapshotSummary],
    responses=errors(404),
    summary="A machine's snapshots, by taken_at",
    dependencies=[VIEWER],
)
def list_snapshots(machine_id: MachineId, session: SessionDep) -> list[SnapshotSummary]:
    return [snapshot_summary(s) for s in snapshots.list_snapshots(session, machine_id)]
