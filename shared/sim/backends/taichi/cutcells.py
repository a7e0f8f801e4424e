"""The cut cells on Taichi ndarrays and kernels (:mod:`shared.sim.backends.taichi.cut`)."""

from __future__ import annotations

import numpy as np

from shared.errors import SimulationDiverged
from shared.sim.cutcells import CutCells, LinkTable, Surface, mask_grid


class TaichiCutCells(CutCells):
    """The cut cells on Taichi ndarrays and kernels (any arch)."""

    backend = "taichi"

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
        from shared.sim.backends.taichi import cut

        cut.reset_all_slots(self.slot, self.counters)

    def update(self, rotations: np.ndarray, params: object) -> None:
        from shared.sim.backends.taichi import cut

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
        self.n_slots, self.n_links = int(counts[0]), int(counts[1])

    def links(self) -> LinkTable:
        k = self.n_links
        return LinkTable(
            self.link_cell.to_numpy()[:k], self.link_dir.to_numpy()[:k], self.link_q.to_numpy()[:k]
        )

    def blocked_mask(self) -> np.ndarray:
        cells = self.slot_cell.to_numpy()[: self.n_slots]
        return mask_grid(self.batch, self.n, cells, self.slot_mask.to_numpy())


def _upload_i32(a: np.ndarray) -> object:
    import taichi as ti

    arr = np.ascontiguousarray(a, np.int32)
    out = ti.ndarray(ti.i32, arr.shape)
    out.from_numpy(arr)
    return out
