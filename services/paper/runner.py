"""Running a study: where its jobs run (embedded here, or a pool), the lock on its folder,
the design task, the evaluation's re-flights and the validation at a finer lattice, and the
study's report.

Everything a study has done is in its store: started again after a kill, it continues the
task where the store has it and flies only the re-flights that have no result yet.
"""

from __future__ import annotations

import fcntl
import logging
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from services.paper.evaluation import (
    REFLIGHT_STREAM,
    REFLIGHTS,
    VALIDATION_TAG,
    Design,
    Flight,
    evaluation,
    reflight_alphas,
    reflight_specs,
    single_launch,
    study_designs,
    task_evaluation,
    validation_designs,
)
from services.paper.experiments import Experiment
from shared.errors import Conflict
from shared.evaluations import TaskEvaluation
from shared.schemas import (
    FINAL_SAMPLE_STATUSES,
    InitialCondition,
    SampleSpec,
    ShapeWeights,
    TaskSpec,
    WeightMode,
)

log = logging.getLogger(__name__)

STUDY_OWNER = "paper"
"""Owner of a study's task in its own store."""

STORE_FILE = "study.db"
LOCK_FILE = "study.lock"


@dataclass
class HistoryPoint:
    """A sample of the task for the loss curve (the fields ``loss_curve_png`` reads)."""

    iteration: int
    role: str
    loss: float | None


@dataclass
class TaskOutcome:
    """A study's design task once it is final."""

    task_id: str
    status: str
    iterations: int
    best_weights: ShapeWeights | None
    best_loss: float | None
    error: str | None
    samples: dict[str, int] = field(default_factory=dict)
    history: list[HistoryPoint] = field(default_factory=list)


class StudyBackend(Protocol):
    """Where a study's jobs run: embedded here, or on a pool behind the API."""

    def run_task(self, spec: TaskSpec) -> TaskOutcome:
        """Submit the task (or find it again) and wait until it is final."""
        ...

    def fly(self, specs: list[SampleSpec]) -> dict[str, Flight]:
        """Fly the samples that have no final result yet; every spec's result, by id."""
        ...

    def publish(self, task_id: str, evaluation: TaskEvaluation) -> None:
        """Keep the evaluation on the task (after :meth:`run_task` and :meth:`fly`), where
        the dashboard shows it; again on a restart, replacing the earlier one."""
        ...


class SpecRunner(Protocol):
    """Runs sample specs as jobs against a store (the studies' JobRunner)."""

    def run(self, specs: list[SampleSpec]) -> dict[str, dict[str, Any]]: ...

    def close(self) -> None: ...


@contextmanager
def study_lock(out: Path) -> Iterator[None]:
    """Hold the study folder: a second process on the same folder is refused."""
    out.mkdir(parents=True, exist_ok=True)
    with (out / LOCK_FILE).open("a") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise Conflict(f"another study is running in {out}") from None
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def as_current(stored: Any) -> dict[str, Any] | None:
    """A stored task spec as this version writes it (fields added since take their
    defaults), so that a study an earlier version started is still found; None where it is
    no valid spec any more."""
    try:
        return TaskSpec.model_validate(stored).model_dump(mode="json")
    except ValueError:
        return None


