"""The FastAPI application: ``create_app()`` and the module-level ``app`` for uvicorn."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request, Response

from app.api import (
    analysis,
    charts,
    condition,
    errors,
    health,
    machines,
    operating,
    presets,
    snapshots,
)
from app.assets import Assets
from app.config import Settings, get_settings
from app.db.migrate import migrate
from app.db.session import make_engine, make_session_factory
from app.middleware import BodyLimit, ServerTiming
from app.services.machines import seed_presets

DESCRIPTION = """Structural dynamics of machines as rigid bodies on spring-dampers.

Store machine definitions (with revisions and ETags), run modal analyses (undamped modes,
exact damped modes, the paper's approximation) and free damped responses, keep condition
snapshots, and get Plotly charts. SI units throughout. Every error answers
`{"error", "message", "detail": [{"path", "rule"}]}`.
"""


def create_app(settings: Settings | None = None) -> FastAPI:
    """An application on ``settings`` (default: from the environment). At start-up it
    migrates the database to head and seeds FD-3 into an empty one."""
    settings = settings or get_settings()
    engine = make_engine(settings.database_url)
    session_factory = make_session_factory(engine)

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        # atomic and serialised across workers: see app.db.migrate
        migrate(settings.database_url, seed=seed_presets if settings.seed_presets else None)
        yield
        engine.dispose()

    app = FastAPI(
        title="Machine vibration", version="0.1.0", description=DESCRIPTION, lifespan=lifespan
    )
    app.state.settings = settings
    app.state.session_factory = session_factory
    app.state.engine = engine
    errors.install(app)
    for module in (health, presets, condition, operating, machines, snapshots, analysis, charts):
        app.include_router(module.router)

    assets = Assets()

    @app.get("/", include_in_schema=False)
    def index(request: Request) -> Response:
        return assets.page(request)

    @app.get("/vendor/{version}/plotly.min.js", include_in_schema=False)
    def plotly_js(request: Request, version: str) -> Response:
        """plotly.js bundled with the installed plotly package: no internet needed."""
        return assets.vendor_plotly(request, version)

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js_unversioned(request: Request) -> Response:
        return assets.vendor_plotly(request)

    @app.get("/static/{version}/{path:path}", include_in_schema=False)
    def static(request: Request, version: str, path: str) -> Response:
        return assets.static(request, version, path)

    app.add_middleware(BodyLimit, max_bytes=settings.max_request_bytes)
    app.add_middleware(ServerTiming)
    return app


app = create_app()
