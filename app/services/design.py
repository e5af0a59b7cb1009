"""Design studies of stored machines: isolator selection and tolerance (cached per
revision and request; a job when the client asks or the cost is over JOB_SYNC_MAX_COST)."""

from __future__ import annotations

import json
from typing import Literal

from sqlalchemy.orm import Session

from app import figures
from app.config import Settings
from app.dynamics.campbell import CampbellResult
from app.schemas import CampbellRequest
from app.schemas.design import IsolatorDesignRequest, ToleranceRequest

from . import workers
from .analysis import stored_analysis
from .offer import Accepted, Offer

Kind = Literal["tolerance", "isolator-design"]


def study(
    session: Session,
    settings: Settings,
    machine_id: int,
    kind: Kind,
    req: ToleranceRequest | IsolatorDesignRequest,
    offer: Offer | None = None,
) -> str | Accepted:
    """The study of the machine's revision as JSON text, from the cache when repeated; a
    job on a miss when ``offer`` takes it (the limits are checked before any work)."""
    params = req.model_dump(exclude={"revision"})
    return stored_analysis(session, settings, machine_id, req.revision, kind, params, offer)


#: The Campbell diagram the Operating view draws (its request, for the same cache entry).
CAMPBELL = CampbellRequest(speeds=60)


def design_chart(
    session: Session, settings: Settings, machine_id: int, req: IsolatorDesignRequest
) -> str:
    """The design's Campbell diagram before and after, as a Plotly figure's JSON text: the
    design and the machine's diagram through the cache, the design's diagram computed."""
    text = study(session, settings, machine_id, "isolator-design", req)
    assert isinstance(text, str)  # no offer: never a job
    design = json.loads(text)
    params = CAMPBELL.model_dump(exclude={"revision"})
    before = stored_analysis(session, settings, machine_id, req.revision, "campbell", params)
    assert isinstance(before, str)
    after = workers.execute("campbell", design["definition"], params, settings)
    figure = figures.design_campbell_figure(
        CampbellResult.from_dict(json.loads(before)),
        CampbellResult.from_dict(json.loads(after)),
        str(design["definition"]["name"]),
    )
    return figures.figure_json(figure)
