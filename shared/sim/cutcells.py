"""The seed's cut cells on the lattice, rebuilt every step (see ``kernels.cut``).

Two implementations of one interface (:class:`CutCellSet`), as for the fluid:
:class:`CutCells` (Taichi) and :class:`NativeCutCells` (C, CPU); :func:`make_cut_cells`
makes one for the resolved kernels.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from shared.errors import SimulationDiverged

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
    """B seeds as one concatenated triangle soup, as :class:`CutCellSet` takes it.

    - ``verts_body``: (V, 3) body-frame vertices relative to each seed's centre of mass,
      lattice units
    - ``faces``: (T, 3) int global vertex indices
    - ``vert_batch``, ``face_batch``: (V,), (T,) int the simulation of each vertex, face
    """

    verts_body: np.ndarray
    faces: np.ndarray
    vert_batch: np.ndarray
    face_batch: np.ndarray


class CutCellSet(ABC):
    """Cut-cell state of B seeds given as one :class:`Surface`.

    ``areas``: per-simulation surface in cells² (it sizes the first capacities, which grow
    on overflow); ``threads``: CPU threads where the implementation takes them (None: all
    cores).

    Call order: construct, then ``update(rotations, fluid.params)`` once per step before
    ``fluid.step(cuts)``. ``n_links``, ``n_slots``, :meth:`links` and :meth:`blocked_mask`
    describe the last update. Invariants: a cut link blocks both of its ends; a cell holds
    one slot however many of its links are cut, with the smallest q per direction; an
    update never leaves a slot of the previous one behind.
    """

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


class CutCells(CutCellSet):
    """The cut cells on Taichi ndarrays and kernels (any arch)."""

    def _setup(self, surface: Surface, slots: int, links: int) -> None:
        import taichi as ti

        shape = surface.verts_body.shape
        self.verts_body = ti.ndarray(ti.f32, shape)
        self.verts_body.from_numpy(np.ascontiguousarray(surface.verts_body, np.float32))
        self.vert_batch = _upload_i32(surface.vert_batch)
        self.faces = _upload_i32(surface.faces)
        self.face_batch = _upload_i32(surface.face_batch)
        self.verts_grid = ti.ndarray(ti.f32, shape)
        self.rot = ti.ndarray(ti.f32, (self.batch, 3, 3))
        self.slot = ti.ndarray(ti.i32, (self.batch * self.n**3,))
        self.counters = ti.ndarray(ti.i32, (4,))
        self._allocate(slots, links)
        self._reset_dense()

    def _allocate(self, slots: int, links: int) -> None:
        import taichi as ti

        slots = min(slots, self.batch * self.n**3)
        self.slot_cell = ti.ndarray(ti.i32, (slots, 4))
        self.slot_mask = ti.ndarray(ti.i32, (slots,))
        self.slot_q = ti.ndarray(ti.f32, (slots, 27))
        self.link_cell = ti.ndarray(ti.i32, (links, 4))
        self.link_dir = ti.ndarray(ti.i32, (links,))
        self.link_q = ti.ndarray(ti.f32, (links,))

    def _reset_dense(self) -> None:
        from shared.sim.kernels import cut

        cut.reset_all_slots(self.slot, self.counters)

    def update(self, rotations: np.ndarray, params: object) -> None:
        from shared.sim.kernels import cut

        self.rot.from_numpy(np.ascontiguousarray(rotations, np.float32))
        cut.place_vertices(self.verts_body, self.vert_batch, self.rot, params, self.verts_grid)
        for _attempt in range(4):
            cut.clear_slots(self.slot, self.slot_cell, self.counters, self.n)
            cut.find_links(
                self.verts_grid,
                self.faces,
                self.face_batch,
                self.n,
                self.slot,
                self.slot_cell,
                self.slot_mask,
                self.slot_q,
                self.link_cell,
                self.link_dir,
                self.link_q,
                self.counters,
            )
            counts = self.counters.to_numpy()
            if not counts[2] and not counts[3]:
                break
            # overflow: grow and redo this step's cut cells from a clean slate
            self._allocate(2 * self.slot_mask.shape[0], 2 * self.link_dir.shape[0])
            self._reset_dense()
        else:  # pragma: no cover - a mesh that cuts ever more cells is a runaway
            raise SimulationDiverged("runaway", 0, "cut-cell capacity exhausted")
        cut.write_links(
            self.slot,
            self.slot_mask,
            self.slot_q,
            self.link_cell,
            self.link_dir,
            self.link_q,
            self.counters,
            self.n,
        )
        self.n_slots, self.n_links = int(counts[0]), int(counts[1])

    def links(self) -> LinkTable:
        k = self.n_links
        return LinkTable(
            self.link_cell.to_numpy()[:k], self.link_dir.to_numpy()[:k], self.link_q.to_numpy()[:k]
        )

    def blocked_mask(self) -> np.ndarray:
        cells = self.slot_cell.to_numpy()[: self.n_slots]
        return _mask_grid(self.batch, self.n, cells, self.slot_mask.to_numpy())


class NativeCutCells(CutCellSet):
    """The cut cells on numpy arrays, rebuilt by the C kernels (CPU). Links come in order of
    line direction then face, slots in order of first claim, whatever the thread count."""

    def _setup(self, surface: Surface, slots: int, links: int) -> None:
        from shared.sim import native

        self.verts_body = np.ascontiguousarray(surface.verts_body, np.float32)
        self.vert_batch = np.ascontiguousarray(surface.vert_batch, np.int32)
        self.faces = np.ascontiguousarray(surface.faces, np.int32)
        self.face_batch = np.ascontiguousarray(surface.face_batch, np.int32)
        self.verts_grid = np.zeros_like(self.verts_body)
        self.rot = np.zeros((self.batch, 3, 3), np.float32)
        self.slot = np.full(self.batch * self.n**3, -1, np.int32)
        self.args = native.CutArgs(
            self.n,
            self.batch,
            self.verts_body,
            self.vert_batch,
            self.verts_grid,
            self.faces,
            self.face_batch,
            self.rot,
            self.threads,
        )
        self._grow_links(links)
        self._grow_slots(slots)

    def _grow_links(self, links: int) -> None:
        self.link_cell = np.zeros((links, 4), np.int32)
        self.link_dir = np.zeros(links, np.int32)
        self.link_q = np.zeros(links, np.float32)
        self.args.bind_links(self.link_cell, self.link_dir, self.link_q)

    def _grow_slots(self, slots: int) -> None:
        slots = min(slots, self.batch * self.n**3)
        self.slot_cell = np.zeros((slots, 4), np.int32)
        self.slot_mask = np.zeros(slots, np.int32)
        self.slot_q = np.zeros((slots, 27), np.float32)
        self.slot[:] = -1
        self.n_slots = 0
        self.args.bind_slots(self.slot, self.slot_cell, self.slot_mask, self.slot_q)

    def update(self, rotations: np.ndarray, params: object) -> None:
        self.rot[...] = rotations
        par = np.ascontiguousarray(params, np.float32)
        found = _within_capacity(
            lambda: self.args.links(par),
            lambda: len(self.link_dir),
            self._grow_links,
            "cut-link",
        )
        used = _within_capacity(
            lambda: self.args.slots(found, self.n_slots),
            lambda: len(self.slot_mask),
            self._grow_slots,
            "cut-cell",
        )
        self.n_slots, self.n_links = used, found

    def links(self) -> LinkTable:
        """The cut links found by the last :meth:`update`."""
        k = self.n_links
        return LinkTable(
            self.link_cell[:k].copy(), self.link_dir[:k].copy(), self.link_q[:k].copy()
        )

    def blocked_mask(self) -> np.ndarray:
        return _mask_grid(self.batch, self.n, self.slot_cell[: self.n_slots], self.slot_mask)


def _within_capacity(
    run: Callable[[], int], capacity: Callable[[], int], grow: Callable[[int], None], what: str
) -> int:
    """Call ``run`` (it returns the count it needed) until that fits ``capacity()``, growing
    to twice the count in between; the count."""
    for _attempt in range(4):
        needed = run()
        if needed <= capacity():
            return needed
        grow(2 * needed)
    raise SimulationDiverged("runaway", 0, f"{what} capacity exhausted")  # pragma: no cover


def _mask_grid(batch: int, n: int, cells: np.ndarray, masks: np.ndarray) -> np.ndarray:
    out = np.zeros((batch, n, n, n), np.int64)
    out[cells[:, 0], cells[:, 1], cells[:, 2], cells[:, 3]] = (
        masks[: len(cells)].astype(np.int64) & 0xFFFFFFFF
    )
    return out


def make_cut_cells(
    n: int,
    batch: int,
    surface: Surface,
    areas: np.ndarray,
    *,
    kernels: Literal["native", "taichi"],
    threads: int | None = None,
) -> CutCellSet:
    """The cut cells on the given (resolved) kernels; arguments as for :class:`CutCellSet`."""
    cls = NativeCutCells if kernels == "native" else CutCells
    return cls(n, batch, surface, areas, threads=threads)


def _upload_i32(a: np.ndarray) -> object:
    import taichi as ti

    arr = np.ascontiguousarray(a, np.int32)
    out = ti.ndarray(ti.i32, arr.shape)
    out.from_numpy(arr)
    return out
