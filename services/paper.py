"""The paper's experiments (Sec. 9.1–9.5) as studies: the design task, then its evaluation.

A study runs an experiment's task file (``examples/paper/NAME.yaml``) through the job
machinery, embedded here (:class:`EmbeddedStudy`: a SQLite store in the study's folder, the
coordinator, the inline executor) or on a pool (the CLI's API client), and then applies the
paper's evaluation protocol: the start shape, every natural base and the optimised shape are
each flown again under the same K fresh launches α (default 12) drawn from the task's p(α)
with a seed of their own, never the optimiser's. The best natural base is the base with the
lowest mean loss over those flights; the report gives the mean and spread of each design, the
relative change of the optimised design against the best base, and the figures (loss curve,
radar of the weights as the paper's Figs. 10–11, the shapes before and after, trajectories).

Everything a study has done is in its store: started again after a kill, it continues the
task where the store has it and flies only the re-flights that have no result yet.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from shared.errors import Conflict, InvalidInput
from shared.registry import lookup
from shared.schemas import (
    FINAL_SAMPLE_STATUSES,
    InitialCondition,
    LossSpec,
    SampleSpec,
    ShapeWeights,
    SimulationSpec,
    TaskSpec,
    WeightMode,
)

log = logging.getLogger(__name__)

PAPER_TASKS = Path(__file__).resolve().parents[1] / "examples" / "paper"
"""The experiments' task files."""

REFLIGHTS = 12
"""Fresh launches each design is flown under in the evaluation (the paper's protocol)."""

REFLIGHT_STREAM = 12
"""Second word of the re-flights' seed, [optimizer.seed, this]: a stream the optimiser
(seeded with optimizer.seed alone) never draws from."""

STUDY_OWNER = "paper"
"""Owner of a study's task in its own store."""

STORE_FILE = "study.db"
LOCK_FILE = "study.lock"


@dataclass(frozen=True)
class Experiment:
    """One of the paper's experiments."""

    name: str
    section: str
    kind: str
    """The task kind its task file must have."""


EXPERIMENTS: dict[str, Experiment] = {
    "descent": Experiment("descent", "9.1", "descent"),
    "spin": Experiment("spin", "9.2", "spin"),
    "distance": Experiment("distance", "9.3", "distance"),
    "boomerang": Experiment("boomerang", "9.4", "boomerang"),
    "fabrication": Experiment("fabrication", "9.5", "spin"),
}
"""The paper's experiments, by name."""


def get_experiment(name: str) -> Experiment:
    """The experiment, or UnknownKey naming the known ones."""
    return lookup(EXPERIMENTS, name, "experiment", "known experiments")


@dataclass(frozen=True)
class Column:
    """A configuration every experiment is run in: a column of docs/results.md."""

    name: str
    description: str
    simulation: dict[str, Any] = field(default_factory=dict)
    """SimulationSpec fields it sets over the task file's, unless the task flies a built
    prototype (``mass_model: prototype``): its masses are measured, and the public code
    flew them too, so every column keeps them."""

    def configure(self, simulation: dict[str, Any]) -> dict[str, Any]:
        """The task's SimulationSpec fields (JSON) in this column's configuration."""
        if simulation.get("mass_model") == "prototype":
            return simulation
        return {**simulation, **self.simulation}


COLUMNS: dict[str, Column] = {
    "samara": Column("samara", "samara's default flight, as the task file gives it"),
    "reproduction": Column(
        "reproduction",
        "the paper's own configuration: the public code's mass model (nut at the shot "
        "shape's origin, the shell as equal masses on the vertices; a built prototype's "
        "own masses) on the task's lattice",
        {"mass_model": "paper"},
    ),
}
"""The configurations an experiment is run in, by name."""

DEFAULT_COLUMN = "samara"
"""The column a study runs in unless told."""


def get_column(name: str) -> Column:
    """The column, or UnknownKey naming the known ones."""
    return lookup(COLUMNS, name, "column", "known columns")


