"""``samara bench queue``: the coordinator and queue overhead per job, with no-op jobs.

Real Redis, real worker processes (``samara worker --no-taichi``), a scratch SQLite store
(or the configured database): one task of no-op samples per run, driven by the coordinator
through the RQ executor. Reports medians over the runs:

- ``throughput_jobs_per_s``: samples finished per second of wall time;
- ``coordinator_ms_per_job``: time the coordinator spends per job in the passes that acted
  (ask, rows, enqueue, collect, tell, state; idle polling passes not counted);
- ``latency_ms_p50``: from a job's enqueue to its result in the store;
- ``worker_cpu_ms_per_job``: CPU time the worker processes spend per job (from /proc),
  which a loaded machine does not inflate the way it inflates wall times.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Any

from services.coordinator import Coordinator
from services.executors import RQExecutor
from shared.config import Settings
from shared.errors import ConfigurationError
from shared.queueing import NOOP_JOB, queue_name
from shared.schemas import TaskSpec
from shared.store import Store, samples, tasks, workers

WORKER_START_TIMEOUT_S = 60.0
"""How long the worker processes may take to report in."""

BENCH_BASES = ["seed00", "seed10", "seed20"]
"""Seed keys of the bench task (no-op jobs never load them)."""


def _bench_spec(jobs: int, iterations: int) -> TaskSpec:
    probes = max(1, jobs // iterations - 1)
    return TaskSpec.model_validate(
        {
            "name": "bench-queue",
            "kind": "spin",
            "bases": BENCH_BASES,
            "simulation": {"grid": 16, "steps": 10},
            "optimizer": {"kind": "random", "iterations": iterations, "probes": probes},
        }
    )


def _start_workers(
    settings: Settings, n: int, env: dict[str, str]
) -> list[subprocess.Popen[bytes]]:
    samara = Path(sys.executable).with_name("samara")
    command = [str(samara)] if samara.exists() else [sys.executable, "-m", "services.cli"]
    return [
        subprocess.Popen(
            [
                *command,
                "worker",
                "--processes",
                "1",
                "--queues",
                "cpu",
                "--no-taichi",
                "--name",
                f"{settings.queue_prefix}-w{i}",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for i in range(n)
    ]


def bench_queue(
    base: Settings, *, jobs: int = 300, workers_n: int = 2, runs: int = 3
) -> dict[str, Any]:
    """Run the benchmark; the JSON-able report."""
    scratch = tempfile.mkdtemp(prefix="samara-bench-")
    settings = base.model_copy(
        update={
            "database_url": base.database_url or f"sqlite:///{Path(scratch) / 'bench.db'}",
            "queue_prefix": f"bench-{uuid.uuid4().hex[:8]}",
            "job_kind": "noop",
            "poll_s": 0.002,
            "heartbeat_s": 1.0,
        }
    )
    store = Store.from_settings(settings)
    executor = RQExecutor(settings)
    env = {
        **os.environ,
        "SAMARA_DATABASE_URL": settings.resolved_database_url(),
        "SAMARA_REDIS_URL": settings.redis_url,
        "SAMARA_QUEUE_PREFIX": settings.queue_prefix,
        "SAMARA_HEARTBEAT_S": "1.0",
    }
    procs = _start_workers(settings, workers_n, env)
    try:
        _wait_for_workers(store, workers_n, procs, settings.queue_prefix)
        pids = [p.pid for p in procs]
        results = [_one_run(store, executor, settings, jobs, pids) for _ in range(runs)]
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        executor.connection.delete(f"rq:queue:{queue_name(settings.queue_prefix, 'cpu')}")
        executor.close()
        store.dispose()
    keys = results[0].keys()
    medians = {k: statistics.median(r[k] for r in results) for k in keys}
    return {
        "benchmark": "queue",
        "jobs_per_run": results[0]["jobs"],
        "workers": workers_n,
        "runs": runs,
        "database": settings.resolved_database_url().split(":", 1)[0],
        **{k: round(v, 3) for k, v in medians.items() if k != "jobs"},
        "targets": {"coordinator_ms_per_job": 20.0, "throughput_jobs_per_s": 50.0},
        "load_average": list(os.getloadavg()),
    }


def _wait_for_workers(
    store: Store, n: int, procs: list[subprocess.Popen[bytes]], prefix: str
) -> None:
    deadline = time.monotonic() + WORKER_START_TIMEOUT_S
    while time.monotonic() < deadline:
        with store.reader() as s:
            seen = [
                w
                for w in workers.list_workers(s)
                if w.name.startswith("bench-") and w.state == "idle"
            ]
        if len(seen) >= n:
            return
        if any(p.poll() is not None for p in procs):
            raise ConfigurationError("a bench worker exited at start (is Redis running?)")
        time.sleep(0.1)
    raise ConfigurationError(f"bench workers did not report within {WORKER_START_TIMEOUT_S} s")


def _cpu_seconds(pids: list[int]) -> float:
    """User + system CPU time of the processes so far (0 where /proc is not there)."""
    total = 0.0
    ticks = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / ticks  # utime, stime
    return total


def _one_run(
    store: Store, executor: RQExecutor, settings: Settings, jobs: int, pids: list[int]
) -> dict[str, float]:
    spec = _bench_spec(jobs, iterations=3)
    with store.session() as s:
        task_id = tasks.create_task(s, owner="bench", spec=spec).id
    coordinator = Coordinator(store, executor, settings, job_function=NOOP_JOB)
    busy = 0.0
    cpu_before = _cpu_seconds(pids)
    start = time.perf_counter()
    while True:
        t0 = time.perf_counter()
        if coordinator.step():  # passes that found nothing to do are polling, not work
            busy += time.perf_counter() - t0
        with store.reader() as s:
            if tasks.get_task(s, task_id).status not in ("pending", "running"):
                break
        time.sleep(settings.poll_s)
    wall = time.perf_counter() - start
    worker_cpu = _cpu_seconds(pids) - cpu_before
    with store.reader() as s:
        rows = samples.task_samples(s, task_id)
    latencies = [
        (r.finished_at - r.enqueued_at) * 1e3 for r in rows if r.finished_at and r.enqueued_at
    ]
    return {
        "jobs": float(len(rows)),
        "wall_s": wall,
        "throughput_jobs_per_s": len(rows) / wall,
        "coordinator_ms_per_job": busy * 1e3 / max(len(rows), 1),
        "latency_ms_p50": statistics.median(latencies) if latencies else float("nan"),
        "worker_cpu_ms_per_job": worker_cpu * 1e3 / max(len(rows), 1),
    }
