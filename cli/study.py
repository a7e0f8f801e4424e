"""``samara study spaces``: parses, runs :mod:`services.study`, prints."""

from __future__ import annotations

from typing import Any

import typer

from cli.apps import study_app
from cli.output import command_errors, emit, note, settings
from services.study import QUICK_SIMULATION, STUDY_SEED, StudyPlan, spaces_study
from shared.errors import InvalidInput
from shared.schemas import SimulationSpec


def _human(report: dict[str, Any]) -> str:
    lines = [f"task {report['task']}, {report['n']} samples per space (lower is better)"]
    for space, s in report["spaces"].items():
        lines.append(
            f"  {space:12s} mean {s['mean']}  min {s['min']}  "
            f"({s['done']} done, {s['diverged']} diverged, {s['failed']} failed)"
        )
    return "\n".join(lines)


@study_app.command("spaces")
def study_spaces(
    task: str = typer.Option("spin", help="task kind whose loss scores the samples"),
    n: int = typer.Option(10, "--n", help="random samples per design space"),
    seed: int = typer.Option(STUDY_SEED, help="seed of the samplers and of α"),
    library: str = typer.Option("builtin", help="seed library of the shape space"),
    bases: str = typer.Option("", help="comma-separated bases (default: the first 8 seeds)"),
    quick: bool = typer.Option(False, "--quick", help="coarse, short flights (minutes)"),
    grid: int | None = typer.Option(None, help="override the lattice edge"),
    steps: int | None = typer.Option(None, help="override the flight length in steps"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Mean and minimum loss of random samples of three design spaces (paper Table 1)."""
    with command_errors():
        from shared.shapes.library import load_library
        from shared.tasks import get_task

        config = settings()
        keys = load_library(library, config.library_dirs).keys
        chosen = [b.strip() for b in bases.split(",") if b.strip()] or keys[:8]
        unknown = sorted(set(chosen) - set(keys))
        if unknown:
            raise InvalidInput(f"library {library!r} has no seed(s): {', '.join(unknown)}")
        sim = get_task(task).default_simulation.model_dump()
        if quick:
            sim.update(QUICK_SIMULATION)
        sim.update({k: v for k, v in {"grid": grid, "steps": steps}.items() if v is not None})
        plan = StudyPlan(task, n, seed, library, chosen, SimulationSpec.model_validate(sim))
        report = spaces_study(plan, config, note)
        emit(report, as_json, _human(report))
