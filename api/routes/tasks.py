"""Tasks: create, list, read, pause, resume, cancel, their history for the curves, and the
evaluation a study reports once a task is final."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, Query, status

from api.deps import OwnedTaskDep, OwnerDep, ServicesDep
from api.schemas import IterationPoint, Page, TaskCreate, TaskCreated, TaskHistory, TaskPublic
from services.submission import submit_task
from shared.evaluations import TaskEvaluation
from shared.schemas import FINAL_SAMPLE_STATUSES, TaskStatus
from shared.store import samples, tasks

router = APIRouter(prefix="/tasks", tags=["tasks"])


@router.post("", status_code=status.HTTP_201_CREATED, response_model=TaskCreated)
def create_task(body: TaskCreate, services: ServicesDep, owner: OwnerDep) -> TaskCreated:
    """Submit a design task; the coordinator starts it."""
    row = submit_task(services.store, services.settings, services.catalog, owner, body)
    return TaskCreated(task_id=row.id, status=row.status)


@router.get("", response_model=Page[TaskPublic])
def list_tasks(
    services: ServicesDep,
    owner: OwnerDep,
    status_: TaskStatus | None = Query(None, alias="status"),
    offset: int = Query(0, ge=0),
    limit: int = Query(50, ge=1, le=500),
) -> Page[TaskPublic]:
    """The caller's tasks, newest first."""
    with services.store.reader() as s:
        rows, total = tasks.list_tasks(s, owner, status=status_, offset=offset, limit=limit)
    return Page(
        items=[TaskPublic.from_row(r) for r in rows], total=total, offset=offset, limit=limit
    )


@router.get("/{task_id}", response_model=TaskPublic)
def get_task(task_id: str, services: ServicesDep, owner: OwnerDep) -> TaskPublic:
    """One task with its progress, sample counts and best design so far."""
    with services.store.reader() as s:
        row = tasks.get_task(s, task_id, owner)
        counts = samples.status_counts(s, task_id)
    return TaskPublic.from_row(row, counts)


@router.post("/{task_id}/{action}", response_model=TaskPublic)
def act_on_task(
    task_id: str,
    action: Literal["pause", "resume", "cancel"],
    services: ServicesDep,
    owner: OwnerDep,
) -> TaskPublic:
    """Pause, resume or cancel a task (409 when its status does not allow it)."""
    with services.store.session() as s:
        row = tasks.apply_action(s, task_id, owner, action)
    return TaskPublic.from_row(row)


@router.put("/{task_id}/evaluation", response_model=TaskPublic)
def put_evaluation(
    task_id: OwnedTaskDep, body: TaskEvaluation, services: ServicesDep, owner: OwnerDep
) -> TaskPublic:
    """Keep a study's evaluation of a final task (409 while it runs): each design's mean
    and spread over the re-flights and the optimised design's paired verdicts; the
    dashboard's task page shows it."""
    with services.store.session() as s:
        row = tasks.set_evaluation(s, task_id, owner, body)
        counts = samples.status_counts(s, task_id)
        return TaskPublic.from_row(row, counts)


@router.get("/{task_id}/history", response_model=TaskHistory)
def task_history(task_id: str, services: ServicesDep, owner: OwnerDep) -> TaskHistory:
    """Per iteration: the centre's loss and weights, and the probes' losses."""
    with services.store.reader() as s:
        tasks.get_task(s, task_id, owner)
        rows = samples.task_samples(s, task_id)
    points: dict[int, IterationPoint] = {}
    for r in rows:
        point = points.setdefault(
            r.iteration,
            IterationPoint(
                iteration=r.iteration, center_loss=None, center_weights=None, probe_losses=[]
            ),
        )
        scored = r.status in FINAL_SAMPLE_STATUSES and r.loss is not None
        if r.role == "center":
            point.center_weights = dict(r.spec.get("weights", {}).get("weights", {}))
            point.center_loss = r.loss if scored else None
        elif scored and r.loss is not None:
            point.probe_losses.append(r.loss)
    return TaskHistory(task_id=task_id, iterations=[points[i] for i in sorted(points)])
