"""The seed's cut cells on the lattice, rebuilt every step (see ``backends.taichi.cut``).

:class:`CutCells` is the interface, as :class:`shared.sim.fluid.Fluid` is for the air: each
simulator backend (:mod:`shared.sim.backends`) has its implementation in its own
sub-package and makes it with ``make_cut_cells``; this module imports no backend (the
seam runs one way: backends import the interface).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

SLOTS_PER_AREA = 6.0
"""Initial cut-cell capacity per cell² of surface (a shell touches ~2–4 cells per cell²)."""

LINKS_PER_AREA = 28.0
"""Initial cut-link capacity per cell² of surface: ~10 lines of the 13 directions cross a
unit of area, and each cut link is recorded at both its ends."""

MIN_CAPACITY = 1024
"""Floor of both capacities, for tiny test meshes."""


@dataclass(frozen=True)
class LinkTable:
    """The cut links of one step, read back for tests and diagnostics.

    - ``cells``: (k, 4) int32 (b, x, y, z) of the cell whose pull is blocked
    - ``directions``: (k,) int32 velocity index i: the pull from x − c_i is blocked
    - ``q``: (k,) float32 wall fraction along the link, from the cell
    """

    cells: np.ndarray
    directions: np.ndarray
    q: np.ndarray


@dataclass(frozen=True)
class Surface:
    """B seeds as one concatenated triangle soup, as :class:`CutCells` takes it.

    - ``verts_body``: (V, 3) body-frame vertices relative to each seed's centre of mass,
      lattice units
    - ``faces``: (T, 3) int global vertex indices
    - ``vert_batch``, ``face_batch``: (V,), (T,) int the simulation of each vertex, face
    """

    verts_body: np.ndarray
    faces: np.ndarray
    vert_batch: np.ndarray
    face_batch: np.ndarray


class CutCells(ABC):
    """Cut-cell state of B seeds given as one :class:`Surface`.

    ``areas``: per-simulation surface in cells² (it sizes the first capacities, which grow
    on overflow); ``threads``: CPU threads where the implementation takes them (None: all
    cores).

    Call order: construct on the fluid's wall level (``n = fluid.wall_edge``, the vertices
    in its cells: ``fluid.wall_scale`` a level-0 cell), then
    ``update(rotations, fluid.wall_params)`` once per step before ``fluid.step(cuts)``. ``n_links``, ``n_slots``, :meth:`links` and :meth:`blocked_mask`
    describe the last update. Invariants: a cut link blocks both of its ends; a cell holds
    one slot however many of its links are cut, with the smallest q per direction; an
    update never leaves a slot of the previous one behind.
    """

    backend: ClassVar[str]
    """The name of the backend whose kernels these are (its fluid steps them)."""

    def __init__(
        self,
        n: int,
        batch: int,
        surface: Surface,
        areas: np.ndarray,
        threads: int | None = None,
    ) -> None:
        self.n, self.batch, self.threads = int(n), int(batch), threads
        self.n_slots = self.n_links = 0
        total_area = float(np.sum(areas))
        self._setup(
            surface,
            int(max(MIN_CAPACITY, SLOTS_PER_AREA * total_area)),
            int(max(MIN_CAPACITY, LINKS_PER_AREA * total_area)),
        )

    @abstractmethod
    def _setup(self, surface: Surface, slots: int, links: int) -> None:
        """Keep the surface and allocate the first ``slots`` and ``links`` capacities."""

    @abstractmethod
    def update(self, rotations: np.ndarray, params: object) -> None:
        """Rebuild the cut cells for body-to-grid rotations (B, 3, 3) and the centres in
        ``params`` (the fluid's parameter block, columns 9–11)."""

    @abstractmethod
    def links(self) -> LinkTable:
        """The cut links found by the last :meth:`update`."""

    @abstractmethod
    def blocked_mask(self) -> np.ndarray:
        """(B, n, n, n) int64: the blocked-pull bit mask of every cell (0 where uncut)."""


def mask_grid(batch: int, n: int, cells: np.ndarray, masks: np.ndarray) -> np.ndarray:
    """(B, n, n, n) int64 blocked-pull masks from slot cells (S, 4) and their masks (S,)."""
    out = np.zeros((batch, n, n, n), np.int64)
    out[cells[:, 0], cells[:, 1], cells[:, 2], cells[:, 3]] = (
        masks[: len(cells)].astype(np.int64) & 0xFFFFFFFF
    )
    return out
