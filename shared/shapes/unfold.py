"""Shot meshes free of folds: refine the template where its shot mesh meets itself.

A shot seed is the template moved by a diffeomorphism, so the surface it describes never
meets itself; the triangle mesh that stands for it can. Where the flow stretches triangles
(a long wing's tip: edges several times the median), a flat triangle cuts corners the
surface does not, and two such triangles of nearby sheets cross. That is a discretisation
error, so it goes away with resolution: split the template's triangles there, carry the new
vertices along the same geodesic (:func:`shared.shapes.shooting.carry`), and the mesh
converges to the surface. :func:`unfold` does this round by round, only around the faces
that meet (and ``ring`` layers of their neighbours), so the simulated mesh grows by a few
percent of its faces where a uniform subdivision would multiply them by 4 per level.

Only the long edges of a face are split (``split_ratio``): a triangle the flow stretched
along one direction is cut across, not into four copies as thin as itself. A boat-shaped
Scaphium wallichii of the natural library (``seed120``), whose two sheets meet along its
midrib with triangles squeezed up to 70-fold across, needs it: cut into four, its slivers
still met in 138 pairs of faces when the next round would have passed ``max_growth``
(4 rounds, +184 % faces); cut across, its mesh is clean after 8 rounds at +187 % (after 11
rounds on a CPU with narrower vectors, see :attr:`UnfoldSettings.max_rounds`).

On the natural 5000-vertex library this leaves every seed shot alone, and every blend of
four of the paper's eight bases at 0.5 each, free of self-intersections (checked again by
the full search): 24 of the 55 seeds and 35 of the 70 blends need refinement; faces grow
by a median of 0 % and 0.3 %, a mean of 6.5 % and 5.2 %, at most +187 % (seed120; the
next seed +45 %) and +160 %. The lattice's cut links do not grow with the faces (they are
set by the lattice), so the simulator's cost hardly changes.

The refinement is red-green: a face with all three edges marked splits into four similar
ones, a face with one marked edge into two (which keeps the mesh conforming); a face with
two marked edges gets its third marked too. New vertices are edge midpoints *in the
template*, appended after the template's own, so the template's vertices keep their indices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.shapes.intersections import intersecting_pairs, intersecting_pairs_near
from shared.shapes.kernels import KernelBackend
from shared.shapes.mesh import TriangleMesh
from shared.shapes.shooting import ShotResult, carry


@dataclass(frozen=True)
class UnfoldSettings:
    """How hard :func:`unfold` tries."""

    max_rounds: int = 12
    """Refinement rounds at most; a mesh still meeting itself after them is reported. The
    shot's last bits depend on the CPU's vector width (the kernels' sums are split across
    its lanes), and so do the rounds a squeezed seed needs: seed120 is clean after 8 on an
    AVX-512 machine, after 11 on an AVX2 one. ``max_growth`` bounds the work either way."""
    ring: int = 1
    """Layers of neighbouring faces refined with the faces that meet."""
    max_growth: float = 2.0
    """Refinement stops before the faces would exceed (1 + this) × the template's: a shape
    that needs more is reported, and the simulator's work, which grows with the faces,
    stays bounded."""
    split_ratio: float = 0.7
    """An edge of a face being refined is split when it is at least this fraction of the
    face's longest edge in the shot mesh: a triangle the flow stretched along one direction
    is cut across its long edges, not into four thinner copies (0: every edge)."""


@dataclass(frozen=True)
class Unfolded:
    """The shot mesh after refinement: ``template`` is its preimage on the flat template."""

    mesh: TriangleMesh
    template: TriangleMesh
    rounds: int
    """Refinement rounds done (0: the shot mesh did not meet itself)."""
    self_intersections: int
    """Pairs of faces of ``mesh`` that still meet (0 unless ``max_rounds`` ran out)."""


def edge_table(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(edges (E, 2) sorted vertex pairs, face_edges (F, 3)): edge k of a face joins its
    corners k and k + 1."""
    corners = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges, inverse = np.unique(np.sort(corners, axis=1), axis=0, return_inverse=True)
    return edges, inverse.reshape(3, len(faces)).T


