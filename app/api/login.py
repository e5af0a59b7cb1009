"""Browser sign-in. ``GET /login`` shows the sign-in form; ``GET /login?key=KEY`` (a key or
a one-time sign-in link) shows whom the key signs in as, with a Sign in button, and signs
nothing in. Only that page's same-origin ``POST /login`` (the key in the form body) sets
the session cookies, so a page elsewhere cannot sign a browser into a key of its choosing.
``POST /logout`` ends the session."""

from __future__ import annotations

import html
from typing import Annotated

from fastapi import APIRouter, Form, Query, Request, Response
from fastapi.responses import HTMLResponse, RedirectResponse

from app.config import Settings
from app.services import auth

from .deps import VIEWER, PrincipalDep, SessionDep, SettingsDep
from .security import CSRF_COOKIE, SESSION_COOKIE, require_same_origin

router = APIRouter(include_in_schema=False)

NO_STORE = {"Cache-Control": "no-store"}
KeyText = Annotated[str, Form(min_length=1, max_length=200, description="API key or link token")]


def _page(
    request: Request, status: int, error: bool = False, who: tuple[str, str, str] | None = None
) -> HTMLResponse:
    """The sign-in page: the form (with the error shown), or, for ``who`` = (holder, role,
    key), the confirmation whose button signs in."""
    assets = request.app.state.assets
    text = assets.versioned(assets.files["login.html"].raw.decode())
    holder, role, key = (html.escape(v, quote=True) for v in (who or ("", "", "")))
    text = text.replace("{holder}", holder).replace("{role}", role).replace("{key}", key)
    if error:
        text = text.replace('id="login-error" hidden', 'id="login-error"')
    if who is not None:
        text = text.replace('id="login-confirm" hidden', 'id="login-confirm"')
        text = text.replace('<section id="login-ask">', '<section id="login-ask" hidden>')
    return HTMLResponse(text, status_code=status, headers=NO_STORE)


def _set_cookies(response: Response, settings: Settings, token: str, csrf: str) -> None:
    common = {
        "max_age": settings.session_max_age_s,
        "path": "/",
        "secure": settings.cookie_secure,
        "samesite": "strict",
    }
    response.set_cookie(SESSION_COOKIE, token, httponly=True, **common)  # type: ignore[arg-type]
    # readable by the page's script, which echoes it in X-CSRF-Token
    response.set_cookie(CSRF_COOKIE, csrf, httponly=False, **common)  # type: ignore[arg-type]


@router.get("/login")
def login_page(
    request: Request,
    session: SessionDep,
    key: Annotated[str | None, Query(max_length=200)] = None,
) -> Response:
    """Without ``key``: the sign-in form. With a valid key or one-time token: whom it signs
    in as, and the button that does (nothing is signed in or claimed here); else the form
    saying the key is unknown (401)."""
    if not key:
        return _page(request, 200)
    found = auth.holder(session, key.strip())
    if found is None:
        return _page(request, 401, error=True)
    return _page(request, 200, who=(*found, key.strip()))


@router.post("/login")
def login(request: Request, session: SessionDep, settings: SettingsDep, key: KeyText) -> Response:
    """Sign the browser in: the sign-in page's own POST only (Origin or Sec-Fetch-Site,
    else 403), the key in the form body; a session and a redirect to ``/``, or the form
    saying the key is unknown (401)."""
    require_same_origin(request, settings.public_url)
    started = auth.sign_in(session, key.strip(), settings.session_max_age_s)
    if started is None:
        return _page(request, 401, error=True)
    response = RedirectResponse("/", status_code=303, headers=NO_STORE)
    _set_cookies(response, settings, *started)
    return response


@router.post("/logout", status_code=204, dependencies=[VIEWER])
def logout(request: Request, session: SessionDep, principal: PrincipalDep) -> Response:
    """End this browser's session (a request with a key has none: nothing to end)."""
    token = request.cookies.get(SESSION_COOKIE)
    if principal.via == "session" and token:
        auth.end_session(session, token)
    response = Response(status_code=204)
    response.delete_cookie(SESSION_COOKIE, path="/")
    response.delete_cookie(CSRF_COOKIE, path="/")
    return response
