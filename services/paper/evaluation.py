"""The paper's evaluation protocol: the start, every natural base and the optimised design
flown again under the same fresh launches α, drawn from the task's p(α) with a seed of their
own; each design's mean and spread of the loss over them, the best base, the change.

The protocol is pure: it builds the job payloads and reads the flights' results, and never
runs anything itself (:mod:`services.paper.runner` does)."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from shared.errors import InvalidInput
from shared.evaluations import TaskEvaluation
from shared.schemas import (
    InitialCondition,
    LossSpec,
    SampleSpec,
    ShapeWeights,
    SimulationSpec,
    TaskSpec,
    WeightMode,
)

REFLIGHTS = 12
"""Fresh launches each design is flown under in the evaluation (the paper's protocol)."""

REFLIGHT_STREAM = 12
"""Second word of the re-flights' seed, [optimizer.seed, this]: a stream the optimiser
(seeded with optimizer.seed alone) never draws from."""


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


def single_launch(spec: TaskSpec) -> bool:
    """Whether the task's p(α) is one launch (every flight of a design is the same one)."""
    from shared.tasks import alpha_for

    dist = alpha_for(spec)
    return all(box.low == box.high for box in (dist.euler, dist.velocity, dist.angular_momentum))


def reflight_alphas(spec: TaskSpec, count: int) -> list[InitialCondition]:
    """``count`` fresh α ~ p(α); a single one when p(α) is a point (every flight would be
    the same one: the simulator is deterministic). ``count`` ≥ 1 (:func:`check_evaluation`)."""
    from shared.tasks import alpha_for, nominal_alpha, sample_alpha

    dist = alpha_for(spec)
    if single_launch(spec):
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
    """Mean, spread and counts of the finite ``losses`` of ``flown`` flights."""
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
    """Mean and spread of one design's loss over its re-flights, how many gave one, and
    ``per_launch``: the loss of each launch in order (K,), None where the flight gave none
    (the pairs of :mod:`services.paired`)."""
    rows = [flights.get(reflight_id(design, j, tag)) for j in range(len(alphas))]
    per_launch = [
        float(f.loss)
        if f is not None and f.status == "done" and f.loss is not None and math.isfinite(f.loss)
        else None
        for f in rows
    ]
    losses = [x for x in per_launch if x is not None]
    return {
        "weights": design.weights.coefficients(),
        **_statistics(losses, len(rows)),
        "per_launch": per_launch,
    }


def evaluation(
    designs: list[Design],
    alphas: list[InitialCondition],
    flights: dict[str, Flight],
    tag: str = REFLIGHT_TAG,
    *,
    exact: bool = False,
) -> dict[str, Any]:
    """Mean and spread of each design's loss over the re-flights; the best base; the change;
    the paired comparison of the optimised design with the best base and the start
    (:func:`services.paired.study_comparison`; ``exact``: p(α) is one launch).

    The spread is the standard deviation over the flights that gave a loss. A flight that
    diverged or was refused counts against its design: the best natural base is the best
    mean among the bases that finished every re-flight (among those that finished the most,
    when none did), so that a base is not crowned on the few launches it survived.
    """
    from services.paired import study_comparison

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
        "comparison": study_comparison(
            table, best.removeprefix("base:") if best else None, exact=exact
        ),
    }


def recorded_comparison(report: dict[str, Any]) -> dict[str, Any] | None:
    """A study.json's paired comparison (``services.paired.study_comparison``), also for one
    written before the evaluation kept each launch's loss in order (``per_launch``): there,
    rebuilt from each design's ``losses``, which follow the launch order wherever the design
    finished every re-flight (a design that lost one is left without pairs, since its losses
    no longer say which launch each came from), and marked ``recorded_from: "losses"``.
    None where the study has no optimised design or no best base."""
    from services.paired import study_comparison

    if "comparison" in report:
        comparison: dict[str, Any] | None = report["comparison"]
        return comparison
    ev = report.get("evaluation")
    if not ev:
        return None

    def in_launch_order(stats: dict[str, Any]) -> list[float | None]:
        finished_all = stats["done"] == stats["flights"]  # the oldest files lack "complete"
        return list(stats["losses"]) if finished_all else [None] * stats["flights"]

    table = {label: {"per_launch": in_launch_order(s)} for label, s in ev["designs"].items()}
    rebuilt = study_comparison(table, ev["best_base"])
    return None if rebuilt is None else {**rebuilt, "recorded_from": "losses"}


def task_evaluation(report: dict[str, Any]) -> TaskEvaluation:
    """What a study tells the task's server of its evaluation (the dashboard shows it)."""
    ev = report["evaluation"]

    def paired(c: dict[str, Any] | None, reference: str) -> dict[str, Any] | None:
        if c is None:
            return None
        keys = ("pairs", "mean_difference", "relative_change", "ci95", "p_value", "verdict")
        return {"reference": reference, **{k: c[k] for k in keys}}

    comparison = ev.get("comparison")
    fields = ("weights", "mean", "spread", "done", "flights")
    return TaskEvaluation.model_validate(
        {
            "reflights": report["reflights"],
            "designs": [
                {"label": label, **{k: v[k] for k in fields}} for label, v in ev["designs"].items()
            ],
            "best_base": ev["best_base"],
            "comparison": paired(comparison, f"base:{ev['best_base']}"),
            "against_start": paired(comparison and comparison["start"], "start"),
        }
    )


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
