"""Load: 20 concurrent tasks of no-op jobs through 4 workers, 10,000 jobs in all.

Zero lost, zero duplicated; the latency of the status endpoints (one task, the task list)
is measured from a client polling them the whole time. Prints one ``LOAD {json}`` line.
"""

from __future__ import annotations

import json
import os
import statistics
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from fault_support import free_port, pool, wait_for, wait_until_serving

from shared.store import samples, tasks

TASKS, WORKERS = 20, 4
ITERATIONS, PROBES = 25, 19
JOBS_PER_TASK = ITERATIONS * (PROBES + 1)
TOTAL_JOBS = TASKS * JOBS_PER_TASK  # 10,000
FINISH_WITHIN_S = 540.0
"""The whole run's bound on this 2-core machine (noisy: other engineers' jobs share it)."""

POLL_EVERY_S = 0.05
"""How often the latency client asks each status endpoint."""


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


@pytest.mark.reliability
def test_ten_thousand_jobs_none_lost_none_duplicated(tmp_path: Path) -> None:
    port = free_port()
    with pool(
        tmp_path,
        SAMARA_API_PORT=str(port),
        SAMARA_LIMIT_MAX_RUNNING_TASKS=str(TASKS),
        SAMARA_LEASE_S="60",
        SAMARA_HEARTBEAT_S="2",
    ) as p:
        token = p.token()
        p.start("serve", "serve")
        for i in range(WORKERS):
            p.worker(f"{p.prefix}-w{i}")
        root = f"http://127.0.0.1:{port}"
        client = httpx.Client(
            base_url=f"{root}/api/v1", headers={"Authorization": f"Bearer {token}"}, timeout=30
        )
        wait_until_serving(root)
        body: dict[str, Any] = {
            "name": "load",
            "kind": "spin",
            "bases": ["single_wing", "paired_wings", "three_wings"],
            "simulation": {"grid": 16, "steps": 50},
            "optimizer": {"kind": "random", "iterations": ITERATIONS, "probes": PROBES},
        }
        ids = []
        for seed in range(TASKS):
            made = client.post(
                "/tasks", json={**body, "optimizer": {**body["optimizer"], "seed": seed}}
            )
            assert made.status_code == 201, made.text
            ids.append(made.json()["task_id"])
        latencies: dict[str, list[float]] = {"GET /tasks/{id}": [], "GET /tasks": []}
        errors: list[str] = []
        stop = threading.Event()

        def poll() -> None:
            i = 0
            while not stop.is_set():
                for name, path in (
                    ("GET /tasks/{id}", f"/tasks/{ids[i % TASKS]}"),
                    ("GET /tasks", "/tasks?limit=50"),
                ):
                    start = time.perf_counter()
                    answer = client.get(path)
                    latencies[name].append(1000 * (time.perf_counter() - start))
                    if answer.status_code != 200:
                        errors.append(f"{path}: {answer.status_code}")
                i += 1
                stop.wait(POLL_EVERY_S)

        poller = threading.Thread(target=poll, daemon=True)
        started = time.monotonic()
        poller.start()
        store = p.store()

        def all_final() -> bool:
            with store.reader() as s:
                return all(
                    tasks.get_task(s, t).status in ("done", "failed", "cancelled") for t in ids
                )

        try:
            wait_for(all_final, FINISH_WITHIN_S, "every task to finish", every=1.0)
        finally:
            stop.set()
            poller.join(timeout=30)
        elapsed = time.monotonic() - started
        with store.reader() as s:
            statuses = [tasks.get_task(s, t).status for t in ids]
            rows = [r for t in ids for r in samples.task_samples(s, t)]
        workers_alive = sum(proc.poll() is None for proc in p.procs.values())
    done = [r for r in rows if r.status == "done"]
    figures: dict[str, Any] = {
        "tasks": TASKS,
        "workers": WORKERS,
        "jobs": len(rows),
        "jobs_done": len(done),
        "lost": TOTAL_JOBS - len(done),
        "duplicated_rows": len(rows) - len({(r.task_id, r.key) for r in rows}),
        "rerun_jobs": sum(r.attempts - 1 for r in rows),
        "re_enqueued": sum(r.enqueues - 1 for r in rows),
        "elapsed_s": round(elapsed, 1),
        "throughput_jobs_per_s": round(len(done) / elapsed, 1),
        "status_requests": {k: len(v) for k, v in latencies.items()},
        "latency_ms": {
            k: {"p50": round(statistics.median(v), 1), "p95": round(_percentile(v, 0.95), 1)}
            for k, v in latencies.items()
            if v
        },
        "load_average": os.getloadavg()[0],
    }
    print("\nLOAD " + json.dumps(figures))
    (tmp_path / "load.json").write_text(json.dumps(figures, indent=2))
    assert statuses == ["done"] * TASKS
    assert workers_alive == WORKERS + 1
    assert figures["jobs"] == TOTAL_JOBS and figures["lost"] == 0
    assert figures["duplicated_rows"] == 0
    assert all(r.enqueues >= 1 and r.job_id for r in rows)  # each row names its job
    assert all(r.attempts == 1 for r in done) or figures["rerun_jobs"] < 0.01 * TOTAL_JOBS
    assert errors == []
    assert all(len(v) > 50 for v in latencies.values())
