"""Executors: where sample jobs run. One interface, an RQ one and an inline one.

The coordinator only submits jobs and asks which of them the queue has lost; results never
travel back through the executor, they go through the store. So the same coordinator drives
an embedded run (``InlineExecutor``: in this process, or a local process pool) and a pool of
RQ workers (``RQExecutor``).
"""

from __future__ import annotations

import contextlib
import logging
from abc import ABC, abstractmethod
from collections import deque
from concurrent.futures import Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from shared.config import Settings
from shared.errors import ConfigurationError, UnknownKey
from shared.queueing import (
    StrictJSONSerializer,
    job_id_for,
    job_payload,
    queue_kind_for,
    queue_name,
)
from shared.schemas import SampleSpec
from shared.store import Store

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Submission:
    """A job put on a queue for a sample."""

    sample_id: str
    job_id: str
    queue: str


@dataclass(frozen=True)
class Job:
    """What to submit: a sample's spec, its job function, and which enqueue this is."""

    spec: SampleSpec
    """The sample's spec, stored on its row; the job itself carries only its id."""
    function: str
    """Dotted path of the job function (``shared.queueing.SAMPLE_JOB`` / ``NOOP_JOB``)."""
    enqueue: int
    """1 for the first job of the sample, then one more for each re-enqueue."""


class Executor(ABC):
    """Runs sample jobs somewhere; results arrive in the store, not through the executor."""

    name: str

    @abstractmethod
    def submit(self, jobs: list[Job]) -> list[Submission]:
        """Enqueue the jobs (all at once where the queue allows)."""

    @abstractmethod
    def lost(self, job_ids: list[str]) -> set[str]:
        """Those of ``job_ids`` the queue no longer holds or will not run (e.g. Redis flushed)."""

    @abstractmethod
    def cancel(self, job_ids: list[str]) -> None:
        """Withdraw jobs that have not started; running ones finish (their writes are refused)."""

    def pump(self) -> int:
        """Let the executor make progress; the number of jobs it ran (inline ones run here)."""
        return 0

    def queue_stats(self) -> dict[str, dict[str, int]]:
        """Jobs per queue and state, for the API's queues endpoint."""
        return {}

    def close(self) -> None:  # noqa: B027 - most executors hold nothing to release
        """Release connections and processes."""


class InlineExecutor(Executor):
    """Jobs run by this process (``processes=0``) or by a local pool of worker processes.

    In-process jobs wait in a list until :meth:`pump` (the coordinator calls it each pass),
    so that a batch is fully submitted and recorded before the first job runs.
    """

    name = "inline"

    def __init__(
        self,
        settings: Settings,
        store: Store,
        *,
        processes: int = 0,
        libraries: dict[str, Any] | None = None,
    ) -> None:
        from worker.context import WorkerContext

        self.settings = settings
        self.processes = processes
        self._pending: deque[Job] = deque()
        self._futures: dict[str, Future[Any]] = {}
        # ``libraries``: the process's loaded libraries (a LibraryCatalog's), so that its
        # in-process jobs load none a second time
        self._context = WorkerContext(
            settings=settings,
            store=store,
            queues=["inline"],
            libraries={} if libraries is None else libraries,
        )
        # Taichi starts on the first simulation here, not before: an embedded run of no-op
        # jobs (tests, benchmarks) never needs it.
        self._context.warm_up(taichi=False)
        self._store_url = store.url
        self._pool: ProcessPoolExecutor | None = None
        if processes > 0:
            if store.engine.url.database in (None, "", ":memory:"):
                raise ConfigurationError("a process pool needs a database file or server")
            self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        from worker.pool import init_pool_process

        return ProcessPoolExecutor(
            max_workers=self.processes,
            initializer=init_pool_process,
            initargs=(self.settings.model_dump_json(), self._store_url),
        )

    def _pool_submit(self, job: Job) -> Future[Any]:
        """The job on the pool. A pool one of whose processes died (killed, out of memory)
        takes no job again: a new pool takes it, and the jobs the old one held come back as
        lost (:meth:`pump` drops them once they fail), so the coordinator enqueues them
        again once their leases lapse."""
        from worker.pool import run_in_pool

        assert self._pool is not None
        try:
            return self._pool.submit(run_in_pool, job.function, job.spec.sample_id)
        except BrokenProcessPool:
            log.warning("a process of the local pool died: a new pool of %d", self.processes)
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            return self._pool.submit(run_in_pool, job.function, job.spec.sample_id)

    def submit(self, jobs: list[Job]) -> list[Submission]:
        out = []
        for job in jobs:
            job_id = job_id_for(job.spec.sample_id, job.enqueue)
            if self._pool is not None:
                self._futures[job_id] = self._pool_submit(job)
            else:
                self._pending.append(job)
            out.append(Submission(job.spec.sample_id, job_id, self.name))
        return out

    def pump(self) -> int:
        from worker.jobs import evaluator_for, process_sample

        ran = 0
        while self._pending:
            job = self._pending.popleft()
            try:
                process_sample(self._context, job.spec.sample_id, evaluator_for(job.function))
            except Exception:  # the sample keeps its error; the sweep retries it
                log.exception("inline job for %s raised", job.spec.sample_id)
            ran += 1
        for job_id, future in list(self._futures.items()):
            if future.done():
                del self._futures[job_id]
                if future.exception() is not None:
                    log.error("pool job %s raised: %s", job_id, future.exception())
                ran += 1
        return ran

    def drain(self) -> int:
        """Run every job submitted so far to its end: those waiting here in this process,
        and wait for the pool's; how many ran. (:meth:`pump` counts only the pool's jobs that
        have finished, so a loop on it ends while the pool's are still running.)"""
        ran = self.pump()
        if self._futures:
            wait(list(self._futures.values()))
            ran += self.pump()
        return ran

    def lost(self, job_ids: list[str]) -> set[str]:
        held = {job_id_for(j.spec.sample_id, j.enqueue) for j in self._pending} | set(self._futures)
        return {j for j in job_ids if j not in held}

    def cancel(self, job_ids: list[str]) -> None:
        drop = set(job_ids)
        self._pending = deque(
            j for j in self._pending if job_id_for(j.spec.sample_id, j.enqueue) not in drop
        )
        for job_id in drop & set(self._futures):
            self._futures.pop(job_id).cancel()

    def queue_stats(self) -> dict[str, dict[str, int]]:
        return {self.name: {"queued": len(self._pending) + len(self._futures)}}

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


