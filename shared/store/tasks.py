"""Repository functions for tasks and their optimiser states.

Each function works inside a transaction the caller opens (``with store.session() as s``),
so that the coordinator can commit an iteration's optimiser state, counters and best
design together.
"""

from __future__ import annotations

import time
import uuid
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from shared.errors import Conflict, NotFound
from shared.evaluations import TaskEvaluation
from shared.schemas import FINAL_TASK_STATUSES, TaskSpec
from shared.store.models import OptimizerStateRow, TaskRow

ACTIVE_TASK_STATUSES: frozenset[str] = frozenset({"pending", "running"})
"""The tasks the coordinator drives."""

TRANSITIONS: dict[str, dict[str, str]] = {
    "pause": {"pending": "paused", "running": "paused"},
    "resume": {"paused": "running"},
    "cancel": {"pending": "cancelled", "running": "cancelled", "paused": "cancelled"},
}
"""User actions: from-status -> to-status; any other from-status is a Conflict."""


def new_task_id() -> str:
    """A fresh, unguessable task id."""
    return uuid.uuid4().hex


def create_task(
    session: Session,
    *,
    owner: str,
    spec: TaskSpec,
    library_ref: str | None = None,
    now: float | None = None,
) -> TaskRow:
    """Add a task in status ``pending``; ``library_ref``: the library its samples name, as
    resolved at submission (None: the spec's ``library`` as written)."""
    now = time.time() if now is None else now
    row = TaskRow(
        id=new_task_id(),
        owner=owner,
        name=spec.name,
        kind=spec.kind,
        spec=spec.model_dump(mode="json"),
        status="pending",
        iteration=0,
        iterations=spec.optimizer.iterations,
        failures=0,
        library_ref=library_ref,
        created_at=now,
        updated_at=now,
    )
    session.add(row)
    session.flush()
    return row


def get_task(
    session: Session, task_id: str, owner: str | None = None, *, lock: bool = False
) -> TaskRow:
    """The task ``task_id``; NotFound if it does not exist or belongs to another owner.

    ``owner=None`` is the coordinator's view (every owner). ``lock`` takes a row lock on
    Postgres so that concurrent status changes serialise.
    """
    query = select(TaskRow).where(TaskRow.id == task_id)
    if owner is not None:
        query = query.where(TaskRow.owner == owner)
    if lock:
        query = query.with_for_update()
    row = session.scalars(query).first()
    if row is None:
        raise NotFound(f"task {task_id} not found")
    return row


def list_tasks(
    session: Session,
    owner: str,
    *,
    status: str | None = None,
    offset: int = 0,
    limit: int = 50,
) -> tuple[list[TaskRow], int]:
    """A page of the owner's tasks, newest first, and the total count."""
    query = select(TaskRow).where(TaskRow.owner == owner)
    if status is not None:
        query = query.where(TaskRow.status == status)
    total = session.scalar(select(func.count()).select_from(query.subquery())) or 0
    rows = session.scalars(
        query.order_by(TaskRow.created_at.desc(), TaskRow.id).offset(offset).limit(limit)
    ).all()
    return list(rows), int(total)


def active_task_ids(session: Session) -> list[str]:
    """Ids of every task the coordinator must drive, oldest first."""
    query = (
        select(TaskRow.id)
        .where(TaskRow.status.in_(ACTIVE_TASK_STATUSES))
        .order_by(TaskRow.created_at, TaskRow.id)
    )
    return list(session.scalars(query).all())


def count_unfinished(session: Session, owner: str) -> int:
    """The owner's tasks that are not final (pending, running, paused)."""
    query = select(func.count()).where(
        TaskRow.owner == owner, TaskRow.status.not_in(FINAL_TASK_STATUSES)
    )
    return int(session.scalar(query) or 0)


def apply_action(session: Session, task_id: str, owner: str, action: str) -> TaskRow:
    """Pause, resume or cancel a task of ``owner``; Conflict when its status forbids it."""
    row = get_task(session, task_id, owner, lock=True)
    target = TRANSITIONS[action].get(row.status)
    if target is None:
        raise Conflict(f"cannot {action} task {task_id}: it is {row.status}")
    set_status(session, row, target)
    return row


def set_status(session: Session, row: TaskRow, status: str, *, error: str | None = None) -> None:
    """Move ``row`` to ``status``, stamping start and finish times."""
    now = time.time()
    row.status = status
    row.updated_at = now
    if status == "running" and row.started_at is None:
        row.started_at = now
    if status in FINAL_TASK_STATUSES:
        row.finished_at = now
    if error is not None:
        row.error = error


def set_evaluation(
    session: Session, task_id: str, owner: str | None, evaluation: TaskEvaluation
) -> TaskRow:
    """Keep a study's evaluation of the task (replacing an earlier one); the task must be
    final, since its designs are re-flown only once it is."""
    row = get_task(session, task_id, owner, lock=True)
    if row.status not in FINAL_TASK_STATUSES:
        raise Conflict(f"task {task_id} is {row.status}: an evaluation follows a final task")
    row.evaluation = evaluation.model_dump(mode="json")
    row.updated_at = time.time()
    session.flush()
    return row


def save_optimizer_state(
    session: Session, task_id: str, *, kind: str, iteration: int, state: dict[str, Any]
) -> None:
    """Keep the optimiser's state after ``iteration`` told iterations (replacing the last)."""
    row = session.get(OptimizerStateRow, task_id)
    now = time.time()
    if row is None:
        session.add(
            OptimizerStateRow(
                task_id=task_id, kind=kind, iteration=iteration, state=state, updated_at=now
            )
        )
    else:
        row.kind, row.iteration, row.state, row.updated_at = kind, iteration, state, now
    session.flush()


def load_optimizer_state(session: Session, task_id: str) -> OptimizerStateRow | None:
    """The last saved optimiser state of a task, if any."""
    return session.get(OptimizerStateRow, task_id)
