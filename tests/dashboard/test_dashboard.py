"""The dashboard in headless Chromium (Debian's package, driven by Playwright).

A real server on a free port (inline executor, no-op jobs, stub optimiser); the test steps
the coordinator itself so that the page sees the task appear and its loss curve grow.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from service_support import StubCatalog, StubOptimizers, evaluation_body, task_body

from api.app import create_app
from services.coordinator import Coordinator
from shared.config import Settings
from shared.store import Store, tasks, tokens

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
"""Flags for a sandbox without a display, a GPU or a network."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def server(tmp_path: Path) -> Iterator[dict[str, Any]]:
    uvicorn = pytest.importorskip("uvicorn")
    settings = Settings(
        data_dir=tmp_path,
        database_url=f"sqlite:///{tmp_path / 'dash.db'}",
        executor="inline",
        job_kind="noop",
        poll_s=0.01,
    )
    store = Store.from_settings(settings)
    app = create_app(settings, store=store, executor="inline", catalog=StubCatalog())
    port = _free_port()
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    with store.session() as s:
        token = tokens.create_token(s, "ana")
    coordinator = Coordinator(
        store, app.state.services.executor, settings, optimizers=StubOptimizers()
    )
    yield {
        "url": f"http://127.0.0.1:{port}",
        "token": token,
        "store": store,
        "coordinator": coordinator,
    }
    srv.should_exit = True
    thread.join(timeout=10)


@pytest.fixture
def page() -> Iterator[Any]:
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} not installed (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield browser.new_page()
        browser.close()


def _points(page: Any) -> int:
    return int(page.get_attribute("#loss-plot", "data-points") or 0)


@pytest.mark.slow
def test_page_loads_task_appears_and_its_curve_updates(server: dict[str, Any], page: Any) -> None:
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{server['url']}/#token={server['token']}")
    page.wait_for_selector("#list-view:not([hidden])")
    assert page.locator("#no-tasks").is_visible()

    store: Store = server["store"]
    with store.session() as s:
        from shared.schemas import TaskSpec

        task_id = tasks.create_task(
            s,
            owner="ana",
            spec=TaskSpec.model_validate(
                task_body(optimizer={"kind": "random", "iterations": 4, "probes": 2})
            ),
        ).id
    page.wait_for_selector(f"tr[data-task-id='{task_id}']", timeout=10_000)  # the poll finds it
    page.click(f"tr[data-task-id='{task_id}']")
    page.wait_for_selector("#task-view:not([hidden])")
    page.wait_for_function("document.querySelector('#task-name').textContent === 'tiny'")

    coordinator: Coordinator = server["coordinator"]
    seen = []
    for _ in range(4):  # one iteration at a time; the page must follow
        before = _points(page)
        coordinator.step()
        coordinator.step()
        page.wait_for_function(
            f"Number(document.querySelector('#loss-plot').dataset.points) > {before}",
            timeout=10_000,
        )
        seen.append(_points(page))
    assert seen == sorted(seen) and seen[-1] >= 4 * 3
    page.wait_for_function(
        "document.querySelector('#task-status').textContent === 'done'", timeout=10_000
    )
    page.wait_for_function("document.querySelectorAll('#sample-table tbody tr').length === 12")
    assert int(page.get_attribute("#trajectory-plot", "data-points") or 0) > 0
    assert errors == []


@pytest.mark.slow
def test_the_task_page_shows_the_evaluation_and_its_verdict(
    server: dict[str, Any], page: Any
) -> None:
    from shared.evaluations import TaskEvaluation
    from shared.schemas import TaskSpec

    store: Store = server["store"]
    with store.session() as s:
        row = tasks.create_task(s, owner="ana", spec=TaskSpec.model_validate(task_body()))
        tasks.set_status(s, row, "done")
        task_id = row.id
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(f"{server['url']}/#token={server['token']}")
    page.goto(f"{server['url']}/#/tasks/{task_id}")
    page.wait_for_selector("#task-view:not([hidden])")
    page.wait_for_selector("#evaluation-none:not([hidden])")
    evaluation = TaskEvaluation.model_validate(evaluation_body())
    with store.session() as s:
        tasks.set_evaluation(s, task_id, "ana", evaluation)
    page.wait_for_selector("#evaluation-table:not([hidden])", timeout=10_000)  # the poll
    rows = page.locator("#evaluation-table tbody tr")
    assert rows.count() == 3
    assert "(best base)" in rows.nth(1).inner_text()
    verdict = page.locator("#evaluation-verdict").inner_text()
    assert "best base (a)" in verdict and "−26.7 %" in verdict and verdict.endswith("better")
    assert "−29.0 % to −24.0 %" in verdict
    assert errors == []