def study_task(
    experiment: Experiment,
    task_file: Path | None = None,
    *,
    mode: str | None = None,
    budget: int | None = None,
    column: Column | None = None,
) -> TaskSpec:
    """The experiment's TaskSpec: its task file (or ``task_file``), with the weight mode
    and the iteration budget replaced when given, in ``column``'s configuration."""
    from shared.tasks.files import load_task_file

    if budget is not None and budget < 1:
        raise InvalidInput(f"--budget must be at least 1 iteration, not {budget}")
    if mode is not None and mode not in WeightMode.__members__:
        raise InvalidInput(f"--mode must be barycentric or arbitrary, not {mode!r}")
    path = task_file if task_file is not None else PAPER_TASKS / f"{experiment.name}.yaml"
    spec = load_task_file(path)
    if spec.kind != experiment.kind:
        raise InvalidInput(
            f"task file {path} is a {spec.kind!r} task; experiment {experiment.name!r} "
            f"needs kind {experiment.kind!r}"
        )
    data = spec.model_dump(mode="json")
    if mode is not None and mode != spec.mode.value:
        data["mode"] = mode
        if mode == WeightMode.barycentric.value:
            data.pop("weight_sum_max", None)  # the cap belongs to the arbitrary mode
    if column is not None and column.simulation:
        from shared.tasks import simulation_for

        data["simulation"] = column.configure(simulation_for(spec).model_dump(mode="json"))
    spec = TaskSpec.model_validate(data)
    return spec if budget is None else with_budget(spec, budget)


def with_budget(spec: TaskSpec, budget: int) -> TaskSpec:
    """``spec`` with ``budget`` optimiser iterations; InvalidInput below 1."""
    if budget < 1:
        raise InvalidInput(f"--budget must be at least 1 iteration, not {budget}")
    data = spec.model_dump(mode="json")
    data["optimizer"]["iterations"] = budget
    return TaskSpec.model_validate(data)


# -- the designs and their re-flights ---------------------------------------------------


@dataclass(frozen=True)
class Design:
    """A shape the evaluation flies: the start, a natural base, or the optimised one."""

    label: str
    weights: ShapeWeights

    @property
    def key(self) -> str:
        """The shape's digest: designs of the same coefficients share their flights."""
        coefficients = {k: round(v, 12) for k, v in self.weights.coefficients().items() if v}
        text = json.dumps(coefficients, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]


def start_weights(spec: TaskSpec) -> ShapeWeights:
    """Where the optimiser starts: the spec's initial weights, else the uniform blend."""
    from shared.optim.space import WeightSpace

    space = WeightSpace(spec.bases, spec.mode, spec.weight_sum_max)
    return space.weights(space.start(spec.initial_weights))


def study_designs(spec: TaskSpec, optimised: ShapeWeights | None) -> list[Design]:
    """The start, each base on its own, and the optimised design (once there is one)."""
    designs = [Design("start", start_weights(spec))]
    designs += [
        Design(f"base:{b}", ShapeWeights(weights={b: 1.0}, mode=WeightMode.barycentric))
        for b in spec.bases
    ]
    if optimised is not None:
        designs.append(Design("optimised", optimised))
    return designs


def reflight_alphas(spec: TaskSpec, count: int) -> list[InitialCondition]:
    """``count`` fresh α ~ p(α); a single one when p(α) is a point (every flight would be
    the same one: the simulator is deterministic). ``count`` ≥ 1 (:func:`check_evaluation`)."""
    from shared.tasks import alpha_for, nominal_alpha, sample_alpha

    dist = alpha_for(spec)
    boxes = (dist.euler, dist.velocity, dist.angular_momentum)
    if all(box.low == box.high for box in boxes):
        return [nominal_alpha(dist)]
    rng = np.random.Generator(np.random.PCG64([spec.optimizer.seed, REFLIGHT_STREAM]))
    return [sample_alpha(dist, rng) for _ in range(count)]


REFLIGHT_TAG = "reflight"
"""Prefix of the evaluation's flight ids."""

VALIDATION_TAG = "validation"
"""Prefix of the validation's flight ids (the same designs and α, another lattice)."""


def reflight_id(design: Design, index: int, tag: str = REFLIGHT_TAG) -> str:
    return f"{tag}-{design.key}-{index}"


def reflight_specs(
    spec: TaskSpec,
    designs: list[Design],
    alphas: list[InitialCondition],
    simulation: SimulationSpec | None = None,
    tag: str = REFLIGHT_TAG,
) -> list[SampleSpec]:
    """One job payload per (distinct design, α), on ``simulation`` (the task's own lattice
    unless given)."""
    from shared.tasks import loss_spec_for, simulation_for

    simulation = simulation or simulation_for(spec)
    loss: LossSpec = loss_spec_for(spec)
    out: dict[str, SampleSpec] = {}
    for design in designs:
        for j, alpha in enumerate(alphas):
            sample_id = reflight_id(design, j, tag)
            out.setdefault(
                sample_id,
                SampleSpec(
                    sample_id=sample_id,
                    role="study",
                    library=spec.library,
                    weights=design.weights,
                    alpha=alpha,
                    simulation=simulation,
                    loss=loss,
                ),
            )
    return list(out.values())


