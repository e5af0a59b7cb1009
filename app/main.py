"""The FastAPI application: ``create_app()`` and the module-level ``app`` for uvicorn."""

from __future__ import annotations

import logging
import sys
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import Any

from fastapi import FastAPI, Request, Response
from fastapi.middleware.cors import CORSMiddleware
from sqlalchemy.exc import OperationalError
from sqlalchemy.orm import Session

from app import logs
from app.api import (
    alarms,
    analysis,
    bodies,
    charts,
    condition,
    design,
    downloads,
    errors,
    health,
    jobs,
    keys,
    login,
    machines,
    measurements,
    openapi,
    operating,
    presets,
    report,
    running,
    schema,
    snapshots,
    standards,
    statics,
    webhooks,
)
from app.api.hits import CachedHits
from app.api.security import CSRF_HEADER
from app.assets import Assets
from app.config import Settings, get_settings
from app.db.migrate import migrate
from app.db.session import make_engine, make_session_factory
from app.middleware import (
    BodyLimit,
    CancelOnDisconnect,
    ResponseLimit,
    SecurityHeaders,
    ServerTiming,
    TrustedHost,
)
from app.services import jobtasks, webhooks_outbox, workers
from app.services.auth import first_start_token
from app.services.demo import seed_demo_history
from app.services.jobs import backend as job_backend
from app.services.machines import seed_presets
from app.services.status import judge_unjudged

log = logging.getLogger("app")
logs.install()  # uvicorn has configured its logging by the time it imports this module


DESCRIPTION = """Structural dynamics of machines as rigid bodies on spring-dampers.

Store machine definitions (with revisions and ETags), run modal analyses (undamped modes,
exact damped modes, the paper's approximation) and free damped responses, keep condition
snapshots, and get Plotly charts. SI units throughout. Every error answers
`{"error", "message", "detail": [{"path", "rule"}]}`.

**Authentication.** Every call but `GET /api/health` sends `Authorization: Bearer KEY`
(create keys with `python -m app.admin create-key --name NAME --role ROLE` or
`POST /api/keys`); a browser signs in at `/login` (a sign-in link `/login?key=KEY` shows whose
key it is and a Sign in button) and then sends its session cookie,
plus `X-CSRF-Token` (the `mv_csrf` cookie) on state-changing requests. Roles:
**viewer** reads and runs analyses that store nothing; **engineer** also creates and edits
machines, snapshots and measured data; **admin** also deletes and manages keys. Each
operation names its role. 401: no or an unknown key; 403: a role too low or no CSRF token.
"""


def _print_signin_link(settings: Settings, session_factory: Any) -> None:
    """While only the local user exists, print a one-time sign-in URL (as Jupyter does).
    Every process of one start prints its own link, and each works once: see
    :func:`app.services.auth.first_start_token`."""
    session = session_factory()
    try:
        token = first_start_token(session, settings.signin_start_window_s)
    except OperationalError:  # the database stayed locked past the busy timeout
        log.warning("sign-in link: the database is busy; this process prints none")
        return
    finally:
        session.close()
    if token is not None:
        url = f"{settings.public_url.rstrip('/')}/login?key={token}"
        print(
            f"\n    To sign in, open this one-time link in your browser:\n    {url}\n",
            file=sys.stderr,
            flush=True,
        )


def _seed(settings: Settings) -> Callable[[Session], None] | None:
    """What start-up seeds into an empty database: FD-3, and its demo history."""
    if not settings.seed_presets:
        return None

    def seed(session: Session) -> None:
        # the demo history only with a freshly seeded FD-3, never into a used database
        if seed_presets(session) and settings.seed_demo_history:
            seed_demo_history(session, settings)

    return seed


#: the routers, in the order routes are matched (each request tries the routes before its
#: own): charts first, since a cached chart is the hottest path (its GET route excludes the
#: other routers' chart paths), then the machines' cached analyses; no two routers' paths
#: overlap, so the order changes only the time
_ROUTERS = (
    charts,
    machines,
    health,
    login,
    keys,
    presets,
    bodies,
    schema,
    standards,
    condition,
    operating,
    design,
    statics,
    snapshots,
    measurements,
    downloads,
    analysis,
    running,
    alarms,
    webhooks,
    jobs,
    report,
)


