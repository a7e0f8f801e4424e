"""``samara bench flight``: parses, runs :mod:`services.bench.flight`, prints."""

from __future__ import annotations

from pathlib import Path

import typer

from cli.apps import bench_app
from cli.output import command_errors, emit, settings


@bench_app.command("flight")
def bench_flight_command(
    task_file: Path = typer.Option(..., "--task", help="the task file whose flight is timed"),
    design: str = typer.Option("start", "--design", help="start, or one of the task's bases"),
    launch: int = typer.Option(
        0, "--launch", help="which of the evaluation's fresh α (0: the first)"
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """One flight of a task at its settings (Exp*, simulation, loss): wall and CPU seconds
    and the machine's load, for sizing a study's budget (SAMARA_CPU_THREADS sets threads)."""
    with command_errors():
        from services.bench.flight import bench_flight
        from shared.tasks.files import load_task_file

        config = settings()
        report = bench_flight(
            load_task_file(task_file),
            design,
            launch,
            list(config.library_dirs),
            config.cpu_threads,
            config.kernels,
        )
        load = ", ".join(f"{x:.1f}" for x in report["load_average_before"])
        human = (
            f"{report['task']}, {design} under fresh α {report['launch']}: {report['status']}, "
            f"{report['wall_seconds']:.1f} s wall, {report['cpu_seconds']:.1f} s CPU on "
            f"{report['threads'] or 'all'} thread(s); load average before {load} "
            f"on {report['cores']} cores"
        )
        emit(report, as_json, human=human)