@dataclass
class Flight:
    """What one flight gave: its status, loss, error and down-sampled trajectory."""

    status: str
    loss: float | None = None
    error: str | None = None
    trajectory: dict[str, Any] | None = None


def _statistics(losses: list[float], flown: int) -> dict[str, Any]:
    return {
        "mean": float(np.mean(losses)) if losses else None,
        "spread": float(np.std(losses)) if losses else None,
        "flights": flown,
        "done": len(losses),
        "complete": flown > 0 and len(losses) == flown,
        "losses": losses,
    }


def design_losses(
    design: Design,
    alphas: list[InitialCondition],
    flights: dict[str, Flight],
    tag: str = REFLIGHT_TAG,
) -> dict[str, Any]:
    """Mean and spread of one design's loss over its re-flights, and how many gave one."""
    rows = [flights.get(reflight_id(design, j, tag)) for j in range(len(alphas))]
    losses = [
        float(f.loss)
        for f in rows
        if f is not None and f.status == "done" and f.loss is not None and math.isfinite(f.loss)
    ]
    return {"weights": design.weights.coefficients(), **_statistics(losses, len(rows))}


def evaluation(
    designs: list[Design],
    alphas: list[InitialCondition],
    flights: dict[str, Flight],
    tag: str = REFLIGHT_TAG,
) -> dict[str, Any]:
    """Mean and spread of each design's loss over the re-flights; the best base; the change.

    The spread is the standard deviation over the flights that gave a loss. A flight that
    diverged or was refused counts against its design: the best natural base is the best
    mean among the bases that finished every re-flight (among those that finished the most,
    when none did), so that a base is not crowned on the few launches it survived.
    """
    table = {design.label: design_losses(design, alphas, flights, tag) for design in designs}
    bases = {k: v for k, v in table.items() if k.startswith("base:") and v["mean"] is not None}
    if bases:
        most = max(v["done"] for v in bases.values())
        bases = {k: v for k, v in bases.items() if v["done"] == most}
    best = min(bases, key=lambda k: bases[k]["mean"]) if bases else None
    best_loss = table[best]["mean"] if best else None
    optimised = table.get("optimised", {}).get("mean")
    change = None
    if best_loss is not None and optimised is not None and best_loss != 0:
        change = (optimised - best_loss) / abs(best_loss)
    return {
        "designs": table,
        "best_base": best.removeprefix("base:") if best else None,
        "best_base_loss": best_loss,
        "best_base_complete": table[best]["complete"] if best else None,
        "start_loss": table["start"]["mean"],
        "optimised_loss": optimised,
        "relative_change": change,
        "spread": {
            "start": table["start"]["spread"],
            "best_base": table[best]["spread"] if best else None,
            "optimised": table.get("optimised", {}).get("spread"),
        },
    }


def evaluation_table(report: dict[str, Any]) -> str:
    """The re-evaluation as a plain-text table (lower loss is better)."""
    ev = report["evaluation"]
    flights = report["reflights"]
    lines = [
        f"{report['experiment']} (Sec. {report['section']}): each design flown under the same "
        f"{flights} fresh α (lower loss is better)"
    ]
    if "column" in report:
        lines.append(f"column {report['column']}: {get_column(report['column']).description}")
    lines.append(f"{'design':24s} {'mean loss':>12s} {'spread':>11s} {'flights':>8s}")

    def row(label: str, stats: dict[str, Any]) -> str:
        mean = "–" if stats["mean"] is None else f"{stats['mean']:.5g}"
        spread = "–" if stats["spread"] is None else f"{stats['spread']:.3g}"
        return f"{label:24s} {mean:>12s} {spread:>11s} {stats['done']:>4d}/{stats['flights']}"

    def rows(ev: dict[str, Any]) -> None:
        for label, stats in ev["designs"].items():
            mark = " (best base)" if label == f"base:{ev['best_base']}" else ""
            lines.append(row(label + mark, stats))
        change = ev["relative_change"]
        if change is not None:
            lines.append(
                f"optimised vs best base ({ev['best_base']}): {100 * change:+.1f} % change of "
                "the mean loss (negative: better)"
            )

    rows(ev)
    check = report.get("validation")
    if check is not None:
        grid, steps = check["lattice"]["grid"], check["lattice"]["steps"]
        lines.append(
            f"validation at the {check['fidelity']!r} fidelity ({grid}³, {steps} steps), "
            f"the first {check['reflights']} of the same α:"
        )
        rows(check["evaluation"])
    return "\n".join(lines)


