"""Helpers of the optimiser tests: a task spec and a cheap noisy objective to drive them."""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.optim import Evaluation, Sample
from shared.optim.synthetic import SyntheticObjective
from shared.schemas import TaskSpec
from shared.tasks import alpha_for

BASES = [f"seed{i}0" for i in range(8)]


def task_spec(
    kind: str = "zerograds",
    mode: str = "arbitrary",
    initial_weights: dict[str, float] | None = None,
    **options: Any,
) -> TaskSpec:
    """A descent task over eight bases with the given optimiser settings."""
    return TaskSpec(
        kind="descent",
        bases=BASES,
        mode=mode,
        initial_weights=initial_weights,
        optimizer={"kind": kind, **options},
    )


def quick(kind: str, surrogate_steps: int) -> dict[str, Any]:
    """Options that make a test's optimiser cheap: fewer surrogate steps, for ZeroGrads."""
    return {"surrogate_steps": surrogate_steps} if kind == "zerograds" else {}


def evaluate(
    spec: TaskSpec, batch: list[Sample], diverge: frozenset[str] | set[str] = frozenset()
) -> list[Evaluation]:
    """Score a batch with the synthetic objective; keys in ``diverge`` diverge."""
    objective = SyntheticObjective(alpha_for(spec))
    out = []
    for sample in batch:
        x = np.array([sample.weights.weights[b] for b in spec.bases])
        if sample.key in diverge:
            out.append(Evaluation(sample, "diverged"))
        else:
            out.append(Evaluation(sample, "done", objective.loss(x, sample.alpha)))
    return out