def _add_pages(app: FastAPI) -> Assets:
    """The front end's pages, the vendored scripts and the static files, outside the
    API schema; the assets that serve them."""
    assets = Assets()

    @app.get("/", include_in_schema=False)
    def index(request: Request) -> Response:
        return assets.page(request, "index.html")

    @app.get("/docs", include_in_schema=False)
    def swagger_ui(request: Request) -> Response:
        return assets.page(request, "docs.html")

    @app.get("/redoc", include_in_schema=False)
    def redoc(request: Request) -> Response:
        return assets.page(request, "redoc.html")

    @app.get("/vendor/{version}/{name}", include_in_schema=False)
    def vendor(request: Request, version: str, name: str) -> Response:
        """plotly.js, Swagger UI, ReDoc from the installed packages: no internet needed."""
        return assets.vendor_file(request, name, version)

    @app.get("/vendor/{name}", include_in_schema=False)
    def vendor_unversioned(request: Request, name: str) -> Response:
        return assets.vendor_file(request, name)

    @app.get("/static/{path:path}", include_in_schema=False)
    def static(request: Request, path: str) -> Response:
        return assets.static(request, path)

    return assets


def _add_middleware(app: FastAPI, settings: Settings) -> None:
    """The middleware stack on ``settings``."""
    # the last added is the outermost: security headers ⊃ trusted host ⊃ CORS ⊃ timing ⊃
    # body limit ⊃ response limit ⊃ cached hits ⊃ cancellation ⊃ the app
    app.add_middleware(CancelOnDisconnect)
    app.add_middleware(CachedHits)
    app.add_middleware(ResponseLimit, max_bytes=settings.max_response_bytes)
    app.add_middleware(
        BodyLimit,
        max_bytes=settings.max_request_bytes,
        upload_bytes=settings.max_upload_bytes,
    )
    app.add_middleware(ServerTiming)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=settings.cors_origins,
            allow_methods=["GET", "POST", "PUT", "DELETE"],
            allow_headers=["Authorization", "Content-Type", "If-Match", CSRF_HEADER],
            expose_headers=["ETag", "Location"],
        )
    app.add_middleware(TrustedHost, allowed_hosts=settings.allowed_hosts)
    app.add_middleware(SecurityHeaders, hsts=settings.cookie_secure)


def create_app(settings: Settings | None = None) -> FastAPI:
    """An application on ``settings`` (default: from the environment). At start-up it
    migrates the database to head and seeds FD-3 into an empty one."""
    settings = settings or get_settings()
    engine = make_engine(settings.database_url)
    session_factory = make_session_factory(engine)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        # atomic and serialised across workers: see app.db.migrate
        migrate(settings.database_url, seed=_seed(settings))
        if settings.signin_link_at_start:
            _print_signin_link(settings, session_factory)
        workers.start(settings)
        dispatcher = webhooks_outbox.Dispatcher(session_factory, settings).start()
        app.state.webhooks = dispatcher
        # the machines never judged (a seeded demo history): judged once, here, not on a read
        judge_unjudged(session_factory, settings)
        yield
        dispatcher.stop()
        app.state.jobs.close()
        engine.dispose()

    app = FastAPI(
        title="Machine vibration",
        version="0.1.0",
        description=DESCRIPTION,
        lifespan=lifespan,
        docs_url=None,  # served below from local assets, without inline script
        redoc_url=None,
        swagger_ui_oauth2_redirect_url=None,
    )
    app.state.settings = settings
    app.state.session_factory = session_factory
    app.state.engine = engine
    app.state.jobs = job_backend(session_factory, settings, jobtasks.run)
    errors.install(app)
    openapi.install(app)
    for module in _ROUTERS:
        app.include_router(module.router)
    app.state.assets = _add_pages(app)  # the report pages version their asset URLs with it
    _add_middleware(app, settings)
    return app


app = create_app()
