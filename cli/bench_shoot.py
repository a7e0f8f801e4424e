"""``samara bench shoot``: parses, runs :mod:`services.bench.shoot`, prints."""

from __future__ import annotations

import typer

from cli.apps import bench_app
from cli.output import command_errors, emit, settings


@bench_app.command("shoot")
def bench_shoot(
    repeats: int = typer.Option(5, "--repeats", min=1, help="timed runs per 5000-vertex case"),
    backend: str = typer.Option("auto", "--backend", help="auto, native, keops, torch"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Exp* of natural5000 and natural19768 seed70 (the built-in library without them)."""
    with command_errors():
        from services.bench.shoot import shoot_cases_benchmark

        report = shoot_cases_benchmark(settings().library_dirs, repeats, backend)
        human = "\n".join(
            f"{c['library']:<14} {c['vertices']:>6} vertices: median {c['median_seconds']:.3f} s "
            f"({c['repeats']} runs), float64 deviation {c['max_abs_deviation_float64']:.2e}"
            for c in report["cases"]
        )
        emit(report, as_json, human=f"backend {report['backend']}\n{human}")
