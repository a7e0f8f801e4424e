"""The tables of the store: tasks, samples, optimiser states, API tokens, workers, libraries.

Times are Unix seconds (float) in every table: leases and deadlines are compared
arithmetically on SQLite and Postgres alike, with no time-zone conversions in between.
JSON columns hold the pydantic contracts of ``shared.schemas`` dumped in JSON mode.
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
)
from sqlalchemy.dialects.postgresql import JSONB
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

JsonColumn = JSON().with_variant(JSONB(), "postgresql")
"""Plain JSON on SQLite, JSONB on Postgres."""

ID_LENGTH = 96
"""Room for a task id plus an optimiser's sample key."""


class Base(DeclarativeBase):
    """Declarative base of every table of the store."""


class TaskRow(Base):
    """A design task: its spec, where it stands, and the best design found so far."""

    __tablename__ = "tasks"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    owner: Mapped[str] = mapped_column(String(200), index=True)
    name: Mapped[str] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(32))
    spec: Mapped[dict[str, Any]] = mapped_column(JsonColumn)
    status: Mapped[str] = mapped_column(String(16), index=True)
    iteration: Mapped[int] = mapped_column(Integer, default=0)
    """Iterations told to the optimiser so far."""
    iterations: Mapped[int] = mapped_column(Integer)
    """The budget: iterations the optimiser runs."""
    iteration_started_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    failures: Mapped[int] = mapped_column(Integer, default=0)
    """Samples of this task that ended ``failed`` (diverged ones and infeasible designs are
    data, not failures)."""
    best_loss: Mapped[float | None] = mapped_column(Float, nullable=True)
    best_weights: Mapped[dict[str, Any] | None] = mapped_column(JsonColumn, nullable=True)
    best_sample_id: Mapped[str | None] = mapped_column(String(ID_LENGTH), nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    library_ref: Mapped[str | None] = mapped_column(String(80), nullable=True)
    """The library its samples name: ``builtin`` or ``sha256:<digest>`` of a stored archive,
    resolved at submission from the spec's ``library`` (None: the spec's, as written)."""
    evaluation: Mapped[dict[str, Any] | None] = mapped_column(JsonColumn, nullable=True)
    """The ``TaskEvaluation`` a study reported for the task once its designs were re-flown."""
    created_at: Mapped[float] = mapped_column(Float)
    updated_at: Mapped[float] = mapped_column(Float)
    started_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    finished_at: Mapped[float | None] = mapped_column(Float, nullable=True)


class OptimizerStateRow(Base):
    """The optimiser's ``state_dict`` after the last told iteration of a task."""

    __tablename__ = "optimizer_states"

    task_id: Mapped[str] = mapped_column(
        String(32), ForeignKey("tasks.id", ondelete="CASCADE"), primary_key=True
    )
    kind: Mapped[str] = mapped_column(String(32))
    iteration: Mapped[int] = mapped_column(Integer)
    state: Mapped[dict[str, Any]] = mapped_column(JsonColumn)
    updated_at: Mapped[float] = mapped_column(Float)


class SampleRow(Base):
    """One job: a sample of a task (or a one-off simulation) and, once final, its result."""

    __tablename__ = "samples"
    __table_args__ = (
        Index("ix_samples_task_iteration", "task_id", "iteration"),
        Index("ix_samples_status_lease", "status", "lease_expires_at"),
    )

    id: Mapped[str] = mapped_column(String(ID_LENGTH), primary_key=True)
    task_id: Mapped[str | None] = mapped_column(
        String(32), ForeignKey("tasks.id", ondelete="CASCADE"), nullable=True
    )
    owner: Mapped[str] = mapped_column(String(200), index=True)
    iteration: Mapped[int] = mapped_column(Integer, default=0)
    key: Mapped[str] = mapped_column(String(64))
    """The optimiser's key of the sample, unique within its task."""
    role: Mapped[str] = mapped_column(String(16))
    spec: Mapped[dict[str, Any]] = mapped_column(JsonColumn)
    """The ``SampleSpec`` the job runs."""
    status: Mapped[str] = mapped_column(String(16))
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    """Times a worker has claimed the sample."""
    enqueues: Mapped[int] = mapped_column(Integer, default=0)
    """Times a job has been enqueued for it (the first, then each re-enqueue)."""
    job_id: Mapped[str | None] = mapped_column(String(128), nullable=True)
    queue: Mapped[str | None] = mapped_column(String(64), nullable=True)
    worker: Mapped[str | None] = mapped_column(String(200), nullable=True)
    lease_expires_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    heartbeat_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    created_at: Mapped[float] = mapped_column(Float)
    enqueued_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    started_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    finished_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    loss: Mapped[float | None] = mapped_column(Float, nullable=True)
    metrics: Mapped[dict[str, Any] | None] = mapped_column(JsonColumn, nullable=True)
    trajectory: Mapped[dict[str, Any] | None] = mapped_column(JsonColumn, nullable=True)
    """The down-sampled ``TrajectorySummary``."""
    timings: Mapped[dict[str, Any] | None] = mapped_column(JsonColumn, nullable=True)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)


class ApiTokenRow(Base):
    """An API token: only the SHA-256 digest of its secret is kept."""

    __tablename__ = "api_tokens"

    id: Mapped[str] = mapped_column(String(32), primary_key=True)
    owner: Mapped[str] = mapped_column(String(200), index=True)
    digest: Mapped[str] = mapped_column(String(64))
    created_at: Mapped[float] = mapped_column(Float)
    last_used_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    revoked: Mapped[bool] = mapped_column(Boolean, default=False)


class WorkerRow(Base):
    """A worker process as it last reported itself (heartbeats)."""

    __tablename__ = "workers"

    name: Mapped[str] = mapped_column(String(200), primary_key=True)
    host: Mapped[str] = mapped_column(String(200))
    pid: Mapped[int] = mapped_column(Integer)
    queues: Mapped[list[str]] = mapped_column(JsonColumn)
    arch: Mapped[str] = mapped_column(String(16))
    state: Mapped[str] = mapped_column(String(16))
    """``idle``, ``busy`` or ``stopped``."""
    current_sample: Mapped[str | None] = mapped_column(String(ID_LENGTH), nullable=True)
    jobs_done: Mapped[int] = mapped_column(Integer, default=0)
    started_at: Mapped[float] = mapped_column(Float)
    last_seen: Mapped[float] = mapped_column(Float)


class LibraryRow(Base):
    """A seed library registered by content: its canonical archive, stored once."""

    __tablename__ = "libraries"

    digest: Mapped[str] = mapped_column(String(64), primary_key=True)
    """SHA-256 of ``archive`` (``shared.shapes.archive``), lower-case hex."""
    name: Mapped[str] = mapped_column(String(200))
    """The name it was registered under (a label: references use the digest)."""
    seeds: Mapped[int] = mapped_column(Integer)
    vertices: Mapped[int] = mapped_column(Integer)
    size: Mapped[int] = mapped_column(Integer)
    archive: Mapped[bytes] = mapped_column(LargeBinary)
    owner: Mapped[str] = mapped_column(String(200))
    created_at: Mapped[float] = mapped_column(Float)
