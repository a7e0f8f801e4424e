"""Repository functions for samples: the life of one job, and its result written once.

A sample goes ``queued`` → ``running`` (claimed by a worker, under a lease the worker keeps
alive with heartbeats) → a final status (``done``, ``diverged``, ``failed``). Every write
that could race another worker is a conditional UPDATE, so that a final row is never
overwritten, whichever duplicate of a job finishes last.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from sqlalchemy import func, or_, select, update
from sqlalchemy.orm import Session

from shared.errors import NotFound
from shared.schemas import FINAL_SAMPLE_STATUSES, SampleResult, SampleSpec
from shared.store.models import SampleRow, TaskRow

_FINAL = tuple(FINAL_SAMPLE_STATUSES)


@dataclass(frozen=True)
class NewSample:
    """A sample row to add: its spec and where it belongs."""

    spec: SampleSpec
    owner: str
    key: str


class Claim(StrEnum):
    """What a worker's attempt to take a sample found."""

    claimed = "claimed"
    """The worker holds the lease now and runs the job."""
    final = "final"
    """The sample already has its result: the job is a duplicate, skip it."""
    busy = "busy"
    """Another worker holds a live lease on it: skip this duplicate."""
    exhausted = "exhausted"
    """Its attempts are spent: it has been marked failed."""
    missing = "missing"
    """No such sample (deleted with its task)."""


def add_samples(session: Session, samples: list[NewSample], now: float | None = None) -> list[str]:
    """Insert the samples not yet stored (idempotent by sample id); the ids inserted."""
    now = time.time() if now is None else now
    ids = [s.spec.sample_id for s in samples]
    existing = set(session.scalars(select(SampleRow.id).where(SampleRow.id.in_(ids))).all())
    added = []
    for new in samples:
        spec = new.spec
        if spec.sample_id in existing:
            continue
        session.add(
            SampleRow(
                id=spec.sample_id,
                task_id=spec.task_id,
                owner=new.owner,
                iteration=spec.iteration,
                key=new.key,
                role=spec.role,
                spec=spec.model_dump(mode="json"),
                status="queued",
                attempts=0,
                enqueues=0,
                created_at=now,
            )
        )
        existing.add(spec.sample_id)
        added.append(spec.sample_id)
    session.flush()
    return added


def never_enqueued(session: Session, sample_ids: list[str]) -> set[str]:
    """Those of ``sample_ids`` whose rows are queued and have had no job yet."""
    query = select(SampleRow.id).where(
        SampleRow.id.in_(sample_ids), SampleRow.enqueues == 0, SampleRow.status == "queued"
    )
    return set(session.scalars(query).all())


def get_sample(session: Session, sample_id: str, owner: str | None = None) -> SampleRow:
    """The sample ``sample_id``; NotFound if absent or another owner's."""
    row = session.get(SampleRow, sample_id)
    if row is None or (owner is not None and row.owner != owner):
        raise NotFound(f"sample {sample_id} not found")
    return row


def list_samples(
    session: Session,
    task_id: str,
    *,
    status: str | None = None,
    iteration: int | None = None,
    offset: int = 0,
    limit: int = 100,
) -> tuple[list[SampleRow], int]:
    """A page of a task's samples (by iteration, then key) and the total count."""
    query = select(SampleRow).where(SampleRow.task_id == task_id)
    if status is not None:
        query = query.where(SampleRow.status == status)
    if iteration is not None:
        query = query.where(SampleRow.iteration == iteration)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = session.scalars(
        query.order_by(SampleRow.iteration, SampleRow.key).offset(offset).limit(limit)
    ).all()
    return list(rows), int(total)


def task_samples(session: Session, task_id: str, iteration: int | None = None) -> list[SampleRow]:
    """Every sample of a task (or of one iteration of it)."""
    query = select(SampleRow).where(SampleRow.task_id == task_id)
    if iteration is not None:
        query = query.where(SampleRow.iteration == iteration)
    return list(session.scalars(query.order_by(SampleRow.iteration, SampleRow.key)).all())


def status_counts(session: Session, task_id: str | None = None) -> dict[str, int]:
    """Samples per status, of one task or of the whole store."""
    query = select(SampleRow.status, func.count()).group_by(SampleRow.status)
    if task_id is not None:
        query = query.where(SampleRow.task_id == task_id)
    return {status: int(n) for status, n in session.execute(query).all()}


def mark_enqueued(session: Session, sample_id: str, job_id: str, queue: str) -> None:
    """Record that a job for the sample is on ``queue``.

    Final rows are recorded too: a fast worker may have finished the job before this runs,
    and the row should still say which job it was (bookkeeping only; results are untouched).
    """
    session.execute(
        update(SampleRow)
        .where(SampleRow.id == sample_id)
        .values(
            job_id=job_id,
            queue=queue,
            enqueued_at=time.time(),
            enqueues=SampleRow.enqueues + 1,
        )
    )


