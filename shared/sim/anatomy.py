"""A winged seed's anatomy read off its surface alone: the nut and the leading-edge vein.

Natural samaras carry their mass in two places a uniform sheet lacks: the nut, a heavy
bulb at the wing root, and a vein, the thickened leading edge. Both are thicker than the
wing membrane, and that is all this module uses, so it works for any blend of the shape
space and for a bare mesh in any orientation:

* local thickness: at each vertex, the spread of the surface within a small ball along its
  least principal axis (a thin sheet: nearly zero; the two faces of a closed wing: half
  their distance; a bulb: its radius);
* the nut: the thickest part of the surface, where it clearly stands out from the
  membrane; its centroid is the nut's position;
* the vein: around the nut, the surface is split into span stations by distance in the
  planform plane and, at each station, into the arcs the wings cut; on each arc, the
  vertices within a share of its width of one edge. The edge is the same sense of turn
  about the nut for every wing (the sense in which they lead when they spin) and it is the
  thicker of the two.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from itertools import pairwise

import numpy as np

from shared.shapes.mesh import TriangleMesh

BALL_SHARE = 0.05
"""Radius of the thickness ball, as a share of the seed's size (twice the largest distance
of a vertex from the centroid: the same in any orientation)."""
BULB_CONTRAST = 2.0
"""A nut is identified only where the thickest point is this many times the median."""
BULB_LEVEL = 0.5
"""The bulb: vertices near the thickest point at least this share of its thickness."""
VEIN_SHARE = 0.15
"""The vein: vertices within this share of a wing's local width of its leading edge."""
STATIONS = 20
"""Span stations between the bulb and the farthest tip."""
ARC_GAP_EDGES = 3.0
"""Two wings at one station are separate where their arcs are this many mean edge lengths
apart (closer gaps are the mesh's own spacing)."""


@dataclass(frozen=True)
class Anatomy:
    """Where a seed's nut and vein are (template units, vertex indices).

    - ``nut``: (3,) the nut's position; the surface's area centroid if ``nut_found`` is
      False (no part stands out as a bulb, e.g. a flat plate)
    - ``vein``: (k,) int64 vertex indices of the leading edges (empty: none found)
    - ``sense``: +1 or −1, the turn about the nut's normal in which the veined edges lead
      (0 without a vein)
    """

    nut: np.ndarray
    nut_found: bool
    vein: np.ndarray
    sense: int


def local_thickness(vertices: np.ndarray, radius: float) -> np.ndarray:
    """(V,) the surface's spread along its least principal axis within ``radius`` of each
    vertex (its standard deviation; two parallel faces a distance d apart give d/2)."""
    from scipy.spatial import cKDTree

    near = cKDTree(vertices).query_ball_point(vertices, radius)
    counts = np.array([len(n) for n in near])
    flat = vertices[np.concatenate(near).astype(np.int64)]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    mean = np.add.reduceat(flat, starts, axis=0) / counts[:, None]
    outer = np.add.reduceat(flat[:, :, None] * flat[:, None, :], starts, axis=0)
    cov = outer / counts[:, None, None] - mean[:, :, None] * mean[:, None, :]
    least = np.linalg.eigvalsh(cov)[:, 0]
    return np.where(counts >= 4, np.sqrt(np.clip(least, 0.0, None)), 0.0)


def find_anatomy(mesh: TriangleMesh) -> Anatomy:
    """The nut and the leading-edge vein of ``mesh`` from its geometry (see the module);
    the last few answers are kept (a flight and its report ask for the same seed)."""
    v = np.asarray(mesh.vertices, np.float64)
    faces = np.asarray(mesh.faces, np.int64)
    return _anatomy(v.tobytes(), faces.tobytes(), len(v))


