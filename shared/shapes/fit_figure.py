"""The figure of a fit (``samara shape fit --png``): the fitted shape over the target,
each fitted face coloured by its distance to the target's surface, in % of the diagonal.

Two projections (top, side), the target drawn as a grey outline of faces behind the fit,
so that where the fit misses the target shows as grey beside colour.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from shared.shapes.mesh import TriangleMesh

COLOUR_SCALE = 2.0
"""Top of the colour bar, % of the target's diagonal (the protocol's worst allowed fit)."""

TARGET_COLOUR = (0.55, 0.55, 0.55, 0.35)
"""RGBA of the target's faces."""


def face_distances(fitted: TriangleMesh, target: TriangleMesh) -> np.ndarray:
    """(m,) distance from each fitted face's centre to the target's surface."""
    import trimesh

    goal = trimesh.Trimesh(target.vertices, target.faces, process=False)
    _, distance, _ = trimesh.proximity.closest_point(goal, fitted.face_centers())
    return np.asarray(distance)


def render_fit_png(
    fitted: TriangleMesh, target: TriangleMesh, path: str | Path, title: str | None = None
) -> Path:
    """Draw the fit over the target into the PNG ``path``; returns the path."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    path = Path(path)
    diagonal = float(np.linalg.norm(np.ptp(target.vertices, axis=0)))
    percent = 100.0 * face_distances(fitted, target) / diagonal
    cmap = plt.get_cmap("viridis")
    norm = matplotlib.colors.Normalize(0.0, COLOUR_SCALE)
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.0), dpi=110)
    try:
        for ax, (label, i, j, depth) in zip(
            axes, (("top (x, y)", 0, 1, 2), ("side (x, z)", 0, 2, 1)), strict=True
        ):
            tv, tf = target.vertices, target.faces
            ax.add_collection(
                PolyCollection(tv[tf][:, :, [i, j]], facecolors=TARGET_COLOUR, edgecolors="none")
            )
            order = np.argsort(fitted.vertices[fitted.faces, depth].mean(axis=1))
            fv, ff = fitted.vertices, fitted.faces[order]
            ax.add_collection(
                PolyCollection(
                    fv[ff][:, :, [i, j]], facecolors=cmap(norm(percent[order])), edgecolors="none"
                )
            )
            ax.autoscale_view()
            ax.set_aspect("equal")
            ax.set_title(label, fontsize=10)
            ax.set_xlabel("xyz"[i])
            ax.set_ylabel("xyz"[j])
        bar = fig.colorbar(plt.cm.ScalarMappable(norm=norm, cmap=cmap), ax=axes, shrink=0.8)
        bar.set_label("distance to the target, % of its diagonal")
        fig.suptitle(
            title
            or f"fit over target (grey): mean {percent.mean():.2f} %, max {percent.max():.2f} %"
        )
        fig.savefig(path)
    finally:
        plt.close(fig)
    return path