def claim(
    session: Session,
    sample_id: str,
    worker: str,
    *,
    lease_s: float,
    max_attempts: int,
    now: float | None = None,
) -> Claim:
    """Take the sample for ``worker`` under a lease of ``lease_s`` seconds.

    It succeeds on a queued sample, or on a running one whose lease has run out (its worker
    died); the conditional UPDATE makes two workers racing for one sample see one winner.
    """
    now = time.time() if now is None else now
    row = session.get(SampleRow, sample_id)
    if row is None:
        return Claim.missing
    if row.status in FINAL_SAMPLE_STATUSES:
        return Claim.final
    leased = row.status == "running" and (row.lease_expires_at or 0.0) >= now
    if leased and row.worker != worker:
        return Claim.busy
    if row.attempts >= max_attempts:
        last = f"; last error: {row.error}" if row.error else ""
        _finish(
            session,
            sample_id,
            status="failed",
            error=f"gave up after {row.attempts} attempts{last}",
        )
        return Claim.exhausted
    claimable = or_(
        SampleRow.status == "queued",
        (SampleRow.status == "running") & (SampleRow.lease_expires_at < now),
        (SampleRow.status == "running") & (SampleRow.worker == worker),
    )
    result = session.execute(
        update(SampleRow)
        .where(SampleRow.id == sample_id, SampleRow.attempts == row.attempts, claimable)
        .values(
            status="running",
            worker=worker,
            attempts=row.attempts + 1,
            lease_expires_at=now + lease_s,
            heartbeat_at=now,
            started_at=now,
        )
        .execution_options(synchronize_session=False)
    )
    return Claim.claimed if _rowcount(result) == 1 else Claim.busy


def heartbeat(session: Session, sample_id: str, worker: str, *, lease_s: float) -> bool:
    """Extend ``worker``'s lease on the sample; False if the lease is no longer its."""
    now = time.time()
    result = session.execute(
        update(SampleRow)
        .where(
            SampleRow.id == sample_id,
            SampleRow.worker == worker,
            SampleRow.status == "running",
        )
        .values(lease_expires_at=now + lease_s, heartbeat_at=now)
        .execution_options(synchronize_session=False)
    )
    return _rowcount(result) == 1


def release(session: Session, sample_id: str, worker: str, *, error: str | None = None) -> bool:
    """Give up ``worker``'s lease at once (hand back, or a failed attempt to retry).

    The sample stays ``running`` with an expired lease: the coordinator's sweep re-enqueues
    it, and any other job for it may claim it straight away.
    """
    values: dict[str, Any] = {"lease_expires_at": 0.0}
    if error is not None:
        values["error"] = error[:4000]
    result = session.execute(
        update(SampleRow)
        .where(SampleRow.id == sample_id, SampleRow.worker == worker, SampleRow.status == "running")
        .values(**values)
        .execution_options(synchronize_session=False)
    )
    return _rowcount(result) == 1


def _finite_or_none(value: float | None) -> float | None:
    return value if value is not None and math.isfinite(value) else None


def write_result(session: Session, result: SampleResult) -> bool:
    """Store a worker's result once; False (and nothing written) if the row is final already."""
    trajectory = result.trajectory.model_dump(mode="json") if result.trajectory else None
    metrics = {k: v for k, v in result.metrics.items() if math.isfinite(v)}
    return _finish(
        session,
        result.sample_id,
        status=result.status,
        loss=_finite_or_none(result.loss),
        metrics=metrics,
        trajectory=trajectory,
        timings=result.timings,
        worker=result.worker,
        error=result.error,
    )


def _finish(session: Session, sample_id: str, *, status: str, **values: Any) -> bool:
    if values.get("worker") is None:
        values.pop("worker", None)
    if values.get("error"):
        values["error"] = str(values["error"])[:4000]
    result = session.execute(
        update(SampleRow)
        .where(SampleRow.id == sample_id, SampleRow.status.not_in(_FINAL))
        .values(status=status, finished_at=time.time(), lease_expires_at=None, **values)
        .execution_options(synchronize_session=False)
    )
    return _rowcount(result) == 1


def fail(session: Session, sample_id: str, error: str) -> bool:
    """Mark a sample failed (cancelled task, straggler, exhausted); False if already final."""
    return _finish(session, sample_id, status="failed", error=error)


def expired_leases(session: Session, now: float | None = None) -> list[SampleRow]:
    """Running samples whose worker stopped renewing its lease."""
    now = time.time() if now is None else now
    query = select(SampleRow).where(SampleRow.status == "running", SampleRow.lease_expires_at < now)
    return list(session.scalars(query).all())


def queued_since(session: Session, before: float) -> list[SampleRow]:
    """Queued samples whose job went on the queue before ``before`` (or never did)."""
    query = select(SampleRow).where(
        SampleRow.status == "queued",
        or_(SampleRow.enqueued_at.is_(None), SampleRow.enqueued_at < before),
    )
    return list(session.scalars(query).all())


def requeue(session: Session, sample_id: str) -> bool:
    """Put a non-final sample back to ``queued`` for a new job; False if it is final."""
    result = session.execute(
        update(SampleRow)
        .where(SampleRow.id == sample_id, SampleRow.status.not_in(_FINAL))
        .values(status="queued", worker=None, lease_expires_at=None)
        .execution_options(synchronize_session=False)
    )
    return _rowcount(result) == 1


def unfinished(session: Session, task_id: str) -> list[SampleRow]:
    """The task's samples that are not final."""
    query = select(SampleRow).where(SampleRow.task_id == task_id, SampleRow.status.not_in(_FINAL))
    return list(session.scalars(query).all())


def unfinished_of_stopped_tasks(session: Session) -> list[SampleRow]:
    """Samples not final whose task is cancelled or failed (they will never be told)."""
    query = (
        select(SampleRow)
        .join(TaskRow, TaskRow.id == SampleRow.task_id)
        .where(
            SampleRow.status.not_in(_FINAL),
            TaskRow.status.in_(("cancelled", "failed")),
        )
    )
    return list(session.scalars(query).all())


def require(session: Session, sample_id: str) -> SampleRow:
    """The sample, refreshed from the database (after conditional updates)."""
    row = session.get(SampleRow, sample_id, populate_existing=True)
    if row is None:
        raise NotFound(f"sample {sample_id} not found")
    return row


def _rowcount(result: Any) -> int:
    return int(getattr(result, "rowcount", 0) or 0)
