"""Optimisers side by side on a real design task (``samara study optimizers``).

Each optimiser variant (:data:`shared.optim.registry.VARIANTS`) runs the same task, at the
same budget of iterations × samples, from several seeds; every run's recommendation (the
task's best design) and the start are then flown again under one shared set of fresh
launches α, drawn as the paper study draws its re-flights (:func:`services.paper.evaluation.reflight_alphas`).
A variant is judged by the re-evaluated mean losses of its runs (median and spread over the
seeds), never by the lucky sample that made a run's best loss.

Each run has its own folder and store (``VARIANT-seedS``); the re-flights share one
(``evaluation``). Started again after a kill, the comparison continues every run from its
store and flies only the re-flights that have no result yet.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from services.paper.evaluation import (
    Design,
    design_losses,
    reflight_alphas,
    reflight_specs,
    start_weights,
)
from services.paper.runner import EmbeddedStudy, SpecRunner, study_lock
from shared.errors import InvalidInput
from shared.optim.registry import variant
from shared.schemas import TaskSpec

EVALUATION_FOLDER = "evaluation"
"""Sub-folder of the re-flights' store."""


def variant_task(spec: TaskSpec, name: str, seed: int) -> TaskSpec:
    """``spec`` with its optimiser replaced by variant ``name`` seeded with ``seed``.

    The budget (iterations, probes, α draws) is the spec's; the task file's own options
    carry over to the variant of the same kind (the paper's σ schedule to ZeroGrads), and
    the variant's options come on top.
    """
    kind, extra = variant(name)
    data = spec.model_dump(mode="json")
    common = {k: data["optimizer"][k] for k in ("iterations", "probes", "alpha_draws")}
    options = dict(data["optimizer"].get("options") or {}) if kind == spec.optimizer.kind else {}
    data["optimizer"] = {"kind": kind, "seed": seed, **common, "options": {**options, **extra}}
    data["name"] = f"{spec.name}-{name}-seed{seed}"
    return TaskSpec.model_validate(data)


def _summary(means: list[float | None]) -> dict[str, Any]:
    done = [m for m in means if m is not None]
    return {
        "median": float(np.median(done)) if done else None,
        "best": float(min(done)) if done else None,
        "worst": float(max(done)) if done else None,
        "spread": float(np.std(done)) if done else None,
        "runs_evaluated": len(done),
    }


def run_comparison(
    spec: TaskSpec,
    variants: Sequence[str],
    seeds: Sequence[int],
    out: Path,
    settings: Any,
    runner_for: Callable[[Any], SpecRunner],
    *,
    reflights: int = 12,
    progress: Callable[[str], None] = lambda _: None,
) -> dict[str, Any]:
    """Every (variant, seed) run of ``spec``, then the shared re-evaluation; the report."""
    if not variants:
        raise InvalidInput("name at least one optimiser to compare")
    if not seeds:
        raise InvalidInput("give at least one seed")
    for name in variants:
        variant(name)  # an unknown name is refused before anything runs
    alphas = reflight_alphas(spec, reflights)
    runs: list[dict[str, Any]] = []
    designs = [Design("start", start_weights(spec))]
    for name in variants:
        for seed in seeds:
            task = variant_task(spec, name, seed)
            folder = out / f"{name}-seed{seed}"
            progress(f"{name}, seed {seed}: {task.optimizer.iterations} iterations")
            started = time.perf_counter()
            with study_lock(folder):
                study = EmbeddedStudy(settings, folder, runner_for)
                try:
                    outcome = study.run_task(task)
                finally:
                    study.close()
            label = f"{name}/seed{seed}"
            run: dict[str, Any] = {
                "optimizer": name,
                "seed": seed,
                "status": outcome.status,
                "error": outcome.error,
                "samples": sum(outcome.samples.values()),
                "sample_statuses": outcome.samples,
                "optimiser_best_loss": outcome.best_loss,
                "seconds": time.perf_counter() - started,
                "label": label,
            }
            if outcome.best_weights is not None:
                designs.append(Design(label, outcome.best_weights))
            runs.append(run)
    progress(f"evaluation: {len(designs)} designs × {len(alphas)} fresh α")
    folder = out / EVALUATION_FOLDER
    with study_lock(folder):
        study = EmbeddedStudy(settings, folder, runner_for)
        try:
            flights = study.fly(reflight_specs(spec, designs, alphas))
        finally:
            study.close()
    table = {d.label: design_losses(d, alphas, flights) for d in designs}
    for run in runs:
        run["evaluation"] = table.get(run["label"])
    summary = {}
    for name in variants:
        mine = [r for r in runs if r["optimizer"] == name]
        means = [r["evaluation"]["mean"] if r["evaluation"] else None for r in mine]
        summary[name] = {
            **_summary(means),
            "runs": len(mine),
            "runs_complete": sum(
                bool(r["evaluation"] and r["evaluation"]["complete"]) for r in mine
            ),
            "seconds": sum(r["seconds"] for r in mine),
        }
    return {
        "task": spec.name,
        "kind": spec.kind,
        "library": spec.library,
        "bases": list(spec.bases),
        "mode": spec.mode.value,
        "iterations": spec.optimizer.iterations,
        "samples_per_iteration": spec.optimizer.probes + 1,
        "seeds": list(seeds),
        "reflights": len(alphas),
        "start": table["start"],
        "optimizers": summary,
        "runs": runs,
    }


def comparison_table(report: dict[str, Any]) -> str:
    """The comparison as plain text: lower loss is better."""
    lines = [
        f"{report['task']}: {report['iterations']} iterations × "
        f"{report['samples_per_iteration']} samples per run, seeds {report['seeds']}, each "
        f"run's design flown under the same {report['reflights']} fresh α (lower is better)",
        f"{'optimiser':18s} {'median':>10s} {'best':>10s} {'worst':>10s} {'complete':>9s}",
    ]

    def fmt(x: float | None) -> str:
        return "–" if x is None else f"{x:.4g}"

    start = report["start"]
    lines.append(f"{'start':18s} {fmt(start['mean']):>10s} {'':>10s} {'':>10s} {'':>9s}")
    for name, row in report["optimizers"].items():
        lines.append(
            f"{name:18s} {fmt(row['median']):>10s} {fmt(row['best']):>10s} "
            f"{fmt(row['worst']):>10s} {row['runs_complete']:>5d}/{row['runs']}"
        )
    return "\n".join(lines)
