"""Request-scoped dependencies: settings and a database session."""

from __future__ import annotations

from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import Depends, Request, Response
from sqlalchemy.orm import Session

from app.config import Settings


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


SettingsDep = Annotated[Settings, Depends(get_settings)]
SessionDep = Annotated[Session, Depends(get_session)]


def json_text(text: str, status_code: int = 200) -> Response:
    """A response whose body is JSON text made by the services (not re-encoded)."""
    return Response(content=text, media_type="application/json", status_code=status_code)
