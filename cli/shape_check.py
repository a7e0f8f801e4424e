"""``samara shape check`` (the quality report) and ``samara shape outline`` (the cut SVG)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
import typer

from cli.apps import shape_app
from cli.output import command_errors, emit
from shared.errors import InvalidInput


@shape_app.command("check")
def check(
    mesh_path: Path = typer.Argument(..., help="mesh file: .ply .obj .stl .glb .off"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Print a mesh's quality report: self-intersections, edges, area, box, smoothness."""
    from shared.shapes.mesh_io import load_mesh
    from shared.shapes.quality import quality_report

    with command_errors():
        mesh = load_mesh(mesh_path)
        started = time.perf_counter()
        report = quality_report(mesh)
        payload = {"file": str(mesh_path), **report.to_dict()}
        payload["seconds"] = time.perf_counter() - started
    emit(payload, as_json, human=_human_report(payload))


@shape_app.command("outline")
def outline(
    mesh_path: Path = typer.Argument(..., help="mesh file of the shape"),
    out: Path = typer.Option(..., "--out", help="SVG file to write"),
    nut: str | None = typer.Option(
        None, "--nut", help="nut position x,y,z in template units (default: the origin)"
    ),
    scale: float | None = typer.Option(
        None,
        "--scale",
        help="metres per template unit (default: cells_per_unit × dx of the simulation)",
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Write the shape's cut outline at 1:1 scale in mm, with a scale bar and the nut mark."""
    from shared.shapes.mesh_io import load_mesh
    from shared.shapes.outline import write_outline_svg

    with command_errors():
        nut_point = _parse_point(nut) if nut is not None else None
        mesh = load_mesh(mesh_path)
        size = write_outline_svg(mesh, nut_point, out, metres_per_unit=scale, title=mesh_path.name)
        payload = {"file": str(mesh_path), "out": str(out), **size}
    emit(payload, as_json)


def _parse_point(text: str) -> np.ndarray:
    parts = text.split(",")
    try:
        point = np.array([float(p) for p in parts], dtype=np.float64)
    except ValueError:
        raise InvalidInput(f"--nut must be three numbers x,y,z, got {text!r}") from None
    if point.shape != (3,) or not np.isfinite(point).all():
        raise InvalidInput(f"--nut must be three finite numbers x,y,z, got {text!r}")
    return point


def _human_report(p: dict[str, Any]) -> str:
    lines = [
        f"file: {p['file']}",
        f"valid: {p['valid']}",
        f"vertices: {p['vertices']} ({p['welded_vertices']} distinct), faces: {p['faces']}",
        f"self-intersecting pairs: {p['self_intersections']}",
        f"degenerate faces: {p['degenerate_faces']}",
        f"edge length: min {p['edge_min']:.4g}, mean {p['edge_mean']:.4g}, max {p['edge_max']:.4g}",
        f"area: {p['area']:.4g}",
        f"bounding box: {_fmt(p['bbox_min'])} .. {_fmt(p['bbox_max'])}",
        f"dihedral angle (deg): mean {p['dihedral_mean']:.3g}, p95 {p['dihedral_p95']:.3g}, "
        f"max {p['dihedral_max']:.3g}",
        f"rim edges: {p['boundary_edges']}, non-manifold edges: {p['nonmanifold_edges']}, "
        f"inconsistently oriented edges: {p['inconsistent_edges']}",
        f"components: {p['components']}, Euler characteristic: {p['euler_characteristic']}",
    ]
    return "\n".join(lines)


def _fmt(values: list[float]) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in values) + ")"
