"""The coordinator: drives every running task, ask → sample rows → jobs → results → tell.

Everything it knows is in the store. Each pass (:meth:`Coordinator.step`) it

1. starts pending tasks (builds their optimiser from the spec);
2. for each running task, makes sure the current iteration's samples have rows and jobs,
   and once they are all final (or the straggler deadline has passed and enough are in)
   tells the optimiser, then commits its state, the iteration counter and the best design
   in one transaction;
3. marks the unfinished samples of cancelled or failed tasks failed, withdrawing their jobs;
4. sweeps: samples whose lease ran out (a worker died) and queued samples whose job the
   queue lost (Redis flushed) get a new job; RQ's own cleanup runs far too rarely for that.

Killed and restarted at any point, it goes on from the store: the optimiser state saved
after iteration i asks iteration i+1 again, sample rows are keyed by (task, sample key) and
inserted idempotently, and results are written once.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from services.dispatch import enqueue_specs, sample_spec, submit_samples
from services.executors import Executor
from shared.config import Settings
from shared.errors import SamaraError
from shared.optim.base import Evaluation, Optimizer, Sample
from shared.queueing import JOB_FUNCTIONS
from shared.schemas import FINAL_SAMPLE_STATUSES, SampleSpec, TaskSpec
from shared.store import Store, samples, tasks
from shared.store.models import SampleRow, TaskRow

log = logging.getLogger(__name__)

SWEEP_EVERY_S = 2.0
"""How often the sweep for abandoned and lost jobs runs."""

LOST_CHECK_AFTER_S = 5.0
"""A queued sample's job is looked for in the queue only once it has waited this long."""

MAX_TASK_ERRORS = 5
"""Unexpected errors in a row while driving one task before it is marked failed."""

MAX_BACKOFF_S = 30.0
"""Longest wait between passes while the database or the queue is unreachable."""


def unreachable(exc: BaseException) -> bool:
    """Whether ``exc`` says the database or Redis is unreachable (an outage, not a bug)."""
    from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError

    if isinstance(exc, OperationalError | InterfaceError):
        return True
    if isinstance(exc, DBAPIError) and exc.connection_invalidated:
        return True
    from redis.exceptions import ConnectionError as RedisConnectionError
    from redis.exceptions import TimeoutError as RedisTimeoutError

    return isinstance(exc, RedisConnectionError | RedisTimeoutError)


class OptimizerFactory(Protocol):
    """Builds optimisers from a task spec, fresh or from a saved state."""

    def make(self, spec: TaskSpec) -> Optimizer: ...

    def restore(self, spec: TaskSpec, state: dict[str, Any]) -> Optimizer: ...


class DefaultOptimizers:
    """The optimisers of ``shared.optim`` (imported on first use)."""

    def make(self, spec: TaskSpec) -> Optimizer:
        from shared.optim import make_optimizer

        return make_optimizer(spec)

    def restore(self, spec: TaskSpec, state: dict[str, Any]) -> Optimizer:
        from shared.optim import restore_optimizer

        return restore_optimizer(spec, state)


@dataclass
class _Driven:
    """The coordinator's in-memory view of one task (rebuilt from the store when stale)."""

    optimizer: Optimizer
    spec: TaskSpec
    submitted: set[str] = field(default_factory=set)
    """Keys of the samples whose rows and jobs this coordinator has made sure of."""


IterationHook = Callable[[TaskRow], None]