def refine(
    vertices: np.ndarray, faces: np.ndarray, marked: np.ndarray
) -> tuple[np.ndarray, np.ndarray, int]:
    """Red-green refinement at the ``marked`` edges (bool over :func:`edge_table`'s edges).

    Returns (vertices with the new midpoints appended, faces, whole): the first ``whole``
    faces are those left unsplit, in their order; orientation is kept.
    """
    edges, face_edges = edge_table(faces)
    marked = np.asarray(marked, dtype=bool).copy()
    while True:  # close: two marked edges of a face mark the third
        two = marked[face_edges].sum(axis=1) == 2
        if not two.any():
            break
        marked[face_edges[two]] = True
    midpoint = np.full(len(edges), -1, dtype=np.int64)
    midpoint[marked] = len(vertices) + np.arange(int(marked.sum()))
    new = 0.5 * (vertices[edges[marked, 0]] + vertices[edges[marked, 1]])
    count = marked[face_edges].sum(axis=1)
    whole = faces[count == 0]
    pieces = [whole]
    red = count == 3
    a, b, c = faces[red].T
    ab, bc, ca = (midpoint[face_edges[red, k]] for k in range(3))
    pieces += [np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))]
    green = np.flatnonzero(count == 1)
    k = marked[face_edges[green]].argmax(axis=1)
    rows = faces[green]
    a, b, c = (rows[np.arange(len(green)), (k + j) % 3] for j in range(3))
    m = midpoint[face_edges[green, k]]
    pieces += [np.stack((a, m, c), axis=1), np.stack((m, b, c), axis=1)]
    return np.concatenate([vertices, new]), np.concatenate(pieces).astype(np.int64), len(whole)


def _grow(faces: np.ndarray, chosen: np.ndarray, ring: int) -> np.ndarray:
    """Indices of the faces sharing a vertex with ``chosen``, ``ring`` times over."""
    for _ in range(ring):
        touched = np.zeros(int(faces.max()) + 1, dtype=bool)
        touched[faces[chosen].ravel()] = True
        chosen = np.flatnonzero(touched[faces].any(axis=1))
    return chosen


def unfold(
    template: TriangleMesh,
    shot: ShotResult,
    settings: UnfoldSettings = UnfoldSettings(),
    *,
    backend: str | KernelBackend = "auto",
) -> Unfolded:
    """Refine ``template`` where ``shot`` (its Exp*, shot with ``keep_path``) meets itself."""
    flat = np.asarray(template.vertices, dtype=np.float64)
    faces = template.faces
    points = np.asarray(shot.points, dtype=np.float64)
    pairs = intersecting_pairs(TriangleMesh(points, faces))
    rounds = 0
    most_faces = (1.0 + settings.max_growth) * template.n_faces
    while len(pairs) and rounds < settings.max_rounds:
        edges, face_edges = edge_table(faces)
        chosen = _grow(faces, np.unique(pairs), settings.ring)
        length = np.linalg.norm(points[edges[:, 0]] - points[edges[:, 1]], axis=1)
        around = length[face_edges[chosen]]
        long = around >= settings.split_ratio * around.max(axis=1, keepdims=True)
        marked = np.zeros(len(edges), dtype=bool)
        marked[face_edges[chosen][long]] = True
        finer, finer_faces, kept = refine(flat, faces, marked)
        if len(finer_faces) > most_faces:
            break
        n_old, flat, faces = len(flat), finer, finer_faces
        moved = carry(shot, flat[n_old:].astype(shot.points.dtype), backend=backend)
        points = np.concatenate([points, np.asarray(moved, dtype=np.float64)])
        rounds += 1
        # faces left whole did not meet each other before: only pairs with a new face can
        pairs = intersecting_pairs_near(TriangleMesh(points, faces), np.arange(kept, len(faces)))
    return Unfolded(
        mesh=TriangleMesh(points, faces),
        template=TriangleMesh(flat, faces),
        rounds=rounds,
        self_intersections=len(pairs),
    )
