"""The REST resources: Base (shared fields) → Create (what a client sends) → Public (answers).

Request bodies reuse the contracts of ``shared.schemas`` (a task is created from a
``TaskSpec``), validated with the registries' names (:class:`EntryBody`): a request body is
where a spec enters. Answers are built from store rows by the ``from_row`` constructors.
"""

from __future__ import annotations

from typing import Any, Generic, Self, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, model_validator
from pydantic.functional_validators import ModelWrapValidatorHandler

from shared.evaluations import TaskEvaluation
from shared.schemas import (
    LibraryRef,
    OneOffSimulation,
    ShapeWeights,
    TaskSpec,
    TaskStatus,
    TrajectorySummary,
)
from shared.store.models import SampleRow, TaskRow, WorkerRow
from shared.tasks.vocabulary import entry_context

T = TypeVar("T")


def _columns(
    row: Any, model: type[BaseModel], derived: frozenset[str] | set[str] = frozenset()
) -> dict[str, Any]:
    """The fields of ``model`` read off a store row's columns of the same names (those in
    ``derived`` are the answer's own, computed by its ``from_row``)."""
    return {name: getattr(row, name) for name in model.model_fields if name not in derived}


class Page(BaseModel, Generic[T]):
    """One page of a list, with the total across pages."""

    items: list[T]
    total: int
    offset: int
    limit: int


class TaskBase(BaseModel):
    """Fields every view of a task shares."""

    name: str
    kind: str


class EntryBody(BaseModel):
    """A request body validated as a spec where it enters: with the registries' names in its
    validation context (:func:`shared.tasks.vocabulary.entry_context`), in the same one
    validation, so that an unknown task kind or mass model is refused like any other field
    (422, the field named)."""

    @model_validator(mode="wrap")
    @classmethod
    def _with_vocabulary(
        cls, data: Any, handler: ModelWrapValidatorHandler[Self], info: ValidationInfo
    ) -> Self:
        if info.context is not None and "vocabulary" in info.context:
            return handler(data)
        return cls.model_validate(data, context={**(info.context or {}), **entry_context()})


class TaskCreate(EntryBody, TaskSpec):
    """``POST /tasks``: a ``TaskSpec``."""


class TaskPublic(TaskBase):
    """A task as the API shows it: where it stands and the best design so far."""

    id: str
    status: TaskStatus
    iteration: int = Field(description="iterations told so far")
    iterations: int = Field(description="iterations of the budget")
    progress: float = Field(description="iteration / iterations, in [0, 1]")
    best_loss: float | None
    best_weights: dict[str, Any] | None
    best_sample_id: str | None
    failures: int
    error: str | None
    samples: dict[str, int] = Field(default_factory=dict, description="samples per status")
    created_at: float
    started_at: float | None
    finished_at: float | None
    spec: dict[str, Any]
    evaluation: TaskEvaluation | None = Field(
        None, description="a study's re-flights of the task's designs and their verdicts"
    )

    @classmethod
    def from_row(cls, row: TaskRow, counts: dict[str, int] | None = None) -> TaskPublic:
        return cls(
            **_columns(row, cls, derived={"progress", "samples"}),
            progress=min(1.0, row.iteration / max(row.iterations, 1)),
            samples=counts or {},
        )


class TaskCreated(BaseModel):
    """The answer to a created task."""

    task_id: str
    status: TaskStatus


class SampleBase(BaseModel):
    """Fields every view of a sample shares."""

    id: str
    iteration: int
    role: str
    status: str


class SamplePublic(SampleBase):
    """A sample (one job) and, once final, its result."""

    model_config = ConfigDict(from_attributes=True)

    task_id: str | None
    key: str
    attempts: int
    worker: str | None
    loss: float | None
    metrics: dict[str, float] | None
    timings: dict[str, float] | None
    error: str | None
    weights: dict[str, float]
    created_at: float
    started_at: float | None
    finished_at: float | None

    @classmethod
    def from_row(cls, row: SampleRow) -> SamplePublic:
        return cls(
            **_columns(row, cls, derived={"weights"}),
            weights=dict(row.spec.get("weights", {}).get("weights", {})),
        )


class IterationPoint(BaseModel):
    """One iteration of a task's history: the centre's loss and weights, the probes' losses."""

    iteration: int
    center_loss: float | None
    center_weights: dict[str, float] | None
    probe_losses: list[float]


class TaskHistory(BaseModel):
    """What the loss curve and the weights plot of the dashboard draw."""

    task_id: str
    iterations: list[IterationPoint]


class SimulationCreate(EntryBody, OneOffSimulation):
    """``POST /simulations``: one flight of one shape, outside any task."""


class SimulationPublic(SampleBase):
    """A one-off simulation job."""

    loss: float | None
    metrics: dict[str, float] | None
    error: str | None
    worker: str | None

    @classmethod
    def from_row(cls, row: SampleRow) -> SimulationPublic:
        return cls(**_columns(row, cls))


class TrajectoryPublic(BaseModel):
    """The down-sampled flight of a sample."""

    sample_id: str
    trajectory: TrajectorySummary | None


class PreviewCreate(BaseModel):
    """``POST /shapes/preview``: weights to shoot for the viewer."""

    model_config = ConfigDict(extra="forbid")

    library: LibraryRef = "builtin"
    weights: ShapeWeights


class MeshPublic(BaseModel):
    """A triangle mesh for the viewer: vertices (n, 3) and faces (m, 3), plus the nut."""

    vertices: list[tuple[float, float, float]]
    faces: list[tuple[int, int, int]]
    nut: tuple[float, float, float] | None = None


class LibraryPublic(BaseModel):
    """A seed library the service can build shapes from (``name``: its reference)."""

    name: str
    label: str | None = Field(None, description="a library by content: the name it was pushed as")
    seeds: int
    keys: list[str]


class LibraryRegistered(BaseModel):
    """A library registered by content: the reference tasks name it by."""

    library: str = Field(description="sha256:<digest>: what a task's `library` names")
    digest: str
    name: str
    seeds: int
    vertices: int
    size: int = Field(description="bytes of the archive")
    stored: bool = Field(description="stored now (false: it was registered already)")


class WorkerPublic(BaseModel):
    """A worker process as it last reported itself."""

    model_config = ConfigDict(from_attributes=True)

    name: str
    host: str
    pid: int
    queues: list[str]
    arch: str
    state: str
    current_sample: str | None
    jobs_done: int
    started_at: float
    last_seen: float

    @classmethod
    def from_row(cls, row: WorkerRow) -> WorkerPublic:
        return cls.model_validate(row)


class QueuesPublic(BaseModel):
    """Jobs per queue and state, and samples per status in the store."""

    executor: str
    queues: dict[str, dict[str, int]]
    samples: dict[str, int]


class Health(BaseModel):
    """``/healthz``."""

    status: str
    database: bool
    queue: bool
    version: str


class FieldProblem(BaseModel):
    """One refused field of a request: where it is and what is wrong with it."""

    loc: list[str]
    msg: str


class ErrorBody(BaseModel):
    """Every 4xx/5xx answer: a message naming the problem, and the refused fields if any."""

    detail: str
    errors: list[FieldProblem] | None = None
