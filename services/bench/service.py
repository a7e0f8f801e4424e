"""The service benchmarks: real Redis, real ``samara worker`` processes, the real coordinator.

Each run makes a scratch SQLite store (or uses the configured database) and a queue prefix of
its own, starts the workers as a user would, waits until they report in warm, and drives one
task through :class:`~services.coordinator.Coordinator` and the RQ executor until it ends.

- ``samara bench queue`` (:func:`bench_queue`): no-op jobs, so what is measured is the
  coordinator and the queue. By default a ZeroGrads task at the paper's batch (the centre and
  5 probes an iteration) at the configured poll interval, as a design task sees them:
  seconds of coordinator work per iteration and per job, wall seconds per iteration,
  enqueue-to-result latency, and the workers' CPU time per job.
- ``samara bench pool`` (:func:`bench_pool`): real flights (natural seeds, the default
  flight configuration) through ``samara worker --processes N``, against the same flights
  through one worker process in the same invocation: samples an hour, MLUPS per worker and
  the efficiency, pool throughput / (N × one worker's throughput).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from services.coordinator import Coordinator
from services.executors import RQExecutor
from shared.config import Settings
from shared.errors import ConfigurationError
from shared.queueing import NOOP_JOB, SAMPLE_JOB, queue_name
from shared.schemas import TaskSpec
from shared.store import Store, samples, tasks, workers
from shared.threads import available_cores

WORKER_START_TIMEOUT_S = 120.0
"""How long the worker processes may take to report in (a cold start builds the kernels)."""

QUEUE_BENCH_BASES = ["seed00", "seed10", "seed20"]
"""Seed keys of the queue benchmark's task (no-op jobs never load them)."""

POOL_BENCH_LIBRARY = "natural5000"
"""The natural library the pool benchmark's flights are shot from."""

POOL_BENCH_BASES = [f"seed{10 * i:02d}" for i in range(8)]
"""The paper's eight base seeds: the pool benchmark blends them."""