@lru_cache(maxsize=16)
def _anatomy(vertex_bytes: bytes, face_bytes: bytes, n_vertices: int) -> Anatomy:
    v = np.frombuffer(vertex_bytes, np.float64).reshape(n_vertices, 3)
    mesh = TriangleMesh(v, np.frombuffer(face_bytes, np.int64).reshape(-1, 3))
    extent = 2.0 * float(np.linalg.norm(v - v.mean(axis=0), axis=1).max())
    thick = local_thickness(v, BALL_SHARE * extent)
    areas = _vertex_areas(mesh)
    top = int(np.argmax(thick))
    median = float(np.median(thick))
    if thick[top] <= BULB_CONTRAST * max(median, 1e-12):
        centroid = (areas[:, None] * v).sum(axis=0) / areas.sum()
        return Anatomy(centroid, False, np.zeros(0, np.int64), 0)
    near = np.linalg.norm(v - v[top], axis=1) <= 2 * BALL_SHARE * extent
    bulb = np.flatnonzero(near & (thick >= BULB_LEVEL * thick[top]))
    nut = v[bulb].mean(axis=0)
    vein, sense = _leading_edges(mesh, v, thick, nut, bulb_radius=float(_radius(v[bulb], nut)))
    return Anatomy(nut, True, vein, sense)


def _vertex_areas(mesh: TriangleMesh) -> np.ndarray:
    """(V,) a third of the area of each vertex's triangles."""
    v = np.asarray(mesh.vertices, np.float64)
    tri = v[mesh.faces]
    a = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    out = np.zeros(len(v))
    np.add.at(out, np.asarray(mesh.faces).reshape(-1), np.repeat(a / 3.0, 3))
    return out


def _radius(points: np.ndarray, center: np.ndarray) -> float:
    return float(np.linalg.norm(points - center, axis=1).max())


def _leading_edges(
    mesh: TriangleMesh, v: np.ndarray, thick: np.ndarray, nut: np.ndarray, bulb_radius: float
) -> tuple[np.ndarray, int]:
    """(vein indices, sense): each wing's edge within ``VEIN_SHARE`` of its width on the
    side, the same turn about the nut for all, where the surface is thicker."""
    p = v - nut
    _, vec = np.linalg.eigh(p.T @ p)
    e1, e2 = vec[:, 2], vec[:, 1]  # the planform plane: the two largest principal axes
    x, y = p @ e1, p @ e2
    r, theta = np.hypot(x, y), np.arctan2(y, x)
    edges = np.asarray(mesh.faces)[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    gap = ARC_GAP_EDGES * float(np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1).mean())
    bounds = np.linspace(bulb_radius, r.max(), STATIONS + 1)
    sides: dict[int, list[np.ndarray]] = {1: [], -1: []}
    for lo, hi in pairwise(bounds):
        at = np.flatnonzero((r >= lo) & (r < hi))
        if len(at) < 4:
            continue
        for arc in _arcs(theta[at], gap / max(0.5 * (lo + hi), 1e-12)):
            members, angle = at[arc[0]], arc[1]
            width = angle.max() - angle.min()
            sides[1].append(members[angle >= angle.max() - VEIN_SHARE * width])
            sides[-1].append(members[angle <= angle.min() + VEIN_SHARE * width])
    if not sides[1]:
        return np.zeros(0, np.int64), 0
    picked = {s: np.unique(np.concatenate(sides[s])) for s in (1, -1)}
    sense = 1 if thick[picked[1]].mean() >= thick[picked[-1]].mean() else -1
    # the sense of turn is about e1 × e2; report it about +z of the template frame
    turn = int(np.sign(np.cross(e1, e2)[2]) or 1)
    return picked[sense], sense * turn


def _arcs(theta: np.ndarray, gap: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The separate arcs of angles ``theta`` (rad) split where consecutive ones are more
    than ``gap`` apart: (indices into theta, unwrapped angles) for each; a full ring
    (no gap) gives none."""
    order = np.argsort(theta)
    t = theta[order]
    steps = np.diff(np.concatenate([t, [t[0] + 2 * np.pi]]))
    cut = np.flatnonzero(steps > gap)
    if len(cut) == 0:
        return []
    # begin after a gap, so that no arc wraps, and lift the angles before it by one turn;
    # np.unwrap would not do: it takes any gap wider than π (between two narrow wings) for
    # a wrap, and the arcs it returned then depended on the seed's handedness
    start = (cut[-1] + 1) % len(t)
    order = np.roll(order, -start)
    t = np.concatenate([t[start:], t[:start] + 2 * np.pi])
    splits = np.flatnonzero(np.diff(t) > gap) + 1
    return [(o, a) for o, a in zip(np.split(order, splits), np.split(t, splits), strict=True)]
