"""``samara bench quality``: parses, runs :mod:`services.bench.quality`, prints."""

from __future__ import annotations

import typer

from cli.apps import bench_app
from cli.output import command_errors, emit, settings


@bench_app.command("quality")
def bench_quality(
    repeats: int = typer.Option(5, "--repeats", min=1, help="timed runs per case"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Time count_self_intersections on meshes of 3k to 89k faces."""
    with command_errors():
        from services.bench.quality import quality_benchmark

        payload = quality_benchmark(settings().library_dirs, repeats)
        human = "\n".join(
            f"{r['case']:<22} {r['faces']:>6} faces: median {r['median_seconds']:.3f} s, "
            f"{r['self_intersections']} self-intersections"
            for r in payload["cases"]
        )
    emit(payload, as_json, human=human)
