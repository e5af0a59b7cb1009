"""The FastAPI application: ``create_app()`` and the module-level ``app`` for uvicorn."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from importlib import resources
from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

from app.api import (
    analysis,
    charts,
    condition,
    errors,
    health,
    machines,
    openapi,
    operating,
    presets,
    snapshots,
)
from app.config import Settings, get_settings
from app.db.migrate import upgrade
from app.db.session import ensure_sqlite_folder, make_engine, make_session_factory
from app.middleware import BodyLimit, CancelOnDisconnect, ResponseLimit, ServerTiming
from app.services import workers
from app.services.machines import seed_presets

STATIC = Path(__file__).resolve().parents[1] / "static"
PLOTLY_JS = Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))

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
        ensure_sqlite_folder(settings.database_url)
        upgrade(settings.database_url)
        if settings.seed_presets:
            seed_presets(session_factory())
        workers.start(settings)
        yield
        engine.dispose()

    app = FastAPI(
        title="Machine vibration", version="0.1.0", description=DESCRIPTION, lifespan=lifespan
    )
    app.state.settings = settings
    app.state.session_factory = session_factory
    app.state.engine = engine
    errors.install(app)
    openapi.install(app)
    for module in (health, presets, condition, operating, machines, snapshots, analysis, charts):
        app.include_router(module.router)

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC / "index.html")

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js() -> FileResponse:
        """plotly.js bundled with the installed plotly package: no internet needed."""
        return FileResponse(
            PLOTLY_JS,
            media_type="text/javascript",
            headers={"Cache-Control": "public, max-age=86400"},
        )

    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    # outermost last: timing ⊃ body limit ⊃ response limit ⊃ cancellation ⊃ the app
    app.add_middleware(CancelOnDisconnect)
    app.add_middleware(ResponseLimit, max_bytes=settings.max_response_bytes)
    app.add_middleware(BodyLimit, max_bytes=settings.max_request_bytes)
    app.add_middleware(ServerTiming)
    return app


app = create_app()
