"""A finished study validated again from its report alone: the start, the best base and the
optimised design of a ``study.json`` flown at another fidelity under the first K of its own
fresh α, as ``samara study paper --validate K --validate-at F`` would have flown them, for a
study whose store is gone.

Everything the flights need is in the report and the task it names: the designs' weights
(``evaluation.designs``), the best base, and the α, which :func:`reflight_alphas` draws again
from the task's p(α) and seed. The task is rebuilt from its file in the report's column and
weight mode; :func:`check_report` refuses one that is not the report's (another name, other
bases, another seed of the re-flights), since its α or designs would not be the study's.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from services.paper.evaluation import (
    REFLIGHT_STREAM,
    reflight_alphas,
    study_designs,
)
from services.paper.runner import StudyBackend, validate
from shared.errors import InvalidInput
from shared.schemas import ShapeWeights, TaskSpec


def check_report(report: dict[str, Any], spec: TaskSpec, validation: int) -> None:
    """InvalidInput unless ``report`` is a finished study of ``spec`` with an optimised design
    and at least ``validation`` fresh α."""
    designs = (report.get("evaluation") or {}).get("designs") or {}
    if "optimised" not in designs or report.get("best_base") is None:
        raise InvalidInput(
            f"the study {report.get('task')!r} has no optimised design and best base to validate"
        )
    for name, got, wanted in (
        ("task", report.get("task"), spec.name),
        ("bases", report.get("bases"), list(spec.bases)),
        ("re-flights' seed", report.get("reflight_seed"), [spec.optimizer.seed, REFLIGHT_STREAM]),
    ):
        if got != wanted:
            raise InvalidInput(
                f"the study's {name} is {got!r} and the task file's {wanted!r}: give the task "
                "file the study ran (--task)"
            )
    if not 1 <= validation <= int(report["reflights"]):
        raise InvalidInput(
            f"--validate takes 1 to {report['reflights']} of the study's α, not {validation}"
        )


def optimised_weights(report: dict[str, Any], spec: TaskSpec) -> ShapeWeights:
    """The optimised design's weights as the study flew them (the report keeps the
    coefficients; the mode and the cap are the task's, as its weight space gives them)."""
    weights = report["evaluation"]["designs"]["optimised"]["weights"]
    return ShapeWeights(weights=weights, mode=spec.mode, sum_max=spec.weight_sum_max)


def revalidate(
    report: dict[str, Any],
    spec: TaskSpec,
    backend: StudyBackend,
    *,
    validation: int,
    fidelity: str | None = None,
    progress: Callable[[str], None] = lambda _: None,
) -> dict[str, Any]:
    """The report with its ``validation`` at ``fidelity`` (:func:`validate`'s) over the first
    ``validation`` of its α, flown by ``backend``; checked first (:func:`check_report`)."""
    check_report(report, spec, validation)
    designs = study_designs(spec, optimised_weights(report, spec))
    alphas = reflight_alphas(spec, int(report["reflights"]))[:validation]
    ev = {"best_base": report["best_base"]}
    checked = validate(spec, backend, designs, alphas, ev, progress, fidelity)
    return {**report, "validation": checked}
