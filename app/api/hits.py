"""Cached answers of a stored machine's analyses, served before FastAPI's request handling.

A repeated ``POST /api/machines/{id}/modal`` or ``…/response`` is one indexed read, yet
FastAPI's routing, dependency solving and the key check's own thread hop cost more than
that read. This pure ASGI layer answers such a hit itself: the same key check
(:func:`.security.principal_of`, with FastAPI's own bearer and cookie schemes), the same
request model and the same cache look-up (``services.analysis.lookup_*``), in one trip to
a probe thread. Anything else (a miss, a refused key, a bad body, an unknown machine, a
database that fails) falls through to the app, with the body replayed, so that every
answer but a hit, and every error, keeps coming from the routes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError
from sqlalchemy.orm import Session
from starlette.requests import Request
from starlette.routing import compile_path
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.schemas import ModalRequest, ResponseRequest
from app.services import analysis, auth

from .deps import in_session, json_text
from .probes import off_loop
from .security import bearer_scheme, cookie_scheme, principal_of

#: the largest request body this layer reads (an analysis request is a few hundred bytes)
MAX_BODY = 64 * 1024


@dataclass(frozen=True)
class CachedRoute:
    """One analysis whose repeats are served here: its path (as the route declares it),
    its request model, whether an empty body means the model's defaults, and the
    look-up ``(session, machine_id, request) -> Lookup``."""

    path: str
    model: type[BaseModel]
    optional_body: bool
    lookup: Callable[[Session, int, Any], analysis.Lookup]


#: the routes of app/api/machines.py whose hits this layer serves (viewer role)
ROUTES = (
    CachedRoute("/api/machines/{machine_id:int}/modal", ModalRequest, True, analysis.lookup_modal),
    CachedRoute(
        "/api/machines/{machine_id:int}/response", ResponseRequest, False, analysis.lookup_response
    ),
)


def _is_json(scope: Scope) -> bool:
    for name, value in scope["headers"]:
        if name == b"content-type":
            return bool(value.split(b";")[0].strip().lower() == b"application/json")
    return False


class CachedHits:
    """Answers a cached analysis of a stored machine; everything else goes to ``app``."""

    def __init__(self, app: ASGIApp, routes: tuple[CachedRoute, ...] = ROUTES) -> None:
        self.app = app
        self.routes = [(compile_path(r.path)[0], r) for r in routes]

    def _route(self, scope: Scope) -> tuple[CachedRoute, int] | None:
        if scope["type"] != "http" or scope["method"] != "POST" or not _is_json(scope):
            return None
        for pattern, route in self.routes:
            match = pattern.fullmatch(scope["path"])
            if match is not None:
                machine_id = int(match["machine_id"])
                return (route, machine_id) if 1 <= machine_id <= 2**62 else None
        return None

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        found = self._route(scope)
        if found is None:
            await self.app(scope, receive, send)
            return
        messages, body = await _read(receive)
        text = None if body is None else await self._hit(scope, found[0], found[1], body)
        if text is not None:
            await json_text(text)(scope, receive, send)
            return
        await self.app(scope, _replay(messages, receive), send)

    async def _hit(
        self, scope: Scope, route: CachedRoute, machine_id: int, body: bytes
    ) -> str | None:
        """The cached answer, or None for anything the routes must answer."""
        try:
            empty = route.optional_body and not body.strip()
            req = route.model() if empty else route.model.model_validate_json(body)
        except ValidationError:
            return None
        request = Request(scope)
        bearer = await bearer_scheme(request)
        cookie = await cookie_scheme(request)
        state = request.app.state
        resolution = state.settings.key_last_used_resolution_s

        def read() -> str | None:
            with state.engine.connect() as db:
                principal = principal_of(request, db, bearer, cookie)
            # a key due its last-used stamp goes the routes' way, which writes it
            if not principal.allows("viewer") or auth.needs_touch(principal, resolution):
                return None
            return in_session(state.session_factory, route.lookup, machine_id, req).hit

        try:
            return await off_loop(read)
        except Exception:  # refused, not found, database down: the routes answer it
            return None


async def _read(receive: Receive) -> tuple[list[Message], bytes | None]:
    """The request's messages up to its body's end, and the body (None past MAX_BODY or
    after a disconnect: then only the messages are kept, for the app)."""
    messages: list[Message] = []
    size = 0
    while True:
        message = await receive()
        messages.append(message)
        if message["type"] != "http.request":
            return messages, None
        size += len(message.get("body", b""))
        if size > MAX_BODY:
            return messages, None
        if not message.get("more_body", False):
            return messages, b"".join(m.get("body", b"") for m in messages)


def _replay(messages: list[Message], receive: Receive) -> Receive:
    """A receive that gives ``messages`` again, then the client's own."""
    pending = list(messages)

    async def replayed() -> Message:
        return pending.pop(0) if pending else await receive()

    return replayed