@dataclass
class ServiceRun:
    """One benchmark run's scratch store, queue prefix and worker processes."""

    base: Settings
    job_kind: str
    poll_s: float
    settings: Settings = field(init=False)
    store: Store = field(init=False)
    executor: RQExecutor = field(init=False)
    procs: list[subprocess.Popen[bytes]] = field(default_factory=list)

    def __post_init__(self) -> None:
        scratch = tempfile.mkdtemp(prefix="samara-bench-")
        self.settings = self.base.model_copy(
            update={
                "database_url": self.base.database_url or f"sqlite:///{Path(scratch) / 'bench.db'}",
                "queue_prefix": f"bench-{uuid.uuid4().hex[:8]}",
                "job_kind": self.job_kind,
                "poll_s": self.poll_s,
                "heartbeat_s": 1.0,
            }
        )
        self.store = Store.from_settings(self.settings)
        self.executor = RQExecutor(self.settings)

    def _env(self) -> dict[str, str]:
        s = self.settings
        return {
            **os.environ,
            "SAMARA_DATABASE_URL": s.resolved_database_url(),
            "SAMARA_REDIS_URL": s.redis_url,
            "SAMARA_QUEUE_PREFIX": s.queue_prefix,
            "SAMARA_JOB_KIND": s.job_kind,
            "SAMARA_HEARTBEAT_S": "1.0",
            "SAMARA_LIBRARY_DIRS": _json_list(s.library_dirs),
        }

    def start_workers(self, args: Sequence[str], expected: int) -> None:
        """Start one ``samara worker`` command and wait until ``expected`` workers are idle."""
        samara = Path(sys.executable).with_name("samara")
        command = [str(samara)] if samara.exists() else [sys.executable, "-m", "cli"]
        name = self.settings.queue_prefix
        self.procs.append(
            subprocess.Popen(
                [*command, "worker", "--queues", "cpu", "--name", name, *args],
                env=self._env(),
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        deadline = time.monotonic() + WORKER_START_TIMEOUT_S
        while time.monotonic() < deadline:
            with self.store.reader() as s:
                idle = [
                    w
                    for w in workers.list_workers(s)
                    if w.name.startswith(name) and w.state == "idle"
                ]
            if len(idle) >= expected:
                return
            if any(p.poll() is not None for p in self.procs):
                raise ConfigurationError("a bench worker exited at start (is Redis running?)")
            time.sleep(0.1)
        raise ConfigurationError(f"bench workers did not report within {WORKER_START_TIMEOUT_S} s")

    def worker_pids(self) -> list[int]:
        """The worker processes' pids, as the workers report them (children of a pool)."""
        with self.store.reader() as s:
            return [
                int(w.pid)
                for w in workers.list_workers(s)
                if w.name.startswith(self.settings.queue_prefix) and w.pid is not None
            ]

    def drive(self, spec: TaskSpec, job_function: str) -> tuple[str, float, float]:
        """Run one task to its end: (task id, wall seconds, coordinator seconds in the passes
        that acted; idle polling passes are not counted)."""
        with self.store.session() as s:
            task_id = tasks.create_task(s, owner="bench", spec=spec).id
        coordinator = Coordinator(
            self.store, self.executor, self.settings, job_function=job_function
        )
        busy = 0.0
        start = time.perf_counter()
        while True:
            t0 = time.perf_counter()
            if coordinator.step():
                busy += time.perf_counter() - t0
            with self.store.reader() as s:
                if tasks.get_task(s, task_id).status not in ("pending", "running"):
                    break
            time.sleep(self.settings.poll_s)
        return task_id, time.perf_counter() - start, busy

    def rows(self, task_id: str) -> list[Any]:
        with self.store.reader() as s:
            return list(samples.task_samples(s, task_id))

    def close(self) -> None:
        """Stop the workers (they drain: no job runs then), drop the queue, release all."""
        for p in self.procs:
            p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=60)
            except subprocess.TimeoutExpired:
                p.kill()
        self.executor.connection.delete(f"rq:queue:{queue_name(self.settings.queue_prefix, 'cpu')}")
        self.executor.close()
        self.store.dispose()


def _json_list(paths: Sequence[Path]) -> str:
    import json

    return json.dumps([str(p) for p in paths])


def cpu_seconds(pids: Sequence[int]) -> float:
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


def _queue_spec(optimizer: str, iterations: int, probes: int) -> TaskSpec:
    return TaskSpec.model_validate(
        {
            "name": "bench-queue",
            "kind": "spin",
            "bases": QUEUE_BENCH_BASES,
            "simulation": {"grid": 16, "steps": 10},
            "optimizer": {"kind": optimizer, "iterations": iterations, "probes": probes},
        }
    )


def bench_queue(
    base: Settings,
    *,
    optimizer: str = "zerograds",
    iterations: int = 20,
    probes: int = 5,
    workers_n: int = 2,
    runs: int = 3,
    poll_s: float | None = None,
) -> dict[str, Any]:
    """The coordinator and queue overhead of a task of no-op jobs; medians over ``runs``."""
    poll = base.poll_s if poll_s is None else poll_s
    run = ServiceRun(base, "noop", poll)
    try:
        run.start_workers(["--processes", str(workers_n), "--no-taichi"], workers_n)
        pids = run.worker_pids()
        results = []
        for _ in range(runs):
            cpu0 = cpu_seconds(pids)
            task_id, wall, busy = run.drive(_queue_spec(optimizer, iterations, probes), NOOP_JOB)
            rows = run.rows(task_id)
            jobs = max(len(rows), 1)
            latencies = [
                (r.finished_at - r.enqueued_at) * 1e3
                for r in rows
                if r.finished_at and r.enqueued_at
            ]
            results.append(
                {
                    "jobs": float(len(rows)),
                    "wall_s_per_iteration": wall / iterations,
                    "coordinator_s_per_iteration": busy / iterations,
                    "coordinator_ms_per_job": busy * 1e3 / jobs,
                    "throughput_jobs_per_s": len(rows) / wall,
                    "latency_ms_p50": statistics.median(latencies) if latencies else float("nan"),
                    "worker_cpu_ms_per_job": (cpu_seconds(pids) - cpu0) * 1e3 / jobs,
                }
            )
    finally:
        run.close()
    medians = {k: statistics.median(r[k] for r in results) for k in results[0]}
    return {
        "benchmark": "queue",
        "optimizer": optimizer,
        "iterations": iterations,
        "samples_per_iteration": probes + 1,
        "jobs_per_run": int(medians.pop("jobs")),
        "poll_s": poll,
        "workers": workers_n,
        "runs": runs,
        "database": run.settings.resolved_database_url().split(":", 1)[0],
        **{k: round(v, 4) for k, v in medians.items()},
        "load_average": list(os.getloadavg()),
    }


def _pool_spec(samples_n: int, steps: int, grid: int, seed: int) -> TaskSpec:
    return TaskSpec.model_validate(
        {
            "name": "bench-pool",
            "kind": "spin",
            "library": POOL_BENCH_LIBRARY,
            "bases": POOL_BENCH_BASES,
            "mode": "barycentric",
            "simulation": {"grid": grid, "steps": steps},
            "optimizer": {
                "kind": "random",
                "iterations": 1,
                "probes": samples_n - 1,
                "seed": seed,
            },
        }
    )


def _phase(base: Settings, worker_args: list[str], n: int, spec: TaskSpec) -> dict[str, float]:
    """One pool of ``n`` worker processes flies ``spec``'s samples: its throughput."""
    run = ServiceRun(base, "simulate", base.poll_s)
    try:
        run.start_workers(worker_args, n)
        task_id, wall, _busy = run.drive(spec, SAMPLE_JOB)
        rows = run.rows(task_id)
    finally:
        run.close()
    done = [r for r in rows if r.status == "done"]
    if not done:
        errors = sorted({str(r.error) for r in rows})[:3]
        raise ConfigurationError(f"no bench flight finished: {errors}")
    # from the first job's start to the last result: the workers' warm-up is not counted
    span = max(r.finished_at for r in done) - min(r.started_at for r in done if r.started_at)
    flight_mlups = [float((r.metrics or {}).get("mlups", float("nan"))) for r in done]
    assert spec.simulation is not None  # the bench spec names its simulation
    cells = spec.simulation.grid**3 * spec.simulation.steps
    return {
        "samples": float(len(done)),
        "failed": float(len(rows) - len(done)),
        "wall_seconds": span,
        "task_seconds": wall,
        "samples_per_s": len(done) / span,
        "mlups_per_worker": cells * len(done) / span / n / 1e6,
        "flight_mlups_median": statistics.median(flight_mlups),
    }


def bench_pool(
    base: Settings,
    *,
    workers_n: int = 2,
    samples_n: int = 8,
    steps: int = 2000,
    grid: int = 41,
    threads: int = 1,
) -> dict[str, Any]:
    """Real flights through ``samara worker --processes N`` against one worker process.

    The baseline flies ``max(2, samples_n // workers_n)`` samples of the same task through
    one worker process with the same threads per job; efficiency is the pool's samples per
    second over ``workers_n`` times the baseline's.
    """
    common = ["--threads", str(threads)]
    single_n = max(2, samples_n // workers_n)
    single = _phase(
        base, ["--processes", "1", *common], 1, _pool_spec(single_n, steps, grid, seed=1)
    )
    pool = _phase(
        base,
        ["--processes", str(workers_n), *common],
        workers_n,
        _pool_spec(samples_n, steps, grid, seed=2),
    )
    efficiency = pool["samples_per_s"] / (workers_n * single["samples_per_s"])
    return {
        "benchmark": "pool",
        "workers": workers_n,
        "threads_per_job": threads,
        "samples": int(pool["samples"]),
        "steps": steps,
        "grid": grid,
        "library": POOL_BENCH_LIBRARY,
        "samples_per_hour": round(pool["samples_per_s"] * 3600, 1),
        "mlups_per_worker": round(pool["mlups_per_worker"], 2),
        "mlups_total": round(pool["mlups_per_worker"] * workers_n, 2),
        "efficiency": round(efficiency, 3),
        "wall_seconds": round(pool["wall_seconds"], 2),
        "single_worker": {k: round(v, 3) for k, v in single.items()},
        "pool": {k: round(v, 3) for k, v in pool.items()},
        "cores": available_cores(),
        "load_average": list(os.getloadavg()),
    }
