"""A design task of real flights through a supervised pool while one worker process is killed
and Redis is restarted: every sample is scored once, and the pool is whole at the end."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

import pytest
from fault_support import (
    SAMARA,
    coordinator_thread,
    finished,
    pool,
    private_redis,
    task_row,
    task_rows,
    wait_for,
)

from shared.queueing import SAMPLE_JOB
from shared.schemas import TaskSpec
from shared.store import Store, tasks, workers

PROCESSES = 3
"""Worker processes of the pool (`samara worker --processes`)."""

ITERATIONS, PROBES = 3, 3
BUDGET = ITERATIONS * (PROBES + 1)

REDIS_DOWN_S = 2.0
"""How long Redis stays down."""

SOAK_TASK = {
    "name": "soak",
    "kind": "spin",
    "library": "builtin",
    "bases": ["single_wing", "paired_wings", "three_wings"],
    "mode": "barycentric",
    # real flights of about a second each: long enough to be killed in the middle of one
    "simulation": {"grid": 20, "dx": 0.015, "cells_per_unit": 1.0, "steps": 400},
    "optimizer": {"kind": "zerograds", "iterations": ITERATIONS, "probes": PROBES},
}


def _pids(store: Store, prefix: str) -> dict[str, int]:
    with store.reader() as s:
        return {
            r.name: int(r.pid)
            for r in workers.list_workers(s)
            if r.name.startswith(prefix) and r.state in ("idle", "busy") and r.pid
        }


@pytest.mark.reliability
def test_real_flights_survive_a_killed_worker_and_a_redis_restart(tmp_path: Path) -> None:
    with (
        private_redis(tmp_path) as redis,
        pool(tmp_path, redis_url=redis.url, SAMARA_JOB_KIND="simulate") as p,
    ):
        store = p.store()
        with store.session() as s:
            task_id = tasks.create_task(s, owner="ana", spec=TaskSpec.model_validate(SOAK_TASK)).id
        log = (tmp_path / "pool.log").open("ab")
        supervisor = subprocess.Popen(
            [str(SAMARA), "worker", "--processes", str(PROCESSES), "--name", p.prefix],
            env=p.env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        try:
            wait_for(lambda: len(_pids(store, p.prefix)) == PROCESSES, 120, "the pool to start")
            with coordinator_thread(store, p.settings, job_function=SAMPLE_JOB):
                busy = wait_for(
                    lambda: [r for r in task_rows(store, task_id) if r.status == "running"],
                    120,
                    "a flight under way",
                    every=0.02,
                )
                victim = busy[0].worker
                victim_pid = _pids(store, p.prefix)[victim]
                subprocess.run(["kill", "-KILL", str(victim_pid)], check=True)
                wait_for(
                    lambda: _pids(store, p.prefix).get(victim) not in (None, victim_pid),
                    120,
                    "the killed worker process to be replaced",
                )
                wait_for(lambda: task_row(store, task_id).iteration >= 1, 240, "iteration 1")
                redis.flushall_and_shutdown()
                time.sleep(REDIS_DOWN_S)
                redis.start()
                row = wait_for(lambda: finished(store, task_id), 600, "the task to finish")
            rows = task_rows(store, task_id)
            logs = (tmp_path / "pool.log").read_text()[-3000:]
            assert row.status == "done", (row.error, logs)
            assert len(rows) == BUDGET
            assert len({(r.iteration, r.key) for r in rows}) == BUDGET  # none doubled or lost
            assert all(r.status in ("done", "diverged") for r in rows), logs
            assert sum(r.status == "done" for r in rows) >= BUDGET // 2  # real losses
            killed = next(r for r in rows if r.id == busy[0].id)
            assert killed.attempts >= 2  # the killed flight was flown again, to its end
            assert supervisor.poll() is None, logs  # the pool rode out the Redis restart
            assert len(_pids(store, p.prefix)) == PROCESSES
            supervisor.send_signal(signal.SIGTERM)
            assert supervisor.wait(timeout=60) == 0, logs
            print(
                f"\nsoak: {len(rows)}/{BUDGET} samples scored once, "
                f"{sum(r.status == 'done' for r in rows)} done, "
                f"attempts {sum(r.attempts for r in rows)}, "
                f"{sum(r.enqueues > 1 for r in rows)} enqueued again"
            )
        finally:
            if supervisor.poll() is None:
                supervisor.kill()
            store.dispose()
