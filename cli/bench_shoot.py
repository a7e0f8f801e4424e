"""``samara bench shoot``: median Exp* seconds on the natural templates (or the built-in)."""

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
        from shared.errors import LibraryError
        from shared.shapes.benchmark import ShootCase, shoot_benchmark
        from shared.shapes.library import load_library

        dirs = settings().library_dirs
        cases = []
        for name, runs in (("natural5000", repeats), ("natural19768", max(1, repeats // 2 + 1))):
            try:
                lib = load_library(name, dirs)
            except LibraryError:
                continue
            seed = "seed70" if "seed70" in lib.momenta else lib.keys[0]
            cases.append(ShootCase(lib, seed, runs))
        if not cases:
            lib = load_library("builtin")
            cases.append(ShootCase(lib, lib.keys[0], repeats))
        report = shoot_benchmark(cases, backend)
        human = "\n".join(
            f"{c['library']:<14} {c['vertices']:>6} vertices: median {c['median_seconds']:.3f} s "
            f"({c['repeats']} runs), float64 deviation {c['max_abs_deviation_float64']:.2e}"
            for c in report["cases"]
        )
        emit(report, as_json, human=f"backend {report['backend']}\n{human}")
