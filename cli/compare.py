"""``samara study optimizers``: optimisers side by side on one task, judged by re-flights."""

from __future__ import annotations

import json
import time
from pathlib import Path

import typer

from cli.apps import study_app
from cli.output import command_errors, emit, settings
from shared.errors import InvalidInput
from shared.optim.registry import VARIANTS


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InvalidInput(f"--seeds must be comma-separated integers, not {text!r}") from None
    if not seeds or any(s < 0 for s in seeds) or len(set(seeds)) != len(seeds):
        raise InvalidInput(f"--seeds must be distinct non-negative integers, not {text!r}")
    return seeds


@study_app.command("optimizers")
def study_optimizers(
    task_file: Path = typer.Option(..., "--task", help="the design task (a task file)"),
    optimizers: str = typer.Option(",".join(VARIANTS), "--optimizers", help="comma-separated"),
    seeds: str = typer.Option("0,1,2", "--seeds", help="optimiser seeds, comma-separated"),
    budget: int | None = typer.Option(
        None, "--budget", help="iterations per run [default: the task file's]"
    ),
    reflights: int = typer.Option(12, "--reflights", help="fresh α per design"),
    out: Path = typer.Option(Path("out/optimizers"), "--out", help="the comparison's folder"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Run a task with each optimiser from each seed, then re-fly every run's design under
    the same fresh α: the median and spread of those means, per optimiser."""
    with command_errors():
        from cli.paper import runner_for
        from services.comparison import comparison_table, run_comparison
        from services.paper.evaluation import check_evaluation
        from services.paper.experiments import with_budget
        from shared.tasks.files import load_task_file

        started = time.perf_counter()
        check_evaluation(reflights, None)
        spec = load_task_file(task_file)
        if budget is not None:
            spec = with_budget(spec, budget)
        names = [x.strip() for x in optimizers.split(",") if x.strip()]
        cfg = settings()
        report = run_comparison(
            spec,
            names,
            _seeds(seeds),
            out,
            cfg,
            runner_for(cfg),
            reflights=reflights,
            progress=lambda text: typer.echo(text, err=True),
        )
        report["wall_seconds"] = time.perf_counter() - started
        report["out"] = str(out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "comparison.json").write_text(json.dumps(report, indent=2))
        (out / "comparison.txt").write_text(comparison_table(report) + "\n")
        emit(report, as_json, comparison_table(report))
