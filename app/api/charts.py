"""/api/machines/{id}/charts/{kind}: Plotly figures as JSON ({"data", "layout"})."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response
from fastapi.concurrency import run_in_threadpool
from starlette.convertors import StringConvertor, register_url_convertor

from app.schemas import PlotlyFigure
from app.services.charts import ChartKind, chart_json, lookup_chart

from .common import MachineId, errors
from .deps import VIEWER, SessionFactoryDep, SettingsDep, in_session, json_text
from .probes import off_loop

router = APIRouter(prefix="/api/machines", tags=["charts"])


class _GetChart(StringConvertor):
    """A chart kind in a GET path: any segment but the POST-only charts (their GET is then
    405 with Allow: POST, not this route's 422 for an unknown kind) and the running
    vibration's waterfall (its own route), so this router can be matched first."""

    regex = "(?!(?:frf|unbalance|campbell|transmitted|isolator-design|waterfall)$)[^/]+"


register_url_convertor("get_chart", _GetChart())

#: Repeated query parameters: DOF labels to plot (more lines than this make no readable
#: chart), and initial values (one per DOF of a machine of 100 bodies).
CHART_DOFS_MAX = 60
QUERY_LIST_MAX = 600


@router.get(
    "/{machine_id}/charts/{kind:get_chart}",
    response_model=PlotlyFigure,
    responses=errors(404, 422, 503),
    summary="A Plotly chart: frequencies, mode, energy, response, snapshots, compare, mac, …",
    dependencies=[VIEWER],
)
async def chart(
    machine_id: MachineId,
    kind: ChartKind,
    factory: SessionFactoryDep,
    settings: SettingsDep,
    method: Literal["exact", "paper"] = "exact",
    revision: Annotated[int | None, Query(ge=1, le=2**62)] = None,
    index: Annotated[int, Query(ge=1, le=10**6, description="mode, 1-based")] = 1,
    scale: Annotated[
        float | None, Query(gt=0, allow_inf_nan=False, description="mode displacement scale")
    ] = None,
    initial: Annotated[
        list[str], Query(max_length=QUERY_LIST_MAX, description="q(0) as LABEL=VALUE, repeatable")
    ] = [],  # noqa: B006
    initial_velocity: Annotated[
        list[str], Query(max_length=QUERY_LIST_MAX, description="q̇(0) as LABEL=VALUE")
    ] = [],  # noqa: B006
    t_end: Annotated[float, Query(gt=0, allow_inf_nan=False, description="s")] = 2.0,
    samples: Annotated[int, Query(ge=2, le=10**7)] = 1001,
    dofs: Annotated[
        list[str],
        Query(max_length=CHART_DOFS_MAX, description="DOF labels to plot, repeatable"),
    ] = [],  # noqa: B006
    quantity: Literal["q", "v"] = "q",
    envelope: bool = False,
    frames: Annotated[int, Query(ge=0, le=120, description="animation frames")] = 24,
    a: Annotated[
        int | None, Query(ge=1, le=2**62, description="snapshot id (compare, mac, identification)")
    ] = None,
    b: Annotated[
        int | None,
        Query(ge=1, le=2**62, description="snapshot id (compare, mac); omitted: the baseline"),
    ] = None,
) -> Response:
    params = {
        "method": method,
        "revision": revision,
        "index": index,
        "scale": scale,
        "initial": initial,
        "initial_velocity": initial_velocity,
        "t_end": t_end,
        "samples": samples,
        "dofs": dofs,
        "quantity": quantity,
        "envelope": envelope,
        "frames": frames,
        "a": a,
        "b": b,
    }
    # a cached chart is one indexed read on a probe thread (off the event loop), its JSON
    # text as stored; drawing (and any analysis it needs) runs in a worker thread
    look = await off_loop(in_session, factory, lookup_chart, machine_id, kind, params)
    if look is not None and look.hit is not None:
        return json_text(look.hit)
    return json_text(
        await run_in_threadpool(in_session, factory, chart_json, settings, machine_id, kind, params)
    )
