"""What a scan must be for Log* to fit it: checked once, where a target enters a fit.

Every shape of the space is the template disk deformed: one piece, one rim, no hole, a size
of the library's order. :func:`check_fit_target` refuses (:class:`InvalidMesh`, exit 2 in
the CLI) a target Log* cannot be fitted to at all, and names, as warnings, what it can be
fitted to only approximately:

- refused: no area (every face degenerate), non-manifold edges (three faces or more on
  one edge), a size far from the template's (:data:`SCALE_REFUSED`);
- warned: holes or no rim (not a disk), several components, some degenerate faces, a size
  unlike any of the library's shapes (:data:`SCALE_WARNED`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from shared.errors import InvalidMesh
from shared.shapes.intersections import degenerate_faces, weld
from shared.shapes.mesh import TriangleMesh

SCALE_REFUSED = (0.05, 200.0)
"""Target diagonal over the template's beyond which a fit is refused: no geodesic of the
kernel (σ spans the template) grows or shrinks the disk by such factors."""

SCALE_WARNED = (0.5, 20.0)
"""Target diagonal over the template's outside which a warning is given: the natural seeds'
shapes span about 2.5 to 9 template diagonals."""


@dataclass(frozen=True)
class TargetReport:
    """What :func:`check_fit_target` found; ``warnings`` are one sentence each."""

    components: int
    rims: int
    """Boundary loops: 1 for a disk."""
    degenerate_faces: int
    scale: float
    """The target's bounding-box diagonal over the template's."""
    warnings: list[str] = field(default_factory=list)


def _boundary_loops(faces: np.ndarray, n: int) -> tuple[int, int]:
    """(boundary loops, non-manifold edges) of a welded mesh."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    key = np.sort(directed, axis=1)
    edges, counts = np.unique(key, axis=0, return_counts=True)
    rim = edges[counts == 1]
    if len(rim) == 0:
        return 0, int((counts > 2).sum())
    graph = sp.coo_matrix((np.ones(len(rim)), (rim[:, 0], rim[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return len(np.unique(labels[np.unique(rim)])), int((counts > 2).sum())


def _components(faces: np.ndarray, n: int) -> int:
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    rows = np.concatenate([faces[:, 0], faces[:, 1]])
    cols = np.concatenate([faces[:, 1], faces[:, 2]])
    graph = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return len(np.unique(labels[np.unique(faces)]))


def _diagonal(mesh: TriangleMesh) -> float:
    used = mesh.vertices[np.unique(mesh.faces)]
    return float(np.linalg.norm(used.max(axis=0) - used.min(axis=0)))


def check_fit_target(
    target: TriangleMesh, template: TriangleMesh, name: str = "target"
) -> TargetReport:
    """Refuse a target Log* cannot fit (InvalidMesh naming ``name`` and the fault); report
    what it can fit only approximately."""
    vertices, faces = weld(target.vertices, target.faces)
    bad = degenerate_faces(vertices, faces)
    if bad.all():
        raise InvalidMesh(f"{name}: every one of its {len(faces)} faces is degenerate (no area)")
    rims, nonmanifold = _boundary_loops(faces, len(vertices))
    if nonmanifold:
        raise InvalidMesh(
            f"{name}: {nonmanifold} non-manifold edge(s) (three faces or more on one edge); "
            "a deformed disk has none"
        )
    scale = _diagonal(target) / _diagonal(template)
    lo, hi = SCALE_REFUSED
    if not lo <= scale <= hi:
        raise InvalidMesh(
            f"{name}: its size is {scale:.3g} times the template's (diagonal), far outside "
            f"[{lo:g}, {hi:g}]; is it in other units? Scale it to the library's"
        )
    warnings = []
    components = _components(faces, len(vertices))
    if components > 1:
        warnings.append(
            f"{name} has {components} separate components; the template is one disk, so the "
            "fit will stretch it over all of them"
        )
    if rims == 0:
        warnings.append(f"{name} is a closed surface (no rim); the template is an open disk")
    elif rims > components:
        warnings.append(
            f"{name} has {rims - components} hole(s) (boundary loops beyond one rim per "
            "component); the template is a disk without holes, which the fit will span"
        )
    if bad.any():
        warnings.append(f"{name} has {int(bad.sum())} degenerate face(s) (no area), ignored")
    lo, hi = SCALE_WARNED
    if not lo <= scale <= hi:
        warnings.append(
            f"{name} is {scale:.3g} times the template's size (diagonal); the library's shapes "
            f"lie within [{lo:g}, {hi:g}]: check its units"
        )
    return TargetReport(components, rims, int(bad.sum()), scale, warnings)
