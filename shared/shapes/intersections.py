"""Exact self-intersection search: which pairs of non-adjacent triangles of a mesh meet.

Two triangles are *adjacent* when they share a vertex (after welding coincident vertices,
so that meshes stored with split vertices, as Blender exports them, keep their adjacency);
adjacent pairs never count. Every other pair of closed triangles that has a point in
common counts once, touching included.

Broad phase: a uniform grid of cubes about one triangle across; each triangle is listed in
the cells its bounding box covers, pairs are formed per cell, and a pair is kept only in
the cell holding the low corner of the two boxes' overlap, so each is tested once.

Narrow phase (exact, with :mod:`shared.shapes.predicates`): two triangles not in one plane
meet iff an edge of one meets the other (the ends of their common segment lie on edges);
an edge that crosses or touches the other's plane meets it iff the line of the edge passes
the three edges of the triangle on one side; an edge lying in the other's plane, and a
coplanar pair, are decided by separating axes in a projection onto a coordinate plane
(a projection along an axis the plane is not parallel to preserves orientations up to one
global sign, which separating-axis tests do not depend on).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from shared.shapes.mesh import TriangleMesh
from shared.shapes.predicates import orient2d, orient3d


@dataclass(frozen=True)
class IntersectionTolerances:
    """The only approximations of the search; the predicates themselves are exact."""

    weld_relative: float = 1e-9
    """Vertices closer than this × the bounding-box diagonal are one vertex (split
    normals or UVs in a file must not turn neighbours into 'non-adjacent' triangles)."""
    degenerate_relative_area: float = 1e-12
    """Faces with area below this × (mean edge length)² are degenerate and skipped: a
    sliver or a repeated vertex has no well-defined plane to test against."""
    max_cells_per_face: float = 8.0
    """The grid is coarsened until triangles cover at most this many cells on average."""
    pair_batch: int = 400_000
    """Candidate pairs tested per vectorised batch (bounds the memory of the search)."""


TOLERANCES = IntersectionTolerances()
"""The tolerances in use."""

COARSE_CELLS = 4.0
"""Cell of the grid that finds a focus set's neighbours, in median triangle boxes."""

_EDGES = ((0, 1), (1, 2), (2, 0))


