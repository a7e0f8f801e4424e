"""The self-intersection benchmark (``samara bench quality``): median seconds of the exact
count of :func:`shared.shapes.quality.count_self_intersections`.

Cases: a procedural target, the natural templates and the release's shot seed70 where the
natural data lie beside the checkout, and seed70 split once by edge midpoints (4× the
faces, ≈ 89k) for the top of the size range.
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path
from typing import Any

import numpy as np

from shared.shapes.mesh import TriangleMesh


def quality_benchmark(library_dirs: list[Path], repeats: int) -> dict[str, Any]:
    """The benchmark's JSON payload: one entry per case, with the machine's load."""
    from shared.shapes.quality import count_self_intersections

    results = []
    for name, mesh in _cases(library_dirs):
        seconds = []
        for _ in range(repeats):
            started = time.perf_counter()
            count = count_self_intersections(mesh)
            seconds.append(time.perf_counter() - started)
        results.append(
            {
                "case": name,
                "faces": mesh.n_faces,
                "vertices": mesh.n_vertices,
                "self_intersections": count,
                "median_seconds": statistics.median(seconds),
                "min_seconds": min(seconds),
                "repeats": repeats,
            }
        )
    return {"cases": results, "load_average": list(os.getloadavg()), "cpus": os.cpu_count()}


def _cases(library_dirs: list[Path]) -> list[tuple[str, TriangleMesh]]:
    from shared.shapes.mesh_io import load_mesh
    from shared.shapes.procedural import single_wing

    cases: list[tuple[str, TriangleMesh]] = [("procedural single_wing", single_wing())]
    for name, relative in (
        ("natural5000 template", "natural5000/template.ply"),
        ("natural19768 template", "natural19768/template.ply"),
        ("seed70 shot", "reference/seed70_shot.ply"),
    ):
        found = [Path(d) / relative for d in library_dirs if (Path(d) / relative).is_file()]
        if found:
            cases.append((name, load_mesh(found[0])))
    if cases[-1][0] == "seed70 shot":
        cases.append(("seed70 shot, split 4x", _split_midpoints(cases[-1][1])))
    return cases


def _split_midpoints(mesh: TriangleMesh) -> TriangleMesh:
    """Each triangle into four at its edge midpoints (the surface is unchanged)."""
    from shared.shapes.intersections import weld

    vertices, faces = weld(mesh.vertices, mesh.faces)
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 3, 2), axis=2)
    unique, inverse = np.unique(edges.reshape(-1, 2), axis=0, return_inverse=True)
    mid = len(vertices) + inverse.reshape(-1, 3)  # midpoint ids of edges 01, 12, 20
    points = np.vstack([vertices, vertices[unique].mean(axis=1)])
    a, b, c = faces.T
    ab, bc, ca = mid.T
    split = np.concatenate(
        [np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))]
    )
    return TriangleMesh(points, split)
