"""Browser sign-in: ``GET /login?key=KEY`` (or a one-time sign-in token) sets the session
cookies and redirects to ``/``; ``POST /logout`` ends the session."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, Query, Request, Response
from fastapi.responses import HTMLResponse, RedirectResponse

from app.config import Settings
from app.services import auth

from .deps import VIEWER, PrincipalDep, SessionDep, SettingsDep
from .security import CSRF_COOKIE, SESSION_COOKIE

router = APIRouter(include_in_schema=False)

LOGIN_HTML = Path(__file__).resolve().parents[2] / "static" / "login.html"
NO_STORE = {"Cache-Control": "no-store"}


def _form(error: bool) -> HTMLResponse:
    html = LOGIN_HTML.read_text()
    if error:
        html = html.replace('id="login-error" hidden', 'id="login-error"')
    return HTMLResponse(html, status_code=401 if error else 200, headers=NO_STORE)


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
def login(
    session: SessionDep,
    settings: SettingsDep,
    key: Annotated[str | None, Query(max_length=200)] = None,
) -> Response:
    """Without ``key``: the sign-in form. With a valid key or one-time token: a session."""
    if not key:
        return _form(error=False)
    started = auth.sign_in(session, key.strip(), settings.session_max_age_s)
    if started is None:
        return _form(error=True)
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