# -- the figures ------------------------------------------------------------------------


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def radar_png(spec: TaskSpec, report: dict[str, Any], path: Path) -> None:
    """The weights of the start, the best base and the optimised design, one axis a base."""
    plt = _pyplot()
    bases = list(spec.bases)
    angles = np.linspace(0.0, 2.0 * np.pi, len(bases), endpoint=False)
    closed = np.concatenate([angles, angles[:1]])
    fig = plt.figure(figsize=(5, 5), dpi=100)
    ax = fig.add_subplot(111, projection="polar")
    ev = report["evaluation"]
    chosen = ["start", f"base:{ev['best_base']}", "optimised"]
    for k, label in enumerate(chosen):
        stats = ev["designs"].get(label)
        if stats is None:
            continue
        r = np.array([stats["weights"].get(b, 0.0) for b in bases])
        r = np.concatenate([r, r[:1]])
        ax.plot(closed, r, "-o", color=f"C{k}", markersize=3, label=label)
        ax.fill(closed, r, color=f"C{k}", alpha=0.1)
    ax.set_xticks(angles)
    ax.set_xticklabels(bases, fontsize=8)
    ax.set_title("weights over the bases", fontsize=10)
    ax.legend(loc="upper right", bbox_to_anchor=(1.3, 1.1), fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def shapes_png(meshes: list[tuple[str, Any]], path: Path) -> None:
    """Top views (x, y) of the given (label, mesh) shapes side by side (a mesh: vertices
    (n, 3), faces (m, 3))."""
    plt = _pyplot()
    # Shared axes: the panels show the shapes' sizes against each other too.
    fig, axes = plt.subplots(
        1, len(meshes), figsize=(3.2 * len(meshes), 3.4), dpi=100, sharex=True, sharey=True
    )
    for ax, (label, mesh) in zip(np.atleast_1d(axes), meshes, strict=True):
        v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
        shade = np.full(len(f), 0.7)
        ax.tripcolor(v[:, 0], v[:, 1], f, facecolors=shade, cmap="copper", vmin=0, vmax=1)
        ax.set_aspect("equal")
        ax.set_title(label, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def trajectories_png(curves: list[tuple[str, list[dict[str, Any]]]], path: Path) -> None:
    """Height against time and the top view of each design's re-flights, a colour a design."""
    plt = _pyplot()
    fig, (side, top) = plt.subplots(1, 2, figsize=(9, 4), dpi=100)
    for k, (label, trajectories) in enumerate(curves):
        for j, traj in enumerate(trajectories):
            pos = np.asarray(traj.get("position") or [], dtype=float).reshape(-1, 3)
            t = np.asarray(traj.get("t") or [], dtype=float)
            if len(pos) == 0 or len(t) != len(pos):
                continue
            name = label if j == 0 else None
            side.plot(t, pos[:, 2], color=f"C{k}", alpha=0.6, linewidth=1, label=name)
            top.plot(pos[:, 0], pos[:, 1], color=f"C{k}", alpha=0.6, linewidth=1)
    side.set_xlabel("t (s)")
    side.set_ylabel("z (m)")
    side.set_title("height of the centre of mass")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_title("top view")
    top.set_aspect("equal", adjustable="datalim")
    if side.get_legend_handles_labels()[0]:
        side.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


@dataclass
class HistoryPoint:
    """A sample of the task for the loss curve (the fields ``loss_curve_png`` reads)."""

    iteration: int
    role: str
    loss: float | None


def write_figures(
    spec: TaskSpec,
    report: dict[str, Any],
    history: list[HistoryPoint],
    flights: dict[str, Flight],
    designs: list[Design],
    shape_of: Callable[[ShapeWeights], Any],
    out: Path,
) -> tuple[dict[str, str], dict[str, str]]:
    """The study's PNGs in ``out``: written files and, for each that could not be, why."""
    from services.report import Artefacts, loss_curve_png

    artefacts = Artefacts()

    def attempt(name: str, make: Callable[[Path], None]) -> None:
        artefacts.attempt(name, out / f"{name}.png", make)

    ev = report["evaluation"]
    shown = validation_designs(designs, ev)
    n = report["reflights"]
    attempt("loss_curve", lambda p: loss_curve_png(history, p))
    attempt("radar", lambda p: radar_png(spec, report, p))
    attempt("shapes", lambda p: shapes_png([(d.label, shape_of(d.weights)) for d in shown], p))
    curves = [
        (
            d.label,
            [
                f.trajectory
                for j in range(n)
                if (f := flights.get(reflight_id(d, j))) is not None and f.trajectory
            ],
        )
        for d in shown
    ]
    attempt("trajectories", lambda p: trajectories_png(curves, p))
    return artefacts.files, artefacts.missing


# -- running a study --------------------------------------------------------------------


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
    """

    def __init__(
        self,
        settings: Any,
        out: Path,
        runner_for: Callable[[Any], SpecRunner],
        on_iteration: Callable[[Any], None] | None = None,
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
        for row in rows:
            if as_current(row.spec) == wanted:
                return str(row.id)
        if rows:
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
        executor = InlineExecutor(self.settings, self.store)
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
    progress: Callable[[str], None] = lambda _: None,
) -> tuple[dict[str, Any], TaskOutcome, list[Design], dict[str, Flight]]:
    """The design task, then the evaluation, then (``validation``: how many of the same α)
    the validation; the report (without files or wall time). The counts are checked at
    the entry point (:func:`check_evaluation`), before any store exists."""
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
    ev = evaluation(designs, alphas, flights)
    report["evaluation"] = ev
    for key in ("start_loss", "best_base", "best_base_loss", "optimised_loss", "spread"):
        report[key] = ev[key]
    report["relative_change"] = ev["relative_change"]
    if validation is not None:
        report["validation"] = validate(spec, backend, designs, alphas[:validation], ev, progress)
    return report, outcome, designs, flights


def check_evaluation(reflights: int, validation: int | None) -> None:
    """InvalidInput unless there is at least one fresh α and ``validation`` (None: none)
    takes 1 to ``reflights`` of them."""
    if reflights < 1:
        raise InvalidInput(f"--reflights must be at least 1, not {reflights}")
    if validation is not None and not 1 <= validation <= reflights:
        raise InvalidInput(
            f"--validate takes 1 to {reflights} of the evaluation's α, not {validation}"
        )


def validation_designs(designs: list[Design], ev: dict[str, Any]) -> list[Design]:
    """The designs a study's claim rests on: the start, the best base and the optimised."""
    wanted = {"start", f"base:{ev['best_base']}", "optimised"}
    return [d for d in designs if d.label in wanted]


def validate(
    spec: TaskSpec,
    backend: StudyBackend,
    designs: list[Design],
    alphas: list[InitialCondition],
    ev: dict[str, Any],
    progress: Callable[[str], None] = lambda _: None,
) -> dict[str, Any]:
    """The start, the best base and the optimised design flown again under ``alphas`` at
    the validation fidelity (:data:`shared.sim.fidelities.VALIDATION`): does the gain
    survive the finer lattice? Its flights are the study's too, so a restart keeps them."""
    from shared.sim.fidelities import VALIDATION, get_fidelity
    from shared.tasks import simulation_for

    fidelity = get_fidelity(VALIDATION)
    fine = fidelity.apply(simulation_for(spec))
    chosen = validation_designs(designs, ev)
    specs = reflight_specs(spec, chosen, alphas, fine, VALIDATION_TAG)
    progress(
        f"validation at the {fidelity.name!r} fidelity ({fine.grid}³, {fine.steps} steps): "
        f"{len(chosen)} designs × {len(alphas)} α ({len(specs)} flights)"
    )
    flights = backend.fly(specs)
    return {
        "fidelity": fidelity.name,
        "refine": fidelity.refine,
        "lattice": {"grid": fine.grid, "dx": fine.dx, "dt": fine.dt, "steps": fine.steps},
        "reflights": len(alphas),
        "flights": len(specs),
        "evaluation": evaluation(chosen, alphas, flights, VALIDATION_TAG),
    }
