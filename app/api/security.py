"""Who is calling: the authentication behind the role dependencies (app/api/deps.py).

A request authenticates with ``Authorization: Bearer KEY`` or with the browser's session
cookie. A cookie-authenticated request that changes state must also send
``X-CSRF-Token`` equal to its session's CSRF token (readable from the non-HttpOnly
``mv_csrf`` cookie): a cross-site page can neither read that cookie nor set the header.
"""

# no `from __future__ import annotations`: the role closures need real annotations

import hmac
from collections.abc import Awaitable, Callable
from typing import Annotated
from urllib.parse import urlsplit

from fastapi import Request, Security
from fastapi.security import APIKeyCookie, HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy import Connection

from app.errors import ServiceError
from app.services import auth

from .probes import off_loop

SESSION_COOKIE = "mv_session"
CSRF_COOKIE = "mv_csrf"
CSRF_HEADER = "X-CSRF-Token"
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})

bearer_scheme = HTTPBearer(
    scheme_name="bearer",
    description="an API key: `Authorization: Bearer KEY` (create one with "
    "`python -m app.admin create-key`)",
    auto_error=False,
)
cookie_scheme = APIKeyCookie(
    name=SESSION_COOKIE,
    scheme_name="session",
    description="the browser's session cookie from signing in at `/login`; state-changing "
    f"requests also send `{CSRF_HEADER}` (the `{CSRF_COOKIE}` cookie's value)",
    auto_error=False,
)


class Unauthorized(ServiceError):
    status = 401
    code = "unauthorized"
    headers = {"WWW-Authenticate": "Bearer"}  # noqa: RUF012 (read-only)


class Forbidden(ServiceError):
    status = 403
    code = "forbidden"


def _origin(url: str) -> str:
    """The origin (scheme://host[:port]) of a URL, lower case."""
    parts = urlsplit(url.strip())
    return f"{parts.scheme}://{parts.netloc}".lower()


def require_same_origin(request: Request, public_url: str) -> None:
    """Refuse (403) a request a browser sent from another site: it must carry
    ``Sec-Fetch-Site: same-origin`` or an ``Origin`` equal to the service's own (the
    request's scheme and Host, or ``PUBLIC_URL``'s). A cross-site page cannot forge
    either, so it cannot sign a browser in with a key of its choosing (login CSRF)."""
    if request.headers.get("sec-fetch-site") == "same-origin":
        return
    origin = request.headers.get("origin", "")
    host = request.headers.get("host", "")
    own = {_origin(f"{request.url.scheme}://{host}"), _origin(public_url)}
    if origin and _origin(origin) in own:
        return
    raise Forbidden(
        "sign-in is accepted only from this service's own sign-in page (open /login and "
        f"press Sign in): the request's Origin ({origin or 'none'}) is not this service's "
        "and Sec-Fetch-Site is not same-origin",
        "Origin",
    )


def principal_of(
    request: Request,
    db: Connection,
    bearer: HTTPAuthorizationCredentials | None,
    cookie: str | None,
) -> auth.Principal:
    """The caller a bearer key or a session cookie names (Unauthorized, or Forbidden for a
    browser's state change without its CSRF token)."""
    if bearer is not None:
        principal = auth.principal_for_key(db, bearer.credentials)
        if principal is None:
            raise Unauthorized("unknown or revoked API key", "Authorization")
        return principal
    if request.headers.get("authorization"):
        raise Unauthorized("use the Bearer scheme: Authorization: Bearer KEY", "Authorization")
    if cookie:
        principal = auth.principal_for_session(db, cookie)
        if principal is None:
            raise Unauthorized("the session has ended: sign in again at /login", "cookie")
        if request.method not in SAFE_METHODS:
            sent = request.headers.get(CSRF_HEADER, "")
            if not hmac.compare_digest(sent.encode(), (principal.csrf_token or "").encode()):
                raise Forbidden(
                    f"a signed-in browser's {request.method} must send the header "
                    f"{CSRF_HEADER} with the {CSRF_COOKIE} cookie's value",
                    CSRF_HEADER,
                )
        return principal
    raise Unauthorized(
        "authentication required: send Authorization: Bearer KEY, or sign in at /login",
        "Authorization",
    )


def _lookup(
    request: Request,
    bearer: HTTPAuthorizationCredentials | None,
    cookie: str | None,
) -> auth.Principal:
    with request.app.state.engine.connect() as db:
        return principal_of(request, db, bearer, cookie)


def _require(role: auth.Role) -> Callable[..., Awaitable[auth.Principal]]:
    async def dependency(
        request: Request,
        bearer: Annotated[
            HTTPAuthorizationCredentials | None, Security(bearer_scheme, scopes=[role])
        ] = None,
        cookie: Annotated[str | None, Security(cookie_scheme, scopes=[role])] = None,
    ) -> auth.Principal:
        settings = request.app.state.settings
        # one indexed Core read, on a probe thread (never on the event loop: a database
        # that hangs must not stop every other request)
        principal = await off_loop(_lookup, request, bearer, cookie)
        if not principal.allows(role):
            raise Forbidden(f"this needs the {role} role; {principal.name} is {principal.role}", "")
        resolution = settings.key_last_used_resolution_s
        if auth.needs_touch(principal, resolution):
            await off_loop(_touch, request, principal.key_id, resolution)
        request.state.principal = principal
        return principal

    dependency.__name__ = f"require_{role}"
    return dependency


def _touch(request: Request, key_id: int, resolution: float) -> None:
    with request.app.state.session_factory() as session:
        auth.touch(session, key_id, resolution)


require_viewer = _require("viewer")
require_engineer = _require("engineer")
require_admin = _require("admin")