class Coordinator:
    """Drives tasks through an executor; see the module docstring."""

    def __init__(
        self,
        store: Store,
        executor: Executor,
        settings: Settings,
        *,
        optimizers: OptimizerFactory | None = None,
        job_function: str | None = None,
        on_iteration: IterationHook | None = None,
    ) -> None:
        self.store = store
        self.executor = executor
        self.settings = settings
        self.optimizers = optimizers or DefaultOptimizers()
        self.job_function = job_function or JOB_FUNCTIONS[settings.job_kind]
        self.on_iteration = on_iteration
        self._driven: dict[str, _Driven] = {}
        self._errors: dict[str, int] = {}
        self._last_sweep = 0.0

    # -- the loop -------------------------------------------------------------------------

    def step(self) -> int:
        """One pass over every active task, the clean-up and (when due) the sweep.

        Returns how much happened (iterations told, jobs run inline, jobs re-enqueued), so
        that callers can pass again at once when something did.
        """
        with self.store.reader() as s:
            active = tasks.active_task_ids(s)
        done = 0
        for task_id in active:
            done += self._drive_guarded(task_id)
        done += self._clean_up_stopped()
        done += self.executor.pump()
        if time.monotonic() - self._last_sweep >= SWEEP_EVERY_S:
            self._last_sweep = time.monotonic()
            done += self.sweep()
        return done

    def run(self, stop: threading.Event) -> None:
        """Pass until ``stop`` is set, backing off while the database or queue is down."""
        backoff = self.settings.poll_s
        while not stop.is_set():
            try:
                busy = self.step()
                backoff = self.settings.poll_s
            except Exception:
                log.exception("coordinator pass failed; retrying in %.1f s", backoff)
                stop.wait(backoff)
                backoff = min(backoff * 2, MAX_BACKOFF_S)
                continue
            if not busy:
                stop.wait(self.settings.poll_s)

    def run_task(self, task_id: str, *, timeout_s: float | None = None) -> TaskRow:
        """Drive until ``task_id`` is final (embedded runs); the final row."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            busy = self.step()
            with self.store.reader() as s:
                row = tasks.get_task(s, task_id)
            if row.status in ("done", "failed", "cancelled"):
                return row
            if deadline is not None and time.monotonic() > deadline:
                return row
            if not busy:
                time.sleep(self.settings.poll_s)

    # -- one task -------------------------------------------------------------------------

    def _drive_guarded(self, task_id: str) -> int:
        try:
            told = self._drive(task_id)
        except SamaraError as exc:
            log.warning("task %s failed: %s", task_id, exc)
            self._fail_task(task_id, str(exc))
            return 1
        except Exception as exc:
            if unreachable(exc):
                # The database or the queue is down, not this task: no strike against it;
                # the whole pass stops and ``run`` backs off until they are back.
                self._driven.pop(task_id, None)
                raise
            errors = self._errors.get(task_id, 0) + 1
            self._errors[task_id] = errors
            self._driven.pop(task_id, None)
            log.exception("driving task %s raised (%d in a row)", task_id, errors)
            if errors >= MAX_TASK_ERRORS:
                self._fail_task(task_id, f"{type(exc).__name__}: {exc}")
            return 0
        self._errors.pop(task_id, None)
        return told

    def _drive(self, task_id: str) -> int:
        with self.store.reader() as s:
            row = tasks.get_task(s, task_id)
            state = tasks.load_optimizer_state(s, task_id)
        driven = self._optimizer_for(row, state.state if state else None)
        if row.status == "pending":
            with self.store.session() as s:
                locked = tasks.get_task(s, task_id, lock=True)
                if locked.status != "pending":
                    return 0
                tasks.set_status(s, locked, "running")
                locked.iteration_started_at = time.time()
        opt = driven.optimizer
        if opt.finished:
            self._finish_task(task_id)
            return 1
        # A batch may be a redraw round of the same iteration (diverged samples drawn again),
        # so what has been submitted is tracked by sample key, not by iteration.
        batch = opt.ask()
        if any(sample.key not in driven.submitted for sample in batch):
            self._submit_batch(row, driven.spec, batch)
            driven.submitted.update(sample.key for sample in batch)
        with self.store.reader() as s:
            rows = {r.key: r for r in samples.task_samples(s, task_id, opt.iteration)}
        if any(sample.key not in rows for sample in batch):  # rows gone: insert again next pass
            driven.submitted.clear()
            return 0
        unfinished = [rows[x.key] for x in batch if rows[x.key].status not in FINAL_SAMPLE_STATUSES]
        if unfinished and not self._past_deadline(row, batch, rows, unfinished):
            return 0
        return self._tell(row, driven, batch)

    def _optimizer_for(self, row: TaskRow, state: dict[str, Any] | None) -> _Driven:
        driven = self._driven.get(row.id)
        if driven is not None and driven.optimizer.iteration == row.iteration:
            return driven
        spec = TaskSpec.model_validate(row.spec)
        opt = self.optimizers.make(spec) if state is None else self.optimizers.restore(spec, state)
        driven = _Driven(optimizer=opt, spec=spec)
        self._driven[row.id] = driven
        return driven

    def _submit_batch(self, row: TaskRow, spec: TaskSpec, batch: list[Sample]) -> None:
        news = [
            samples.NewSample(
                spec=sample_spec(row.id, spec, sample, row.library_ref),
                owner=row.owner,
                key=sample.key,
            )
            for sample in batch
        ]
        submit_samples(self.store, self.executor, self.job_function, news)

    def enqueue(self, specs: list[SampleSpec], *, enqueue: int | dict[str, int]) -> int:
        """Submit jobs for ``specs`` and record them on their rows; how many were submitted."""
        return enqueue_specs(self.store, self.executor, self.job_function, specs, enqueue=enqueue)

    def _past_deadline(
        self,
        row: TaskRow,
        batch: list[Sample],
        rows: dict[str, SampleRow],
        unfinished: list[SampleRow],
    ) -> bool:
        """Straggler policy: past ``straggler_s``, go on without the stragglers if at least
        ``straggler_quorum`` of the iteration is in; otherwise give the running ones a second
        job and wait another deadline. True when the iteration may be told now."""
        started = row.iteration_started_at or row.updated_at
        if time.time() - started < self.settings.straggler_s:
            return False
        share_in = 1.0 - len(unfinished) / max(len(batch), 1)
        with self.store.session() as s:
            if share_in >= self.settings.straggler_quorum:
                for r in unfinished:
                    samples.fail(s, r.id, "straggler: past the iteration's deadline")
                    rows[r.key] = samples.require(s, r.id)
                log.info("task %s: %d stragglers dropped", row.id, len(unfinished))
                return True
            locked = tasks.get_task(s, row.id, lock=True)
            locked.iteration_started_at = time.time()
            # Running stragglers get a second job that another worker may claim at once; the
            # first result written wins. Queued ones already wait on the queue (and the
            # sweep replaces their job if the queue lost it).
            slow = [r for r in unfinished if r.status == "running" and samples.requeue(s, r.id)]
        self.enqueue(
            [SampleSpec.model_validate(r.spec) for r in slow],
            enqueue={r.id: r.enqueues + 1 for r in slow},
        )
        log.info("task %s: %d running stragglers re-enqueued", row.id, len(slow))
        return False

    def _tell(self, row: TaskRow, driven: _Driven, batch: list[Sample]) -> int:
        opt = driven.optimizer
        with self.store.reader() as s:
            rows = {r.key: r for r in samples.task_samples(s, row.id, opt.iteration)}
        evaluations = [
            Evaluation(
                sample=sample,
                status=rows[sample.key].status,  # type: ignore[arg-type]
                loss=rows[sample.key].loss if rows[sample.key].status == "done" else None,
                metrics=dict(rows[sample.key].metrics or {}),
            )
            for sample in batch
        ]
        told_iteration = opt.iteration
        opt.tell(evaluations)
        best_weights, best_loss = opt.best()
        failed = sum(1 for e in evaluations if e.status == "failed" and not e.infeasible)
        observed = [r for r in rows.values() if r.status == "done" and r.loss is not None]
        with self.store.session() as s:
            locked = tasks.get_task(s, row.id, lock=True)
            if locked.iteration != told_iteration or locked.status not in ("running", "paused"):
                # Another coordinator told it first, or the task was stopped meanwhile.
                self._driven.pop(row.id, None)
                return 0
            tasks.save_optimizer_state(
                s,
                row.id,
                kind=driven.spec.optimizer.kind,
                iteration=opt.iteration,
                state=opt.state_dict(),
            )
            locked.iteration = opt.iteration
            locked.iteration_started_at = time.time()
            locked.updated_at = time.time()
            locked.failures += failed
            locked.best_weights = best_weights.model_dump(mode="json")
            locked.best_loss = (
                best_loss if best_loss is not None and math.isfinite(best_loss) else None
            )
            if observed:
                champion = min(observed, key=lambda r: float(r.loss or 0.0))
                held = self._sample_loss(s, locked.best_sample_id)
                if champion.loss is not None and champion.loss < held:
                    locked.best_sample_id = champion.id
            if locked.failures > driven.spec.max_failures:
                tasks.set_status(
                    s,
                    locked,
                    "failed",
                    error=f"{locked.failures} failed samples exceed max_failures="
                    f"{driven.spec.max_failures}",
                )
            elif opt.finished:
                tasks.set_status(s, locked, "done")
        if locked.status != "running":
            self._driven.pop(row.id, None)
        if self.on_iteration is not None:
            self.on_iteration(locked)
        return 1

    @staticmethod
    def _sample_loss(session: Any, sample_id: str | None) -> float:
        row = None if sample_id is None else session.get(SampleRow, sample_id)
        return float("inf") if row is None or row.loss is None else float(row.loss)

    def _finish_task(self, task_id: str) -> None:
        with self.store.session() as s:
            row = tasks.get_task(s, task_id, lock=True)
            if row.status in ("pending", "running"):
                tasks.set_status(s, row, "done")
        self._driven.pop(task_id, None)

    def _fail_task(self, task_id: str, error: str) -> None:
        with self.store.session() as s:
            row = tasks.get_task(s, task_id, lock=True)
            if row.status not in ("done", "failed", "cancelled"):
                tasks.set_status(s, row, "failed", error=error)
        self._driven.pop(task_id, None)

    # -- clean-up and sweep ---------------------------------------------------------------

    def _clean_up_stopped(self) -> int:
        """Fail the unfinished samples of cancelled and failed tasks, withdrawing their jobs."""
        with self.store.reader() as s:
            stale = samples.unfinished_of_stopped_tasks(s)
        if not stale:
            return 0
        self.executor.cancel([r.job_id for r in stale if r.job_id])
        with self.store.session() as s:
            for r in stale:
                samples.fail(s, r.id, "task stopped")
        for r in stale:
            if r.task_id is not None:
                self._driven.pop(r.task_id, None)
        return len(stale)

    def sweep(self) -> int:
        """Give new jobs to abandoned samples (lease expired) and to lost ones (job gone)."""
        now = time.time()
        with self.store.reader() as s:
            expired = samples.expired_leases(s, now)
            waiting = samples.queued_since(s, now - LOST_CHECK_AFTER_S)
        lost_ids = self.executor.lost([r.job_id for r in waiting if r.job_id])
        lost = [r for r in waiting if r.job_id is None or r.job_id in lost_ids]
        again = []
        with self.store.session() as s:
            for r in expired + lost:
                if samples.requeue(s, r.id):
                    again.append(r)
        if again:
            log.info("sweep: %d abandoned and %d lost samples re-enqueued", len(expired), len(lost))
        return self.enqueue(
            [SampleSpec.model_validate(r.spec) for r in again],
            enqueue={r.id: r.enqueues + 1 for r in again},
        )
