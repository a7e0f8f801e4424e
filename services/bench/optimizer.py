"""The optimiser benchmark (``samara bench optimizer``).

It drives every optimiser of :mod:`shared.optim` on the synthetic objective of
:mod:`shared.optim.synthetic` (8 weights, a smooth trend plus an α-dependent high-frequency
term) at equal budgets of evaluations, several seeds each, and reports the expected loss of
each run's final weights.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shared.errors import InvalidInput
from shared.optim.registry import VARIANTS

BENCH_BUDGET = 600
"""Evaluations per run: the paper's 100 iterations of 5 probes and a centre."""
BENCH_SEEDS = 10
"""Runs per optimiser."""
BENCH_FRESH_ALPHAS = 64
"""α draws that estimate the expected loss of a run's final weights."""
BENCH_BATCH = 6
"""Evaluations per iteration for every optimiser (probes + centre of ZeroGrads)."""


@dataclass
class RunTrace:
    """One benchmark run: the expected loss of the recommendation after each iteration."""

    evaluations: list[int] = field(default_factory=list)
    expected: list[float] = field(default_factory=list)
    final_estimate: float = float("nan")
    seconds: float = 0.0


def _bench_spec(kind: str, options: dict[str, Any], seed: int, iterations: int) -> Any:
    from shared.schemas import TaskSpec

    return TaskSpec(
        name="bench",
        kind="descent",
        bases=[f"w{i}" for i in range(8)],
        mode="arbitrary",
        optimizer={
            "kind": kind,
            "seed": seed,
            "iterations": iterations,
            "probes": BENCH_BATCH - 1,
            **options,
        },
    )


def _run(kind: str, options: dict[str, Any], seed: int, iterations: int) -> RunTrace:
    """Ask → evaluate the synthetic objective → tell, to the end of the budget."""
    from shared.optim import Evaluation, make_optimizer
    from shared.optim.synthetic import SyntheticObjective
    from shared.tasks import alpha_for, sample_alpha

    spec = _bench_spec(kind, options, seed, iterations)
    alpha = alpha_for(spec)
    objective = SyntheticObjective(alpha)
    opt = make_optimizer(spec)
    trace = RunTrace()
    started = time.perf_counter()
    while not opt.finished:
        batch = opt.ask()
        told = [
            Evaluation(s, "done", objective.loss(opt.space.vector(s.weights.weights), s.alpha))
            for s in batch
        ]
        opt.tell(told)
        weights, _ = opt.best()
        trace.evaluations.append(opt.evaluations_told)
        trace.expected.append(objective.trend(opt.space.vector(weights.weights)))
    trace.seconds = time.perf_counter() - started
    fresh = np.random.Generator(np.random.PCG64([seed, 64]))
    alphas = [sample_alpha(alpha, fresh) for _ in range(BENCH_FRESH_ALPHAS)]
    final, _ = opt.best()
    trace.final_estimate = objective.estimate(opt.space.vector(final.weights), alphas)
    return trace


def _quartiles(values: list[float]) -> dict[str, Any]:
    q1, median, q3 = np.percentile(values, [25, 50, 75])
    return {"median": float(median), "iqr": [float(q1), float(q3)]}


def _evaluations_to_reach(trace: RunTrace, target: float) -> int | None:
    for evaluations, expected in zip(trace.evaluations, trace.expected, strict=True):
        if expected <= target:
            return evaluations
    return None


def _median_reach(traces: list[RunTrace], target: float, budget: int) -> dict[str, Any]:
    """Median evaluations to reach ``target`` (a run that never does counts as > budget)."""
    reach = [_evaluations_to_reach(t, target) for t in traces]
    counted = sorted(r if r is not None else budget + 1 for r in reach)
    median = float(np.median(counted))
    return {
        "median_evaluations": None if median > budget else median,
        "runs_reaching": sum(r is not None for r in reach),
    }


def optimizer_benchmark(
    budget: int, seeds: int, names: list[str], note: Callable[[str], None] | None = None
) -> dict[str, Any]:
    """The benchmark's JSON payload (see the module docstring); ``note`` hears progress."""
    if budget < BENCH_BATCH:
        raise InvalidInput(f"--budget must be at least {BENCH_BATCH} (one iteration)")
    if seeds < 1:
        raise InvalidInput("--seeds must be positive")
    unknown = sorted(set(names) - set(VARIANTS))
    if unknown:
        raise InvalidInput(
            f"unknown optimiser(s): {', '.join(unknown)}; known: {', '.join(VARIANTS)}"
        )
    iterations = budget // BENCH_BATCH
    traces: dict[str, list[RunTrace]] = {}
    for name in names:
        kind, options = VARIANTS[name]
        if note is not None:
            note(f"bench optimizer: {name} × {seeds} seeds")
        traces[name] = [_run(kind, options, seed, iterations) for seed in range(seeds)]
    report: dict[str, Any] = {
        "budget": iterations * BENCH_BATCH,
        "seeds": seeds,
        "batch": BENCH_BATCH,
        "fresh_alphas": BENCH_FRESH_ALPHAS,
        "optimizers": {},
        "load_average": list(os.getloadavg()),
    }
    for name, runs in traces.items():
        entry = _quartiles([r.final_estimate for r in runs])
        exact = _quartiles([r.expected[-1] for r in runs])
        entry["exact"] = exact
        entry["seconds_per_run"] = float(np.median([r.seconds for r in runs]))
        report["optimizers"][name] = entry
    if "zerograds" in traces and "zerograds_replay" in traces:
        target = float(np.median([r.expected[-1] for r in traces["zerograds"]]))
        plain = _median_reach(traces["zerograds"], target, report["budget"])
        replay = _median_reach(traces["zerograds_replay"], target, report["budget"])
        fraction = (
            None
            if replay["median_evaluations"] is None
            else replay["median_evaluations"] / report["budget"]
        )
        report["replay_vs_plain"] = {
            "target": target,
            "zerograds": plain,
            "zerograds_replay": replay,
            "replay_fraction_of_budget": fraction,
        }
    return report