class EmbeddedStudy:
    """A study's jobs in this process: its own SQLite store in the study folder, the
    coordinator and the inline executor (as ``samara run``), re-flights through ``runner``.

    Only one process holds a study folder (:func:`study_lock`), so at start every sample
    the store has as unfinished belongs to a process that died: they go back to the queue.

    ``processes`` > 0: the design task's flights run in that many worker processes of a
    local pool (:class:`services.executors.InlineExecutor`), a batch of an iteration at once;
    the re-flights take ``runner`` as it was made.

    A folder holds one study's tasks: the one :meth:`run_task` is given, or each of
    ``tasks`` for a study of several (a robustness comparison runs two); a task of any
    other spec in the store is a Conflict, so that a folder is never silently reused for
    another budget or experiment.
    """

    def __init__(
        self,
        settings: Any,
        out: Path,
        runner_for: Callable[[Any], SpecRunner],
        on_iteration: Callable[[Any], None] | None = None,
        tasks: Sequence[TaskSpec] = (),
        processes: int = 0,
    ) -> None:
        from sqlalchemy import select

        from services.catalog import LibraryCatalog
        from shared.store import Store, samples
        from shared.store.models import SampleRow

        self.settings = settings
        self.catalog = LibraryCatalog(settings.library_dirs)
        self.store = Store(f"sqlite:///{out / STORE_FILE}")
        self.store.migrate()
        self.on_iteration = on_iteration
        self._runner_for = runner_for
        self._tasks = [t.model_dump(mode="json") for t in tasks]
        self.processes = processes
        with self.store.session() as s:
            stale = s.scalars(
                select(SampleRow.id).where(SampleRow.status.not_in(FINAL_SAMPLE_STATUSES))
            ).all()
            for sample_id in stale:
                samples.requeue(s, sample_id)
        if stale:
            log.info("study: %d unfinished samples of an earlier run queued again", len(stale))

    def _find_task(self, spec: TaskSpec) -> str | None:
        from shared.store import tasks

        with self.store.reader() as s:
            rows, _ = tasks.list_tasks(s, STUDY_OWNER, limit=10)
        wanted = spec.model_dump(mode="json")
        stored = {str(row.id): as_current(row.spec) for row in rows}
        for task_id, current in stored.items():
            if current == wanted:
                return task_id
        allowed = self._tasks or [wanted]
        if any(current not in allowed for current in stored.values()):
            raise Conflict(
                "the study folder holds a study of another task (a different experiment, "
                "budget or mode): give another --out"
            )
        return None

    def run_task(self, spec: TaskSpec) -> TaskOutcome:
        from services.coordinator import Coordinator
        from services.executors import InlineExecutor
        from services.submission import submit_task
        from shared.store import samples, tasks

        task_id = self._find_task(spec)
        if task_id is None:
            task_id = submit_task(self.store, self.settings, self.catalog, STUDY_OWNER, spec).id
        else:
            log.info("study: task %s found in the store, continuing it", task_id)
        executor = InlineExecutor(self.settings, self.store, processes=self.processes)
        try:
            coordinator = Coordinator(
                self.store, executor, self.settings, on_iteration=self.on_iteration
            )
            row = coordinator.run_task(task_id)
        finally:
            executor.close()
        with self.store.reader() as s:
            rows = samples.task_samples(s, task_id)
            counts = samples.status_counts(s, task_id)
            row = tasks.get_task(s, task_id)
        return TaskOutcome(
            task_id=task_id,
            status=row.status,
            iterations=row.iteration,
            best_weights=(
                ShapeWeights.model_validate(row.best_weights) if row.best_weights else None
            ),
            best_loss=row.best_loss,
            error=row.error,
            samples=dict(counts),
            history=[HistoryPoint(r.iteration, r.role, r.loss) for r in rows],
        )

    def fly(self, specs: list[SampleSpec]) -> dict[str, Flight]:
        from shared.store import samples

        ids = [x.sample_id for x in specs]
        todo = [x for x in specs if self._flight(x.sample_id) is None]
        if todo:
            runner = self._runner_for(self.store)
            try:
                for start in range(0, len(todo), self._chunk):
                    runner.run(todo[start : start + self._chunk])
            finally:
                runner.close()
        with self.store.reader() as s:
            rows = {i: samples.get_sample(s, i) for i in ids}
        return {
            i: Flight(status=r.status, loss=r.loss, error=r.error, trajectory=r.trajectory)
            for i, r in rows.items()
        }

    _chunk = 4
    """Re-flights per batch of jobs: a kill loses at most the batch's unfinished flights."""

    def _flight(self, sample_id: str) -> str | None:
        """The final status of a re-flight in the store, or None."""
        from shared.store.models import SampleRow

        with self.store.reader() as s:
            row = s.get(SampleRow, sample_id)
            return row.status if row is not None and row.status in FINAL_SAMPLE_STATUSES else None

    def publish(self, task_id: str, evaluation: TaskEvaluation) -> None:
        from shared.store import tasks

        with self.store.session() as s:
            tasks.set_evaluation(s, task_id, STUDY_OWNER, evaluation)

    def shape(self, library: str, weights: ShapeWeights) -> Any:
        from services.shapes import ShapeService

        return ShapeService(self.catalog).shape(library, weights).mesh

    def close(self) -> None:
        self.store.dispose()