LOST_JOB_STATES = frozenset({"finished", "failed", "stopped", "canceled"})
"""RQ job states in which a job will not run (again): its non-final sample needs a new job."""


class RQExecutor(Executor):
    """Jobs on RQ queues in Redis, JSON-serialized, with timeout, retries and result TTL."""

    name = "rq"

    def __init__(self, settings: Settings) -> None:
        from redis import Redis
        from redis.exceptions import RedisError
        from rq import Queue

        self.settings = settings
        self.connection = Redis.from_url(settings.redis_url)
        try:
            self.connection.ping()
        except RedisError as exc:
            raise ConfigurationError(f"cannot reach Redis at {settings.redis_url}: {exc}") from None
        self.queues = {
            kind: Queue(
                queue_name(settings.queue_prefix, kind),
                connection=self.connection,
                serializer=StrictJSONSerializer,
            )
            for kind in ("cpu", "gpu")
        }

    def submit(self, jobs: list[Job]) -> list[Submission]:
        from rq import Retry

        retry = Retry(max=self.settings.job_retries) if self.settings.job_retries > 0 else None
        by_queue: dict[str, list[Any]] = {}
        out = []
        for job in jobs:
            kind = queue_kind_for(job.spec)
            queue = self.queues[kind]
            job_id = job_id_for(job.spec.sample_id, job.enqueue)
            by_queue.setdefault(kind, []).append(
                queue.prepare_data(
                    job.function,
                    args=(job_payload(job.spec.sample_id),),
                    timeout=self.settings.job_timeout_s,
                    result_ttl=self.settings.result_ttl_s,
                    failure_ttl=self.settings.result_ttl_s,
                    job_id=job_id,
                    retry=retry,
                    description=f"sample {job.spec.sample_id}",
                )
            )
            out.append(Submission(job.spec.sample_id, job_id, queue.name))
        for kind, datas in by_queue.items():
            with self.connection.pipeline() as pipe:
                self.queues[kind].enqueue_many(datas, pipeline=pipe)
                pipe.execute()
        return out

    def lost(self, job_ids: list[str]) -> set[str]:
        from rq.job import Job as RQJob

        if not job_ids:
            return set()
        jobs = RQJob.fetch_many(
            job_ids, connection=self.connection, serializer=StrictJSONSerializer
        )
        gone = set()
        for job_id, job in zip(job_ids, jobs, strict=True):
            if job is None or job.get_status(refresh=False) in LOST_JOB_STATES:
                gone.add(job_id)
        return gone

    def cancel(self, job_ids: list[str]) -> None:
        from rq.exceptions import InvalidJobOperation, NoSuchJobError
        from rq.job import Job as RQJob

        for job_id in job_ids:
            with contextlib.suppress(NoSuchJobError, InvalidJobOperation):
                RQJob.fetch(
                    job_id, connection=self.connection, serializer=StrictJSONSerializer
                ).cancel()

    def queue_stats(self) -> dict[str, dict[str, int]]:
        stats = {}
        for queue in self.queues.values():
            stats[queue.name] = {
                "queued": queue.count,
                "started": queue.started_job_registry.count,
                "failed": queue.failed_job_registry.count,
                "finished": queue.finished_job_registry.count,
            }
        return stats

    def close(self) -> None:
        self.connection.close()


def resolve_executor(
    executor: str | Executor,
    settings: Settings,
    store: Store,
    *,
    processes: int = 0,
    libraries: dict[str, Any] | None = None,
) -> Executor:
    """An executor by name (``rq``, ``inline``) or the object itself; ``libraries`` as for
    :class:`InlineExecutor`."""
    if isinstance(executor, Executor):
        return executor
    if executor == "inline":
        return InlineExecutor(settings, store, processes=processes, libraries=libraries)
    if executor == "rq":
        return RQExecutor(settings)
    raise UnknownKey(f"unknown executor {executor!r}; known: inline, rq")