def weld(
    vertices: np.ndarray, faces: np.ndarray, tolerances: IntersectionTolerances = TOLERANCES
) -> tuple[np.ndarray, np.ndarray]:
    """Merge coincident vertices: (k, 3) float64 positions and (m, 3) int64 faces into them.

    Identical positions merge first; then positions within ``weld_relative`` × the
    bounding-box diagonal of each other (chains included) merge into the first of them.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    unique, inverse = np.unique(vertices, axis=0, return_inverse=True)
    diagonal = float(np.linalg.norm(np.ptp(vertices, axis=0))) or 1.0
    close = cKDTree(unique).query_pairs(tolerances.weld_relative * diagonal, output_type="ndarray")
    if len(close):
        n = len(unique)
        graph = coo_matrix((np.ones(len(close)), (close[:, 0], close[:, 1])), shape=(n, n))
        _, label = connected_components(graph, directed=False)
    else:
        label = np.arange(len(unique))
    # number the merged vertices in the order they first appear in the input
    group = label[inverse.reshape(-1)]
    _, group_first = np.unique(group, return_index=True)
    order = np.argsort(group_first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    new_index = rank[group]
    return vertices[np.sort(group_first)], new_index[faces]


def degenerate_faces(
    vertices: np.ndarray, faces: np.ndarray, tolerances: IntersectionTolerances = TOLERANCES
) -> np.ndarray:
    """(m,) bool: faces with a repeated vertex or an area below the degeneracy bound."""
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    edges = np.linalg.norm(tri - np.roll(tri, 1, axis=1), axis=2)
    scale = float(edges.mean()) ** 2 if edges.size else 0.0
    repeated = (
        (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 2] == faces[:, 0])
    )
    return repeated | (area <= tolerances.degenerate_relative_area * scale)


def intersecting_pairs(
    mesh: TriangleMesh, tolerances: IntersectionTolerances = TOLERANCES
) -> np.ndarray:
    """(k, 2) int64: indices (i < j) into ``mesh.faces`` of non-adjacent pairs that meet."""
    vertices, faces = weld(mesh.vertices, mesh.faces, tolerances)
    return welded_intersecting_pairs(vertices, faces, tolerances)


def welded_intersecting_pairs(
    vertices: np.ndarray, faces: np.ndarray, tolerances: IntersectionTolerances = TOLERANCES
) -> np.ndarray:
    """:func:`intersecting_pairs` of a mesh already welded (``weld``'s output)."""
    keep = np.flatnonzero(~degenerate_faces(vertices, faces, tolerances))
    return _pairs_among(vertices, faces, keep, tolerances)


def intersecting_pairs_near(
    mesh: TriangleMesh, focus: np.ndarray, tolerances: IntersectionTolerances = TOLERANCES
) -> np.ndarray:
    """The pairs of :func:`intersecting_pairs` that hold at least one face of ``focus``
    (face indices), found by searching only the faces whose boxes reach a focus face's."""
    vertices, faces = weld(mesh.vertices, mesh.faces, tolerances)
    usable = ~degenerate_faces(vertices, faces, tolerances)
    focus = np.unique(np.asarray(focus, dtype=np.int64))
    focus = focus[usable[focus]]
    if not len(focus):
        return np.zeros((0, 2), dtype=np.int64)
    tri = vertices[faces]
    near = _sharing_cells(tri.min(axis=1), tri.max(axis=1), focus, tolerances)
    pairs = _pairs_among(vertices, faces, np.flatnonzero(near & usable), tolerances)
    in_focus = np.zeros(len(faces), dtype=bool)
    in_focus[focus] = True
    return pairs[in_focus[pairs].any(axis=1)]


def _sharing_cells(
    lo: np.ndarray, hi: np.ndarray, focus: np.ndarray, tolerances: IntersectionTolerances
) -> np.ndarray:
    """(m,) bool: boxes that share a cell of a coarse grid with a box of ``focus`` (a
    superset of the boxes that overlap one; the grid is coarse so that listing is cheap)."""
    origin = lo.min(axis=0)
    cell = COARSE_CELLS * float(np.median((hi - lo).max(axis=1))) or 1.0
    while True:
        first = np.floor((lo - origin) / cell).astype(np.int64)
        last = np.floor((hi - origin) / cell).astype(np.int64)
        span = last - first + 1
        if span.prod(axis=1).sum() <= tolerances.max_cells_per_face * len(lo):
            break
        cell *= 1.5
    dims = last.max(axis=0) + 1
    owner, key = _cells_of(first, span, dims)
    focus_keys = _cells_of(first[focus], span[focus], dims)[1]
    near = np.zeros(len(lo), dtype=bool)
    near[owner[np.isin(key, focus_keys)]] = True
    return near


def _cells_of(
    first: np.ndarray, span: np.ndarray, dims: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(owner, key): every grid cell each box covers, as the box's row and the cell's key."""
    covered = span.prod(axis=1)
    owner = np.repeat(np.arange(len(first)), covered)
    local = np.arange(len(owner)) - np.repeat(np.cumsum(covered) - covered, covered)
    sx, sy = span[owner, 0], span[owner, 1]
    ix = first[owner, 0] + local % sx
    iy = first[owner, 1] + (local // sx) % sy
    iz = first[owner, 2] + local // (sx * sy)
    return owner, ix + dims[0] * (iy + dims[1] * iz)


def _pairs_among(
    vertices: np.ndarray, faces: np.ndarray, keep: np.ndarray, tolerances: IntersectionTolerances
) -> np.ndarray:
    """Sorted (k, 2) pairs of faces ``keep`` (indices) that meet."""
    found = [keep[pairs] for pairs in _candidate_batches(vertices, faces[keep], tolerances)]
    found = [p[_triangles_meet(vertices, faces[p[:, 0]], faces[p[:, 1]])] for p in found]
    if not found:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = np.sort(np.concatenate(found), axis=1)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def count_self_intersections(
    mesh: TriangleMesh, tolerances: IntersectionTolerances = TOLERANCES
) -> int:
    """The number of non-adjacent triangle pairs of ``mesh`` that meet (exact)."""
    return len(intersecting_pairs(mesh, tolerances))


def _candidate_batches(
    vertices: np.ndarray, faces: np.ndarray, tolerances: IntersectionTolerances
) -> list[np.ndarray]:
    """Batches of (p, 2) local face-index pairs whose boxes overlap and that share no vertex."""
    if len(faces) < 2:
        return []
    tri = vertices[faces]
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    origin = lo.min(axis=0)
    cell = float(np.median((hi - lo).max(axis=1)))
    if cell <= 0.0:  # only possible for a mesh of degenerate faces, which are removed
        cell = float(np.ptp(vertices)) or 1.0
    while True:
        first = np.floor((lo - origin) / cell).astype(np.int64)
        last = np.floor((hi - origin) / cell).astype(np.int64)
        span = last - first + 1
        covered = span.prod(axis=1)
        dims = last.max(axis=0) + 1
        # cell keys are int64: a few stray huge or far-flung faces must not overflow them
        small_keys = float(np.prod(dims.astype(np.float64))) < 2.0**62
        if covered.sum() <= tolerances.max_cells_per_face * len(faces) and small_keys:
            break
        cell *= 1.5
    # list each face in every cell of its box: face f appears covered[f] times
    owner, key = _cells_of(first, span, dims)
    order = np.argsort(key, kind="stable")
    key, owner = key[order], owner[order]
    # pair each entry with the later entries of its cell, cell by cell in bounded batches
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    ends = np.r_[starts[1:], len(key)]
    group_end = np.repeat(ends, ends - starts)
    partners = group_end - np.arange(len(key)) - 1
    batches: list[np.ndarray] = []
    cum = np.cumsum(partners)
    cuts = np.searchsorted(
        cum, np.arange(tolerances.pair_batch, cum[-1], tolerances.pair_batch), side="right"
    )
    edges = np.unique(np.r_[0, cuts, len(key)])
    for b0, b1 in itertools.pairwise(edges):
        rows = np.arange(b0, b1)
        count = partners[rows]
        a = np.repeat(rows, count)
        b = a + 1 + (np.arange(len(a)) - np.repeat(np.cumsum(count) - count, count))
        fa, fb = owner[a], owner[b]
        overlap_lo = np.maximum(lo[fa], lo[fb])
        boxes_meet = (overlap_lo <= np.minimum(hi[fa], hi[fb])).all(axis=1)
        c = np.floor((overlap_lo - origin) / cell).astype(np.int64)
        home = c[:, 0] + dims[0] * (c[:, 1] + dims[1] * c[:, 2]) == key[a]
        fa, fb = fa[boxes_meet & home], fb[boxes_meet & home]
        shared = (faces[fa][:, :, None] == faces[fb][:, None, :]).any(axis=(1, 2))
        if (~shared).any():
            batches.append(np.stack([fa[~shared], fb[~shared]], axis=1))
    return batches


def _triangles_meet(vertices: np.ndarray, f1: np.ndarray, f2: np.ndarray) -> np.ndarray:
    """(p,) bool: whether closed triangles ``vertices[f1[k]]`` and ``vertices[f2[k]]`` meet."""
    t1, t2 = vertices[f1], vertices[f2]
    # signs of each triangle's corners against the other's plane: (p, 3) int8
    s1 = np.stack([orient3d(t2[:, 0], t2[:, 1], t2[:, 2], t1[:, k]) for k in range(3)], axis=1)
    s2 = np.stack([orient3d(t1[:, 0], t1[:, 1], t1[:, 2], t2[:, k]) for k in range(3)], axis=1)
    apart = (
        (s1 > 0).all(axis=1) | (s1 < 0).all(axis=1) | (s2 > 0).all(axis=1) | (s2 < 0).all(axis=1)
    )
    meet = np.zeros(len(f1), dtype=bool)
    coplanar = ~apart & (s1 == 0).all(axis=1)
    if coplanar.any():
        meet[coplanar] = _coplanar_meet(t1[coplanar], t2[coplanar])
    crossing = np.flatnonzero(~apart & ~coplanar)
    for edges_of, other, signs in ((t1, t2, s1), (t2, t1, s2)):
        for i, j in _EDGES:
            todo = crossing[~meet[crossing]]
            if not len(todo):
                return meet
            meet[todo] = _edge_meets_triangle(
                edges_of[todo, i], edges_of[todo, j], other[todo], signs[todo, i], signs[todo, j]
            )
    return meet


def _edge_meets_triangle(
    a: np.ndarray, b: np.ndarray, tri: np.ndarray, sa: np.ndarray, sb: np.ndarray
) -> np.ndarray:
    """Whether closed segments ab (k, 3) meet closed triangles (k, 3, 3), given the signs of
    a and b against the triangles' planes."""
    result = np.zeros(len(a), dtype=bool)
    through = (sa * sb <= 0) & ~((sa == 0) & (sb == 0))
    if through.any():
        a_, b_, t = a[through], b[through], tri[through]
        o = np.stack([orient3d(a_, b_, t[:, k], t[:, (k + 1) % 3]) for k in range(3)], axis=1)
        result[through] = (o >= 0).all(axis=1) | (o <= 0).all(axis=1)
    inside = (sa == 0) & (sb == 0)
    if inside.any():
        axis = _projection_axis(tri[inside])
        pa, pb, pt = (_project(x, axis) for x in (a[inside], b[inside], tri[inside]))
        result[inside] = ~_separated(pt, np.stack([pa, pb], axis=1))
    return result


def _coplanar_meet(t1: np.ndarray, t2: np.ndarray) -> np.ndarray:
    axis = _projection_axis(t1)
    return ~_separated(_project(t1, axis), _project(t2, axis))


def _projection_axis(tri: np.ndarray) -> np.ndarray:
    """(k,) int: the coordinate the triangles' planes are least parallel to."""
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return np.abs(normal).argmax(axis=1)


def _project(points: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """Drop coordinate ``axis[k]`` of each item: (k, 3) → (k, 2) or (k, n, 3) → (k, n, 2)."""
    keep = np.array([[1, 2], [0, 2], [0, 1]])[axis]  # (k, 2)
    if points.ndim == 2:
        return np.take_along_axis(points, keep, axis=1)
    return np.take_along_axis(points, keep[:, None, :].repeat(points.shape[1], axis=1), axis=2)


def _separated(tri: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Whether a separating line exists between closed triangles (k, 3, 2) and closed convex
    sets ``other`` (k, n, 2) with n = 2 (a segment) or 3 (a triangle), 2D, exact.

    The candidate lines are those of the triangles' edges and the other set's edges: a line
    separates when every point of one side's set is strictly across it from the set whose
    edge it carries (for a segment, strictly on one side, either).
    """
    separated = np.zeros(len(tri), dtype=bool)
    for polygon, points in ((tri, other), (other, tri)):
        n = polygon.shape[1]
        for i in range(n if n == 3 else 1):
            p, q = polygon[:, i], polygon[:, (i + 1) % n]
            side = np.stack([orient2d(p, q, points[:, k]) for k in range(points.shape[1])], axis=1)
            if n == 3:
                own = orient2d(p, q, polygon[:, (i + 2) % 3])
                separated |= (side * own[:, None] < 0).all(axis=1)
            else:
                separated |= (side > 0).all(axis=1) | (side < 0).all(axis=1)
    return separated
