"""The paper's Sec. 9.3 comparison: the same task optimised with its p(α) and at the nominal
launch alone, both judged under the same fresh launches.

Two arms of one task, at one budget and one optimiser seed: ``expectation`` flies every
sample at an α drawn from the task's p(α), as the task file says; ``nominal`` fixes the
optimiser's α at the centre of p(α) (``optimizer.deterministic``,
:func:`shared.tasks.nominal_alpha`), the paper's optimisation "without altering the initial
pose". Then the start, every natural base and both arms' designs are flown under the same K
fresh α of the evaluation protocol (:func:`services.paper.evaluation.reflight_alphas`: the
task's p(α), the re-flights' own seeded stream), and the best base is the one that
evaluation picks, as in every paper study. Each arm's design is compared with the best base
and with the start, and the two designs with each other, launch by launch
(:mod:`services.paired`): which holds up better under p(α), and by how much.

Embedded, the two tasks and the re-flights share one store, so the designs both arms share
(the start, the bases) are flown once; killed and started again, the comparison continues
each task where the store has it and flies only the re-flights without a result.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from services.paired import METHOD, UNDECIDED, paired_difference, study_comparison
from services.paper.evaluation import (
    REFLIGHT_STREAM,
    Design,
    Flight,
    evaluation,
    reflight_alphas,
    reflight_specs,
    single_launch,
    study_designs,
    task_evaluation,
)
from services.paper.experiments import Experiment, get_column
from services.paper.report import comparison_line, design_rows
from services.paper.runner import StudyBackend, TaskOutcome
from shared.errors import InvalidInput
from shared.schemas import ShapeWeights, TaskSpec, WeightMode

EXPECTATION, NOMINAL = "expectation", "nominal"
"""The two arms: optimised with the task's p(α), and with α fixed at the nominal launch."""

ARMS = (EXPECTATION, NOMINAL)

DESIGN_LABELS = {EXPECTATION: "optimised", NOMINAL: "optimised-nominal"}
"""Each arm's design in the evaluation's table: the expectation arm's is the protocol's own
``optimised``, so the table reads as every paper study's."""

ARM_NAMES = {EXPECTATION: "optimised with p(α)", NOMINAL: "optimised at the nominal launch"}
"""How the text report names each arm's design."""


def nominal_task(spec: TaskSpec) -> TaskSpec:
    """``spec`` with the optimiser's α fixed at the centre of p(α): the same bases, start,
    budget and seed; p(α) itself stays in the spec, for the evaluation's fresh α."""
    data = spec.model_dump(mode="json")
    data["optimizer"]["deterministic"] = True
    data["name"] = f"{spec.name}-nominal"
    return TaskSpec.model_validate(data)


def arm_tasks(spec: TaskSpec) -> dict[str, TaskSpec]:
    """Each arm's task; InvalidInput where there is nothing to compare: p(α) a single launch
    (both arms would be the same optimisation), or a task that fixes α already."""
    if single_launch(spec):
        raise InvalidInput(
            f"task {spec.name!r} launches from one α: with and without p(α) are the same task"
        )
    if spec.optimizer.deterministic:
        raise InvalidInput(
            f"task {spec.name!r} fixes α already (optimizer.deterministic): give the task "
            "with its p(α)"
        )
    return {EXPECTATION: spec, NOMINAL: nominal_task(spec)}


def robustness_designs(spec: TaskSpec, designs: Mapping[str, ShapeWeights | None]) -> list[Design]:
    """The start, each base, and each arm's design that exists (``designs``: by arm)."""
    out = study_designs(spec, None)
    out += [Design(DESIGN_LABELS[a], w) for a in ARMS if (w := designs.get(a)) is not None]
    return out


def shown_designs(designs: list[Design], ev: dict[str, Any]) -> list[Design]:
    """The designs the figures show: the start, the best base and both arms' designs."""
    wanted = ["start", f"base:{ev['best_base']}", *DESIGN_LABELS.values()]
    by_label = {d.label: d for d in designs}
    return [by_label[label] for label in wanted if label in by_label]


def comparisons(ev: dict[str, Any]) -> dict[str, Any]:
    """From the evaluation's table: each arm's design against the best base (and, under
    ``start``, the start), and the expectation arm's design against the nominal arm's
    (negative: the design optimised with p(α) loses less); None where a side is missing."""
    table, best = ev["designs"], ev["best_base"]
    arms = {a: study_comparison(table, best, design=DESIGN_LABELS[a]) for a in ARMS}
    mine, theirs = (table.get(DESIGN_LABELS[a]) for a in ARMS)
    head = (
        paired_difference(mine["per_launch"], theirs["per_launch"])
        if mine is not None and theirs is not None
        else None
    )
    return {"method": METHOD, "best_base": best, **arms, "expectation_vs_nominal": head}


def holds_up_better(head: dict[str, Any] | None) -> str | None:
    """The arm whose design holds up better under p(α) by the paired verdict; None where
    the interval does not tell them apart (or there is no pair)."""
    if head is None or head["verdict"] == UNDECIDED:
        return None
    return EXPECTATION if head["verdict"] == "better" else NOMINAL


