"""SIGKILL ``samara serve`` (API + coordinator) mid-iteration and restart it.

The task goes on at the iteration it was in, and every sample it asks, before and after the
kill, is the sample an uninterrupted run of the same task asks (same keys, weights and α):
the restored optimiser's next ask is identical. Sample rows are not duplicated.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import httpx
import pytest
from fault_support import (
    finished,
    free_port,
    pool,
    task_row,
    task_rows,
    wait_for,
    wait_until_serving,
)

from services.coordinator import Coordinator
from services.executors import InlineExecutor
from shared.config import Settings
from shared.queueing import NOOP_JOB
from shared.schemas import TaskSpec
from shared.store import Store, tasks

ITERATIONS, PROBES = 4, 3

SPEC: dict[str, Any] = {
    "name": "restart",
    "kind": "spin",
    "library": "builtin",
    "bases": ["single_wing", "paired_wings", "three_wings"],
    "simulation": {"grid": 16, "steps": 50},
    "optimizer": {"kind": "random", "seed": 7, "iterations": ITERATIONS, "probes": PROBES},
}


def _asked(rows: list[Any]) -> dict[str, tuple[int, Any, Any]]:
    """What the optimiser asked, per sample key, with the task's own ids left out."""
    return {r.key: (r.iteration, r.spec["weights"], r.spec["alpha"]) for r in rows}


def _uninterrupted(tmp_path: Path) -> dict[str, tuple[int, Any, Any]]:
    settings = Settings(
        data_dir=tmp_path, database_url=f"sqlite:///{tmp_path / 'ref.db'}", job_kind="noop"
    )
    store = Store.from_settings(settings)
    with store.session() as s:
        task_id = tasks.create_task(s, owner="ana", spec=TaskSpec.model_validate(SPEC)).id
    coordinator = Coordinator(
        store, InlineExecutor(settings, store), settings, job_function=NOOP_JOB
    )
    assert coordinator.run_task(task_id, timeout_s=120).status == "done"
    return _asked(task_rows(store, task_id))


@pytest.mark.reliability_smoke
def test_a_killed_server_resumes_the_same_iteration_with_the_same_asks(tmp_path: Path) -> None:
    port = free_port()
    with pool(tmp_path, SAMARA_NOOP_SECONDS="0.4", SAMARA_API_PORT=str(port)) as p:
        store = p.store()
        token = p.token()
        p.start("serve", "serve")
        p.worker(f"{p.prefix}-w1")
        p.worker(f"{p.prefix}-w2")
        root = f"http://127.0.0.1:{port}"
        base = f"{root}/api/v1"
        headers = {"Authorization": f"Bearer {token}"}
        wait_until_serving(root)
        made = httpx.post(f"{base}/tasks", json=SPEC, headers=headers, timeout=10)
        assert made.status_code == 201, made.text
        task_id = made.json()["task_id"]

        def mid_iteration_one() -> bool:
            row = task_row(store, task_id)
            open_rows = [
                r
                for r in task_rows(store, task_id)
                if r.iteration == 1 and r.status in ("queued", "running")
            ]
            return row.iteration == 1 and bool(open_rows)

        wait_for(mid_iteration_one, 90, "iteration 1 to be under way", every=0.02)
        p.kill("serve")
        at_kill = task_row(store, task_id).iteration
        p.start("serve", "serve")
        row = wait_for(lambda: finished(store, task_id), 150, "the restarted task to finish")
        assert row.status == "done", (row.error, p.log("serve"))
        rows = task_rows(store, task_id)
    assert at_kill == 1 and row.iteration == ITERATIONS
    assert len(rows) == ITERATIONS * (PROBES + 1)  # iteration 1 was not asked twice
    assert all(r.status == "done" for r in rows)
    assert _asked(rows) == _uninterrupted(tmp_path)
