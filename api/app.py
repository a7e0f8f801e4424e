"""The FastAPI application factory: routes under /api/v1, the dashboard at /, docs at /docs.

``create_app(settings)`` opens the store (migrating it), the executor and the library
catalog; with ``run_coordinator`` it also drives the tasks in a background thread, which is
what ``samara serve`` runs. Tests pass their own pieces in.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI, Request, Response
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from api.deps import Services
from api.errors import ERROR_RESPONSES, install_error_handler
from api.metrics import Metrics
from api.routes import catalog as catalog_routes
from api.routes import samples, system, tasks
from services.catalog import Catalog, LibraryCatalog
from services.coordinator import Coordinator, OptimizerFactory
from services.executors import Executor, resolve_executor
from services.shapes import ShapeService
from shared import __version__
from shared.config import Settings
from shared.store import Store

log = logging.getLogger(__name__)

API_PREFIX = "/api/v1"
"""Version prefix of every REST route."""

STATIC_DIR = Path(__file__).resolve().parent / "static"
"""The dashboard's HTML, JavaScript and CSS (served by the API itself: no CDN)."""


def create_app(
    settings: Settings | None = None,
    *,
    store: Store | None = None,
    executor: Executor | str | None = None,
    catalog: Catalog | None = None,
    run_coordinator: bool = False,
    optimizers: OptimizerFactory | None = None,
) -> FastAPI:
    """Build the app; the pieces not given are made from ``settings``."""
    settings = settings or Settings()
    store = store or Store.from_settings(settings)
    # by content through the store: what its jobs name, workers on other machines can fetch
    catalog = catalog or LibraryCatalog.from_settings(settings, store)
    resolved = resolve_executor(
        executor or settings.executor,
        settings,
        store,
        libraries=catalog.loaded if isinstance(catalog, LibraryCatalog) else None,
    )
    services = Services(
        settings=settings,
        store=store,
        executor=resolved,
        catalog=catalog,
        shapes=ShapeService(catalog),
    )

    @asynccontextmanager
    async def lifespan(_: FastAPI) -> AsyncIterator[None]:
        stop = threading.Event()
        thread = None
        if run_coordinator:
            coordinator = Coordinator(store, resolved, settings, optimizers=optimizers)
            thread = threading.Thread(
                target=coordinator.run, args=(stop,), name="coordinator", daemon=True
            )
            thread.start()
        yield
        stop.set()
        if thread is not None:
            thread.join(timeout=10)

    app = FastAPI(
        title="samara",
        version=__version__,
        description="Design winged seeds: tasks, samples, shapes, workers.",
        lifespan=lifespan,
    )
    app.state.services = services
    app.state.metrics = Metrics(store)
    install_error_handler(app)
    _install_middleware(app, settings.max_body_bytes, settings.limits.max_library_bytes)
    for router in (tasks.router, samples.router, catalog_routes.router, system.router):
        app.include_router(router, prefix=API_PREFIX, responses=ERROR_RESPONSES)
    app.include_router(system.health_router)
    app.mount("/", StaticFiles(directory=STATIC_DIR, html=True), name="dashboard")
    return app


def _install_middleware(app: FastAPI, max_body_bytes: int, max_library_bytes: int) -> None:
    libraries = f"{API_PREFIX}/libraries/"

    @app.middleware("http")
    async def limit_and_measure(
        request: Request, call_next: Callable[[Request], Awaitable[Response]]
    ) -> Response:
        # a library archive has its own limit (its route reads no further than it either)
        upload = request.method == "PUT" and request.url.path.startswith(libraries)
        limit = max_library_bytes if upload else max_body_bytes
        length = request.headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > limit):
            return JSONResponse(
                {"detail": f"request body larger than {limit} bytes"}, status_code=413
            )
        start = time.perf_counter()
        response = await call_next(request)
        route = request.scope.get("route")
        path = getattr(route, "path", "static")
        app.state.metrics.observe(
            request.method, path, response.status_code, time.perf_counter() - start
        )
        return response
