"""The queue is flushed, Redis restarts, the database drops: the task completes, no write is lost."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fault_support import (
    FAULT_REDIS_URL,
    Pool,
    PrivateRedis,
    TcpProxy,
    coordinator_thread,
    finished,
    pool,
    private_redis,
    task_row,
    task_rows,
    wait_for,
)
from service_support import StubOptimizers, tiny_spec

from shared.queueing import NOOP_JOB
from shared.store import Store, tasks

ITERATIONS, PROBES = 3, 5
BUDGET = ITERATIONS * (PROBES + 1)

OUTAGE_S = 4.0
"""How long the database stays unreachable."""

REDIS_DOWN_S = 2.0
"""How long the private Redis stays down between its SHUTDOWN and its restart."""


def _new_task(store: Store) -> str:
    spec = tiny_spec(optimizer={"kind": "random", "iterations": ITERATIONS, "probes": PROBES})
    with store.session() as s:
        return tasks.create_task(s, owner="ana", spec=spec).id


def _wait_iteration_one_queued(store: Store, task_id: str, timeout_s: float) -> None:
    """Wait until iteration 1 has begun with at least two of its jobs still on the queue."""
    wait_for(
        lambda: (
            task_row(store, task_id).iteration >= 1
            and sum(r.status == "queued" for r in task_rows(store, task_id)) >= 2
        ),
        timeout_s,
        "jobs of iteration 1 waiting on the queue",
        every=0.02,
    )


def _wait_a_job_running(store: Store, task_id: str, timeout_s: float) -> None:
    wait_for(
        lambda: any(r.status == "running" for r in task_rows(store, task_id)),
        timeout_s,
        "a job under way",
        every=0.02,
    )


@contextmanager
def _pool_on_private_redis(
    tmp_path: Path, noop_seconds: str
) -> Iterator[tuple[PrivateRedis, Pool]]:
    """A pool whose queues live on a Redis of the test's own, which it may stop and restart."""
    with (
        private_redis(tmp_path) as redis,
        pool(tmp_path, redis_url=redis.url, SAMARA_NOOP_SECONDS=noop_seconds) as p,
    ):
        yield redis, p


@contextmanager
def _task_under_way(p: Pool, workers: int) -> Iterator[tuple[Store, str, list[str]]]:
    """A new task in the pool's store, ``workers`` workers and the coordinator driving it.

    Yields the store, the task's id and the workers' names.
    """
    store = p.store()
    task_id = _new_task(store)
    names = [f"{p.prefix}-w{i}" for i in range(1, workers + 1)]
    for name in names:
        p.worker(name)
    with coordinator_thread(store, p.settings, optimizers=StubOptimizers(), job_function=NOOP_JOB):
        yield store, task_id, names


def _check_complete(store: Store, task_id: str, row: Any, logs: str) -> None:
    """The finished task ``row`` is done, with every sample of its budget scored."""
    assert row.status == "done", (row.error, logs)
    rows = task_rows(store, task_id)
    assert len(rows) == BUDGET
    assert all(r.status == "done" and r.loss is not None for r in rows)
    assert task_row(store, task_id).iteration == ITERATIONS


@pytest.mark.reliability
def test_a_flushed_queue_is_refilled_from_the_store(tmp_path: Path) -> None:
    from redis import Redis

    with pool(tmp_path, SAMARA_NOOP_SECONDS="0.3") as p:
        with _task_under_way(p, workers=1) as (store, task_id, [worker]):
            _wait_iteration_one_queued(store, task_id, 120)
            # FLUSHDB of the suite's own database: what FLUSHALL does to samara's queues,
            # without wiping the other Redis databases of this shared server.
            Redis.from_url(FAULT_REDIS_URL).flushdb()
            flushed_at = time.monotonic()
            row = wait_for(lambda: finished(store, task_id), 120, "the task to finish")
            took = time.monotonic() - flushed_at
        _check_complete(store, task_id, row, p.log(worker))
        assert max(r.enqueues for r in task_rows(store, task_id)) >= 2  # lost jobs were redone
        assert p.procs[worker].poll() is None  # the worker survived the flush
        print(f"\nredis flush: task done {took:.1f} s after FLUSHDB")


@pytest.mark.reliability
def test_a_redis_restart_is_ridden_out(tmp_path: Path) -> None:
    with _pool_on_private_redis(tmp_path, noop_seconds="0.3") as (redis, p):
        with _task_under_way(p, workers=2) as (store, task_id, workers):
            _wait_iteration_one_queued(store, task_id, 30)
            redis.flushall_and_shutdown()
            down_at = time.monotonic()
            time.sleep(REDIS_DOWN_S)
            redis.start()
            row = wait_for(lambda: finished(store, task_id), 40, "the task to finish")
            took = time.monotonic() - down_at
        logs = "\n".join(p.log(n) for n in workers)
        _check_complete(store, task_id, row, logs)
        rows = task_rows(store, task_id)
        assert len({(r.iteration, r.key) for r in rows}) == BUDGET  # none doubled, none lost
        assert max(r.enqueues for r in rows) >= 2  # the jobs Redis lost were enqueued again
        assert all(p.procs[n].poll() is None for n in workers), logs  # the pool survived
        for name in workers:  # and its rebuilt RQ workers still stop cleanly when asked
            p.procs[name].terminate()
        assert [p.procs[n].wait(timeout=15) for n in workers] == [0, 0], logs
        print(
            f"\nredis restart: down {REDIS_DOWN_S:.0f} s, task done {took:.1f} s after the "
            f"FLUSHALL + SHUTDOWN, {len(rows)}/{BUDGET} done, "
            f"{sum(r.enqueues > 1 for r in rows)} rows enqueued again, "
            f"attempts {sum(r.attempts for r in rows)}"
        )


@pytest.mark.reliability
def test_a_worker_waiting_for_redis_stops_when_asked(tmp_path: Path) -> None:
    with (
        _pool_on_private_redis(tmp_path, noop_seconds="1.0") as (redis, p),
        _task_under_way(p, workers=1) as (store, task_id, [name]),
    ):
        _wait_a_job_running(store, task_id, 30)
        redis.flushall_and_shutdown()  # the job's end then finds Redis gone
        wait_for(lambda: "Redis unreachable" in p.log(name), 20, "the worker's backoff")
        p.procs[name].terminate()
        assert p.procs[name].wait(timeout=10) == 0, p.log(name)
        redis.start()  # for the pool's clean-up of its keys


@pytest.mark.reliability
def test_a_database_outage_is_ridden_out(tmp_path: Path) -> None:
    with pool(tmp_path, SAMARA_NOOP_SECONDS="0.2", SAMARA_LEASE_S="20") as p:
        proxy = TcpProxy(5432)
        proxy.restore()
        via_proxy = p.database_url.replace("127.0.0.1:5432", f"127.0.0.1:{proxy.port}")
        p.env["SAMARA_DATABASE_URL"] = via_proxy
        with _task_under_way(p, workers=2) as (store, task_id, workers):
            _wait_a_job_running(store, task_id, 120)
            proxy.cut()
            time.sleep(OUTAGE_S)
            proxy.restore()
            row = wait_for(lambda: finished(store, task_id), 180, "the task to finish")
        logs = "\n".join(p.log(n) for n in workers)
        _check_complete(store, task_id, row, logs)
        assert all(p.procs[n].poll() is None for n in workers), logs  # no worker crashed
        proxy.cut()
