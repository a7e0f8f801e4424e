"""The paper's experiments (Sec. 9.1–9.5), the columns (configurations) each runs in, and
the task spec of an experiment in a column."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from shared.errors import InvalidInput
from shared.registry import lookup
from shared.schemas import LossForm, TaskSpec, WeightMode

PAPER_TASKS = Path(__file__).resolve().parents[2] / "examples" / "paper"
"""The experiments' task files."""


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
    loss_form: LossForm
    """The task's loss in this column: the paper's (``instant``) or its ``steady`` form."""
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
    "samara": Column(
        "samara",
        "samara's default flight, as the task file gives it, and the task's steady loss "
        "(averaged over the last 30 % of the flight)",
        "steady",
    ),
    "reproduction": Column(
        "reproduction",
        "the paper's own configuration: the public code's mass model (nut at the shot "
        "shape's origin, the shell as equal masses on the vertices; a built prototype's "
        "own masses) on the task's lattice, and the paper's loss (read at one instant)",
        "instant",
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
    and the iteration budget replaced when given, in ``column``'s configuration (its
    lattice settings and its form of the loss; the task file's own without a column)."""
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
    if column is not None:
        data["loss_form"] = column.loss_form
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