def _arm(task: TaskSpec, outcome: TaskOutcome) -> dict[str, Any]:
    return {
        "task": task.name,
        "alpha": "fixed at the nominal launch" if task.optimizer.deterministic else "p(α)",
        "design": DESIGN_LABELS[NOMINAL if task.optimizer.deterministic else EXPECTATION],
        "task_id": outcome.task_id,
        "status": outcome.status,
        "error": outcome.error,
        "iterations": outcome.iterations,
        "samples": sum(outcome.samples.values()),
        "sample_statuses": outcome.samples,
        "optimiser_best_loss": outcome.best_loss,
        "weights": outcome.best_weights.coefficients() if outcome.best_weights else None,
    }


def run_robustness(
    experiment: Experiment,
    spec: TaskSpec,
    backends: Mapping[str, StudyBackend],
    *,
    reflights: int,
    progress: Callable[[str], None] = lambda _: None,
) -> tuple[dict[str, Any], dict[str, TaskOutcome], list[Design], dict[str, Flight]]:
    """Both arms' tasks (each on ``backends[arm]``), then the evaluation of the start, the
    bases and both designs (flown on the expectation arm's backend), each arm's evaluation
    told to its task; the report (without files or wall time). ``reflights`` is checked at
    the entry point (:func:`services.paper.evaluation.check_evaluation`)."""
    from shared.tasks import alpha_for, nominal_alpha

    tasks = arm_tasks(spec)
    alphas = reflight_alphas(spec, reflights)
    outcomes: dict[str, TaskOutcome] = {}
    for arm, task in tasks.items():
        fixed = ", α fixed at the nominal launch" if arm == NOMINAL else ", α ~ p(α)"
        progress(
            f"{experiment.name}, {arm} arm: the design task "
            f"({task.optimizer.iterations} iterations{fixed})"
        )
        outcomes[arm] = backends[arm].run_task(task)
    designs = robustness_designs(spec, {a: o.best_weights for a, o in outcomes.items()})
    specs = reflight_specs(spec, designs, alphas)
    progress(
        f"{experiment.name}: evaluation, {len(designs)} designs × {len(alphas)} fresh α "
        f"from p(α) ({len(specs)} flights)"
    )
    flights = backends[EXPECTATION].fly(specs)
    ev = evaluation(designs, alphas, flights)
    compared = comparisons(ev)
    for arm, outcome in outcomes.items():
        mine = evaluation(study_designs(spec, outcome.best_weights), alphas, flights)
        told = task_evaluation({"reflights": len(alphas), "evaluation": mine})
        backends[arm].publish(outcome.task_id, told)
    status = next((o.status for o in outcomes.values() if o.status != "done"), "done")
    report = {
        "study": "robustness",
        "experiment": experiment.name,
        "section": experiment.section,
        "task": spec.name,
        "status": status,
        "library": spec.library,
        "bases": list(spec.bases),
        "mode": spec.mode.value,
        "weight_sum_max": spec.weight_sum_max if spec.mode is WeightMode.arbitrary else None,
        "budget": {"iterations": spec.optimizer.iterations, "probes": spec.optimizer.probes},
        "alpha": alpha_for(spec).model_dump(mode="json"),
        "nominal_alpha": nominal_alpha(alpha_for(spec)).model_dump(mode="json"),
        "arms": {arm: _arm(tasks[arm], outcomes[arm]) for arm in ARMS},
        "reflights": len(alphas),
        "reflight_samples": len(specs),
        "reflight_seed": [spec.optimizer.seed, REFLIGHT_STREAM],
        "reflight_alphas": [a.model_dump(mode="json") for a in alphas],
        "evaluation": ev,
        "best_base": ev["best_base"],
        "comparison": compared,
        "holds_up_better": holds_up_better(compared["expectation_vs_nominal"]),
    }
    return report, outcomes, designs, flights


def robustness_table(report: dict[str, Any]) -> str:
    """The comparison as plain text: the evaluation's designs, each arm's verdicts against
    the best base and the start, the head-to-head verdict (lower loss is better)."""
    ev, compared = report["evaluation"], report["comparison"]
    budget = report["budget"]
    lines = [
        f"{report['experiment']} (Sec. {report['section']}), with and without p(α): "
        f"{budget['iterations']} iterations × {budget['probes'] + 1} samples per arm; each "
        f"design flown under the same {report['reflights']} fresh α from p(α) "
        "(lower loss is better)"
    ]
    if "column" in report:
        lines.append(f"column {report['column']}: {get_column(report['column']).description}")
    lines += design_rows(ev)
    best = f"the best base ({compared['best_base']})"
    for arm in ARMS:
        c = compared[arm]
        if c is not None:
            lines.append(comparison_line(c, ARM_NAMES[arm], best))
            lines.append(comparison_line(c["start"], ARM_NAMES[arm], "the start"))
    head = compared["expectation_vs_nominal"]
    if head is not None:
        lines.append(comparison_line(head, ARM_NAMES[EXPECTATION], ARM_NAMES[NOMINAL]))
        winner = report["holds_up_better"]
        text = "holds up better under p(α): "
        text += "neither, by the paired interval" if winner is None else ARM_NAMES[winner]
        if head["mean_difference"] is not None:
            text += f"; loss with p(α) − nominal: {head['mean_difference']:+.4g} a launch"
        if head["ci95_difference"] is not None:
            low, high = head["ci95_difference"]
            text += f" (95 % interval {low:+.4g} to {high:+.4g})"
        lines.append(text)
    return "\n".join(lines)
