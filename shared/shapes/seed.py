"""A seed shape from weights: Exp* of the combined momentum, with the nut carried along.

The shot mesh is then unfolded (:mod:`shared.shapes.unfold`): where its stretched triangles
meet, the template is refined and the new vertices ride the same geodesic, so the mesh that
is simulated does not meet itself. A shape that still does after that is not a seed that
can fly: :func:`shoot_seed` raises :class:`~shared.errors.InfeasibleDesign`
(``self-intersection``), which a task records as an infeasible sample.

Shooting dominates a job's shape stage, and an optimiser revisits weights (the centre of an
iteration, replays), so :class:`ShapeCache` keeps shot shapes keyed by a hash of everything
that determines them: the template, the combined momentum, σ, the step count and the
unfolding. Workers keep one cache per process (in memory, optionally backed by a folder).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shared.errors import InfeasibleDesign
from shared.schemas import ShapeWeights
from shared.shapes.kernels import DEFAULT_SIGMA, KernelBackend
from shared.shapes.library import SeedLibrary
from shared.shapes.mesh import TriangleMesh
from shared.shapes.shooting import DEFAULT_STEPS, exp_map
from shared.shapes.unfold import UnfoldSettings, unfold
from shared.shapes.weights import combine_momenta

NUT_POSITION = (0.0, 0.0, 0.0)
"""Where the nut sits on the template (its origin), before shooting."""

DEFAULT_CACHE_ENTRIES = 64
"""Shapes a ShapeCache keeps in memory (a 5000-vertex shape is 60 kB)."""


UNFOLD = UnfoldSettings()
"""How shot seeds are unfolded before they are simulated."""


@dataclass(frozen=True)
class SeedShape:
    """A shot seed: the deformed template ``mesh`` and the ``nut`` position, (3,) float.

    ``mesh`` holds the template's vertices first, then those unfolding added.
    """

    mesh: TriangleMesh
    nut: np.ndarray
    self_intersections: int | None = None
    """Pairs of faces of ``mesh`` that meet after unfolding (None: not unfolded, unchecked)."""
    refinement_rounds: int = 0
    """Rounds of unfolding it took (0: the shot mesh did not meet itself)."""

    def to_arrays(self) -> dict[str, np.ndarray]:
        """What :class:`ShapeCache` stores."""
        checked = -1 if self.self_intersections is None else self.self_intersections
        return {
            "points": self.mesh.vertices,
            "faces": self.mesh.faces,
            "nut": self.nut,
            "counts": np.array([checked, self.refinement_rounds]),
        }

    @classmethod
    def from_arrays(cls, data: dict[str, np.ndarray] | np.lib.npyio.NpzFile) -> SeedShape:
        """The inverse of :meth:`to_arrays` (KeyError or ValueError on a stale entry)."""
        checked, rounds = (int(v) for v in data["counts"])
        return cls(
            mesh=TriangleMesh(np.asarray(data["points"]), np.asarray(data["faces"])),
            nut=np.asarray(data["nut"], dtype=np.float64),
            self_intersections=None if checked < 0 else checked,
            refinement_rounds=rounds,
        )


def shape_key(
    template: TriangleMesh,
    momentum: np.ndarray,
    sigma: float,
    steps: int,
    unfolding: UnfoldSettings | None = UNFOLD,
) -> str:
    """A hex digest naming the shape Exp* (and unfolding) gives for these inputs."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(template.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(template.faces, dtype=np.int64).tobytes())
    h.update(np.ascontiguousarray(momentum, dtype=np.float32).tobytes())
    h.update(f"{sigma!r}/{steps}/{unfolding!r}".encode())
    return h.hexdigest()


class ShapeCache:
    """Shot shapes by :func:`shape_key`: an LRU in memory, optionally mirrored in ``folder``."""

    def __init__(self, max_entries: int = DEFAULT_CACHE_ENTRIES, folder: Path | None = None):
        self.max_entries = max_entries
        self.folder = folder
        self._memory: OrderedDict[str, SeedShape] = OrderedDict()
        self.hits = 0
        self.misses = 0

    def get(self, key: str) -> SeedShape | None:
        """The shape stored under ``key``, or None."""
        if key in self._memory:
            self._memory.move_to_end(key)
            self.hits += 1
            return self._memory[key]
        if self.folder is not None:
            path = self.folder / f"{key}.npz"
            try:
                with np.load(path, allow_pickle=False) as data:
                    entry: SeedShape | None = SeedShape.from_arrays(data)
            except (OSError, KeyError, ValueError):
                entry = None
            if entry is not None:
                self._remember(key, entry)
                self.hits += 1
                return entry
        self.misses += 1
        return None

    def put(self, key: str, shape: SeedShape) -> None:
        """Store a shot shape (and write it to the folder, atomically, if there is one)."""
        self._remember(key, shape)
        if self.folder is not None:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(suffix=".npz", dir=self.folder)
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, **shape.to_arrays())  # type: ignore[arg-type]
            os.replace(tmp, self.folder / f"{key}.npz")

    def _remember(self, key: str, entry: SeedShape) -> None:
        self._memory[key] = entry
        self._memory.move_to_end(key)
        while len(self._memory) > self.max_entries:
            self._memory.popitem(last=False)


def shoot_momentum(
    template: TriangleMesh,
    momentum: np.ndarray,
    *,
    cache: ShapeCache | None = None,
    sigma: float = DEFAULT_SIGMA,
    steps: int = DEFAULT_STEPS,
    backend: str | KernelBackend = "auto",
    unfolding: UnfoldSettings | None = UNFOLD,
) -> SeedShape:
    """Exp* of ``momentum`` (N, 3) on ``template``, the nut carried from the origin, and the
    mesh unfolded (``unfolding=None``: the template's own mesh, unchecked)."""
    key = shape_key(template, momentum, sigma, steps, unfolding) if cache is not None else ""
    hit = cache.get(key) if cache is not None else None
    if hit is not None:
        return hit
    shot = exp_map(
        template.vertices,
        momentum,
        sigma=sigma,
        steps=steps,
        extra_points=np.array([NUT_POSITION]),
        backend=backend,
        keep_path=unfolding is not None,
    )
    assert shot.extra_points is not None
    nut = np.asarray(shot.extra_points[0], dtype=np.float64)
    if unfolding is None:
        shape = SeedShape(mesh=template.with_vertices(shot.points), nut=nut)
    else:
        done = unfold(template, shot, unfolding, backend=backend)
        shape = SeedShape(
            mesh=done.mesh,
            nut=nut,
            self_intersections=done.self_intersections,
            refinement_rounds=done.rounds,
        )
    if cache is not None:
        cache.put(key, shape)
    return shape


def shoot_seed(
    library: SeedLibrary,
    weights: ShapeWeights,
    cache: ShapeCache | None = None,
    *,
    backend: str | KernelBackend = "auto",
    unfolding: UnfoldSettings = UNFOLD,
) -> SeedShape:
    """The seed at ``weights`` over ``library``'s seeds (shot, or found in ``cache``).

    Raises InfeasibleDesign (``self-intersection``) when its unfolded mesh meets itself.
    """
    shape = shoot_momentum(
        library.template,
        combine_momenta(library, weights),
        cache=cache,
        backend=backend,
        unfolding=unfolding,
    )
    if shape.self_intersections:
        raise InfeasibleDesign(
            "self-intersection",
            f"the shape at {weights.coefficients()} over {library.name!r} meets itself in "
            f"{shape.self_intersections} pairs of faces after {shape.refinement_rounds} "
            "rounds of refinement",
        )
    return shape