def run_study(
    experiment: Experiment,
    spec: TaskSpec,
    backend: StudyBackend,
    *,
    reflights: int = REFLIGHTS,
    validation: int | None = None,
    validation_fidelity: str | None = None,
    progress: Callable[[str], None] = lambda _: None,
) -> tuple[dict[str, Any], TaskOutcome, list[Design], dict[str, Flight]]:
    """The design task, then the evaluation, then (``validation``: how many of the same α)
    the validation at ``validation_fidelity`` (default
    :data:`shared.sim.fidelities.VALIDATION`); the report (without files or wall time). The
    counts are checked at the entry point (:func:`check_evaluation`), before any store
    exists."""
    alphas = reflight_alphas(spec, reflights)
    progress(f"{experiment.name}: the design task ({spec.optimizer.iterations} iterations)")
    outcome = backend.run_task(spec)
    designs = study_designs(spec, outcome.best_weights)
    specs = reflight_specs(spec, designs, alphas)
    progress(
        f"{experiment.name}: evaluation, {len(designs)} designs × {len(alphas)} fresh α "
        f"({len(specs)} flights)"
    )
    flights = backend.fly(specs)
    report = {
        "experiment": experiment.name,
        "section": experiment.section,
        "task": spec.name,
        "task_id": outcome.task_id,
        "status": outcome.status,
        "error": outcome.error,
        "iterations": outcome.iterations,
        "library": spec.library,
        "bases": list(spec.bases),
        "mode": spec.mode.value,
        "weight_sum_max": spec.weight_sum_max if spec.mode is WeightMode.arbitrary else None,
        "samples": sum(outcome.samples.values()),
        "sample_statuses": outcome.samples,
        "reflights": len(alphas),
        "reflight_samples": len(specs),
        "reflight_seed": [spec.optimizer.seed, REFLIGHT_STREAM],
        "optimiser_best_loss": outcome.best_loss,
    }
    ev = evaluation(designs, alphas, flights, exact=single_launch(spec))
    report["evaluation"] = ev
    for key in ("start_loss", "best_base", "best_base_loss", "optimised_loss", "spread"):
        report[key] = ev[key]
    report["relative_change"] = ev["relative_change"]
    report["comparison"] = ev["comparison"]
    if validation is not None:
        report["validation"] = validate(
            spec, backend, designs, alphas[:validation], ev, progress, validation_fidelity
        )
    backend.publish(outcome.task_id, task_evaluation(report))
    return report, outcome, designs, flights


def validate(
    spec: TaskSpec,
    backend: StudyBackend,
    designs: list[Design],
    alphas: list[InitialCondition],
    ev: dict[str, Any],
    progress: Callable[[str], None] = lambda _: None,
    fidelity_name: str | None = None,
) -> dict[str, Any]:
    """The start, the best base and the optimised design flown again under ``alphas`` at
    ``fidelity_name`` (default: :data:`shared.sim.fidelities.VALIDATION`): does the gain
    survive the finer lattice? Its flights are the study's too, so a restart keeps them;
    each fidelity's flights are tagged apart, so one study can be validated at several."""
    from shared.sim.fidelities import VALIDATION, get_fidelity
    from shared.tasks import simulation_for

    fidelity = get_fidelity(fidelity_name or VALIDATION)
    fine = fidelity.apply(simulation_for(spec))
    tag = VALIDATION_TAG if fidelity.name == VALIDATION else f"{VALIDATION_TAG}-{fidelity.name}"
    chosen = validation_designs(designs, ev)
    specs = reflight_specs(spec, chosen, alphas, fine, tag)
    progress(
        f"validation at the {fidelity.name!r} fidelity ({fine.grid}³, {fine.steps} steps): "
        f"{len(chosen)} designs × {len(alphas)} α ({len(specs)} flights)"
    )
    flights = backend.fly(specs)
    return {
        "fidelity": fidelity.name,
        "refine": fidelity.refine,
        "lattice": {
            "grid": fine.grid,
            "levels": fine.levels,
            "level_cells": fine.level_cells,
            "dx": fine.dx,
            "dt": fine.dt,
            "steps": fine.steps,
        },
        "reflights": len(alphas),
        "flights": len(specs),
        "evaluation": evaluation(chosen, alphas, flights, tag, exact=single_launch(spec)),
    }
