"""Every dependency more than one router uses: settings, a database session and the session
factory, the roles (who may call) and the caller, and an analysis's offer to become a job.

The authentication itself (bearer keys, session cookies, CSRF) is in :mod:`.security`.
"""

# no `from __future__ import annotations`: the offer closures need real annotations

from collections.abc import AsyncIterator, Callable
from typing import Annotated, Any, TypeVar

from fastapi import Depends, Header, Request, Response
from sqlalchemy.orm import Session

from app.config import Settings
from app.db.session import SessionFactory
from app.services import auth
from app.services.offer import Backend, Offer

from .security import require_admin, require_engineer, require_viewer

_T = TypeVar("_T")


# async: FastAPI would run a plain function in the thread pool, a hop per dependency
async def get_settings(request: Request) -> Settings:
    settings: Settings = request.app.state.settings
    return settings


async def get_session(request: Request) -> AsyncIterator[Session]:
    """A session; it opens a connection only when used (in the route's worker thread)."""
    session: Session = request.app.state.session_factory()
    try:
        yield session
    finally:
        session.close()


async def get_session_factory(request: Request) -> SessionFactory:
    """The app's session factory, for work that outlives the request's session (the
    webhook deliveries a status change queues)."""
    factory: SessionFactory = request.app.state.session_factory
    return factory


def in_session(factory: SessionFactory, call: Callable[..., _T], *args: Any) -> _T:
    """``call(session, *args)`` in a session of its own, closed after: for a route that
    hands its work to threads (a cache hit's read, then maybe the analysis), so that a hit
    costs no request-long session dependency."""
    with factory() as session:
        return call(session, *args)


SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_session)]
SessionFactoryDep = Annotated[SessionFactory, Depends(get_session_factory)]

# ------------------------------------------------------------------- roles and the caller

# put one of these in a route's ``dependencies``
VIEWER = Depends(require_viewer)
ENGINEER = Depends(require_engineer)
ADMIN = Depends(require_admin)


async def current_principal(request: Request) -> auth.Principal:
    """The principal the route's role dependency authenticated."""
    principal: auth.Principal = request.state.principal
    return principal


async def current_actor(request: Request) -> str:
    """The audit label of the caller (see Principal.actor)."""
    return (await current_principal(request)).actor


PrincipalDep = Annotated[auth.Principal, Depends(current_principal)]
ActorDep = Annotated[str, Depends(current_actor)]

# ------------------------------------------------------------------------------- jobs


async def get_backend(request: Request) -> Backend:
    backend: Backend = request.app.state.jobs
    return backend


BackendDep = Annotated[Backend, Depends(get_backend)]


def prefers_async(headers: list[str] | None) -> bool:
    """Whether the Prefer headers ask for ``respond-async`` (RFC 7240; tokens are
    case-insensitive, several may be listed, in one header or many)."""
    for header in headers or []:
        for item in header.split(","):
            if item.split(";")[0].split("=")[0].strip().lower() == "respond-async":
                return True
    return False


#: The Prefer header, declared on every operation that may answer 202, so generated
#: clients can ask for a job.
PreferHeader = Annotated[
    # documented as one string (a header's value on the wire); the offer reads every
    # Prefer header the request carries (RFC 7240 allows several)
    str | None,
    Header(
        description="RFC 7240; 'respond-async' asks for a job: 202 Accepted with Location "
        "(the job), whatever the request's cost",
        examples=["respond-async"],
    ),
]


def _offer(role: auth.Role) -> object:
    # one dependency reading the app's state, not one per part: FastAPI's solving costs
    # about 20 µs a dependency, a tenth of a cached answer's time
    async def dependency(request: Request, prefer: PreferHeader = None) -> Offer:
        state, principal = request.app.state, request.state.principal
        wants_job = prefers_async(request.headers.getlist("prefer"))
        return Offer(state.jobs, state.settings, wants_job, role, principal.actor, principal.key_id)

    dependency.__name__ = f"offer_{role}"
    return Depends(dependency)


#: The job offer of an analysis a viewer may run / of one that needs an engineer.
ViewerOffer = Annotated[Offer, _offer("viewer")]
EngineerOffer = Annotated[Offer, _offer("engineer")]


def json_text(text: str, status_code: int = 200) -> Response:
    """A response whose body is JSON text made by the services (not re-encoded)."""
    return Response(content=text, media_type="application/json", status_code=status_code)
