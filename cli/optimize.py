"""``samara bench optimizer``: parses, runs :mod:`services.bench.optimizer`, prints."""

from __future__ import annotations

from typing import Any

import typer

from cli.apps import bench_app
from cli.output import command_errors, emit, note
from services.bench.optimizer import BENCH_BUDGET, BENCH_SEEDS, optimizer_benchmark
from shared.optim.registry import VARIANTS


def _human(report: dict[str, Any]) -> str:
    lines = [f"budget {report['budget']} evaluations, {report['seeds']} seeds (lower is better)"]
    for name, entry in report["optimizers"].items():
        q1, q3 = entry["iqr"]
        lines.append(
            f"  {name:18s} median {entry['median']:.4f}  IQR [{q1:.4f}, {q3:.4f}]"
            f"  (exact {entry['exact']['median']:.4f}, {entry['seconds_per_run']:.2f} s/run)"
        )
    if "replay_vs_plain" in report:
        r = report["replay_vs_plain"]
        lines.append(
            f"  replay reaches plain's final {r['target']:.4f} after "
            f"{r['zerograds_replay']['median_evaluations']} evaluations "
            f"(fraction {r['replay_fraction_of_budget']})"
        )
    return "\n".join(lines)


@bench_app.command("optimizer")
def bench_optimizer(
    budget: int = typer.Option(BENCH_BUDGET, help="evaluations per run"),
    seeds: int = typer.Option(BENCH_SEEDS, help="runs per optimiser"),
    optimizers: str = typer.Option(",".join(VARIANTS), help="comma-separated names"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Optimisers at equal budgets on a synthetic stochastic objective."""
    with command_errors():
        names = [n.strip() for n in optimizers.split(",") if n.strip()]
        report = optimizer_benchmark(budget, seeds, names, note)
        emit(report, as_json, _human(report))
