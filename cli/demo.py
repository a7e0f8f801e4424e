"""``samara demo``: blend seeds, write the mesh and a render, print the quality report."""

from __future__ import annotations

from pathlib import Path

import typer

from cli.apps import app
from cli.output import command_errors, emit, settings

NATURAL_DEMO = ("natural5000", {"seed00": 0.5, "seed40": 0.5})
"""The blend shown where the natural library is found (paper Fig. 4's kind of mix)."""


@app.command("demo")
def demo(
    out: Path = typer.Option(Path("out/demo"), "--out", help="folder for the files"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Blend natural seeds (built-in ones without ../shared/seeds) and report on the shape."""
    with command_errors():
        import time

        from shared.errors import LibraryError
        from shared.schemas import ShapeWeights, WeightMode
        from shared.shapes.library import load_library
        from shared.shapes.mesh_io import save_mesh
        from shared.shapes.quality import quality_report
        from shared.shapes.render import render_png
        from shared.shapes.seed import shoot_seed

        try:
            lib = load_library(NATURAL_DEMO[0], settings().library_dirs)
            blend = NATURAL_DEMO[1]
        except LibraryError:
            lib = load_library("builtin")
            blend = {key: 0.5 for key in lib.keys[:2]}
        weights = ShapeWeights(weights=blend, mode=WeightMode.barycentric)
        start = time.perf_counter()
        shape = shoot_seed(lib, weights)
        seconds = time.perf_counter() - start
        out.mkdir(parents=True, exist_ok=True)
        mesh_path, png_path = out / "shape.ply", out / "shape.png"
        save_mesh(shape.mesh, mesh_path)
        render_png(shape.mesh, png_path, nut=shape.nut, title=f"{lib.name}: {blend}")
        report = quality_report(shape.mesh).to_dict()
        payload = {
            "library": lib.name,
            "weights": weights.coefficients(),
            "seconds": seconds,
            "mesh": str(mesh_path),
            "png": str(png_path),
            "nut": shape.nut.tolist(),
            "quality": report,
        }
        lines = [f"blend of {lib.name}: {weights.coefficients()} (Exp* {seconds:.2f} s)"]
        lines += [f"  {k}: {v}" for k, v in report.items()]
        lines += [f"mesh:   {mesh_path}", f"render: {png_path}"]
        emit(payload, as_json, human="\n".join(lines))
