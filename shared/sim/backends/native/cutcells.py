"""The cut cells on numpy arrays, rebuilt by the C kernels of
:mod:`shared.sim.backends.native.library`."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from shared.errors import SimulationDiverged
from shared.sim.backends.native.library import CutArgs
from shared.sim.cutcells import CutCells, LinkTable, Surface, mask_grid


class NativeCutCells(CutCells):
    """The cut cells on numpy arrays, rebuilt by the C kernels (CPU). Links come in order of
    line direction then face, slots in order of first claim, whatever the thread count."""

    backend = "native"

    def _setup(self, surface: Surface, slots: int, links: int) -> None:
        self.verts_body = np.ascontiguousarray(surface.verts_body, np.float32)
        self.vert_batch = np.ascontiguousarray(surface.vert_batch, np.int32)
        self.faces = np.ascontiguousarray(surface.faces, np.int32)
        self.face_batch = np.ascontiguousarray(surface.face_batch, np.int32)
        self.verts_grid = np.zeros_like(self.verts_body)
        self.rot = np.zeros((self.batch, 3, 3), np.float32)
        self.slot = np.full(self.batch * self.n**3, -1, np.int32)
        self.args = CutArgs(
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
        return mask_grid(self.batch, self.n, self.slot_cell[: self.n_slots], self.slot_mask)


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
