"""The air on nested lattice levels on Taichi ndarrays: each level a lattice of
:mod:`.stream`, coupled by :mod:`.levels` (the order of a step and the host side:
:class:`shared.sim.levels.NestedFluid`; where the levels sit: :mod:`shared.nesting`;
docs/studies/refinement.md). Taichi is imported inside the methods, and must be
initialised first (:meth:`TaichiBackend.prepare <shared.sim.backends.taichi.TaichiBackend>`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.sim.fluid import PARAMS_WIDTH
from shared.sim.levels import NestedFluid


class _Level:
    """One level's two states and its parameter block, on Taichi ndarrays."""

    def __init__(self, batch: int, edge: int, p_dtype: Any) -> None:
        import taichi as ti

        self.edge, self.cells = edge, edge**3
        total = batch * self.cells
        self.m32 = [ti.ndarray(ti.f32, (4 * total,)) for _ in range(2)]
        self.m16 = [ti.ndarray(p_dtype, (6 * total,)) for _ in range(2)]
        self.params = ti.ndarray(ti.f32, (batch, PARAMS_WIDTH))
        self.current = 0

    @property
    def now(self) -> tuple[Any, Any]:
        """The state at the level's time t."""
        return self.m32[self.current], self.m16[self.current]

    @property
    def next(self) -> tuple[Any, Any]:
        """The state the stream writes: t + 1 once it has run."""
        return self.m32[1 - self.current], self.m16[1 - self.current]


class _Coupling:
    """The work of one coupling's refluxing: the interface's exchange per parent node around
    the block, and what float32 could not take (``shared.sim.backends.taichi.levels``)."""

    def __init__(self, batch: int, cells: int, lo: int) -> None:
        import taichi as ti

        self.cells, self.lo = cells, lo
        shell = cells + 2
        self.flux = ti.ndarray(ti.f64, (batch, shell, shell, shell, 4))
        self.took = ti.ndarray(ti.f64, (batch, shell, shell, 4))
        self.want = ti.ndarray(ti.f64, (batch, 4))
        self.carry = ti.ndarray(ti.f64, (batch, 4))
        self.shift = ti.ndarray(ti.f32, (batch, 3))
        self.unshift = ti.ndarray(ti.f32, (batch, 3))
        for a in (self.flux, self.carry):
            a.fill(0.0)


class NestedTaichiFluid(NestedFluid):
    """:class:`NestedFluid` on the Taichi kernels (any arch Taichi runs on)."""

    backend = "taichi"

    def _make_levels(self) -> None:
        import taichi as ti

        self._p_dtype = ti.f16 if self.storage == "mixed16" else ti.f32
        self._levels = [_Level(self.batch, edge, self._p_dtype) for edge in self.nesting.edges]
        self._couplings = [
            _Coupling(self.batch, k, lo)
            for k, lo in zip(self.nesting.cells, self.nesting.offsets, strict=True)
        ]
        self.params = self._levels[0].params
        self._fine_load = ti.ndarray(ti.i64, (self.batch, 6))
        """The finest level's momentum exchange (fixed point, :data:`.stream.FORCE_SCALE`)."""
        self._fine_load.fill(0)
        self._health = ti.ndarray(ti.f32, (self.batch, 4))

    def _upload_params(self) -> None:
        for lv, params in zip(self._levels, self.level_params, strict=True):
            lv.params.from_numpy(params)
        for coupling, shift, unshift in zip(
            self._couplings, self.shifts, self.unshifts, strict=True
        ):
            coupling.shift.from_numpy(shift)
            coupling.unshift.from_numpy(unshift)

    @property
    def wall_params(self) -> Any:
        return self._levels[-1].params

    def _stream(self, level: int, cuts: Any) -> None:
        from shared.sim.backends.taichi.fluid import _no_cuts, stream_lattice

        lv = self._levels[level]
        finest = level == self.levels - 1
        common = (self.plan.taus[level], self.smag, int(self.positivity and finest), self.p_scale)
        # level 0 has the box's faces; a finer level's ghost layer is the coupling's to fill
        stream_lattice(
            (*lv.now, *lv.next, lv.params),
            self.batch,
            lv.edge,
            common,
            self._p_dtype,
            self._fine_load,
            self.wall_index,
            border=_no_cuts(self.batch, lv.edge) if level == 0 else None,
            periodic=self.periodic,
            cuts=cuts,
        )

    def _ghosts(self, level: int, theta: float, strain: float, every: bool = False) -> None:
        from shared.sim.backends.taichi import levels

        parent, child = self._levels[level], self._levels[level + 1]
        coupling = self._couplings[level]
        after = parent.now if every else parent.next
        levels.level_ghosts(
            *parent.now,
            *after,
            float(theta),
            parent.edge,
            *child.now,
            child.edge,
            coupling.lo,
            self.plan.ratios[level],
            coupling.shift,
            self.p_scale,
            float(strain),
            int(every),
            self._p_dtype,
        )

    def _restrict(self, level: int, p_mix: float, stress: bool) -> None:
        from shared.sim.backends.taichi import levels

        parent, child = self._levels[level], self._levels[level + 1]
        coupling = self._couplings[level]
        levels.level_restrict(
            *parent.next,
            parent.edge,
            coupling.lo,
            *child.now,
            *child.next,
            child.edge,
            float(p_mix),
            1.0 / self.plan.ratios[level],
            coupling.unshift,
            self.p_scale,
            self.restriction,
            int(stress),
            self._p_dtype,
        )

    def _exchange(self, level: int, side: int) -> None:
        from shared.sim.backends.taichi import levels

        lv, coupling = self._levels[level + side], self._couplings[level]
        weight = 1.0 if side == 0 else 0.125
        levels.level_flux(
            *lv.now,
            lv.edge,
            side,
            coupling.lo,
            coupling.cells,
            weight,
            self.p_scale,
            coupling.flux,
        )

    def _reflux(self, level: int) -> None:
        from shared.sim.backends.taichi import levels

        lv, coupling = self._levels[level], self._couplings[level]
        levels.level_reflux(
            lv.next[0],
            lv.edge,
            coupling.lo,
            coupling.cells,
            coupling.flux,
            coupling.took,
            coupling.want,
            coupling.carry,
        )

    def _swap(self, level: int) -> None:
        lv = self._levels[level]
        lv.current = 1 - lv.current

    def _take_fine_load(self) -> np.ndarray:
        from shared.sim.backends.taichi.stream import FORCE_SCALE

        load = self._fine_load.to_numpy().astype(np.float64) / FORCE_SCALE
        self._fine_load.fill(0)
        return load

    def _level_health(self, level: int) -> np.ndarray:
        from shared.sim.backends.taichi import stream

        lv = self._levels[level]
        stream.health(lv.now[0], self._health, lv.cells)
        return self._health.to_numpy().astype(np.float64)

    def _level_arrays(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        m32, m16 = self._levels[level].now
        return m32.to_numpy(), m16.to_numpy()

    def _set_level_arrays(self, level: int, m32: np.ndarray, m16: np.ndarray) -> None:
        now = self._levels[level].now
        now[0].from_numpy(np.ascontiguousarray(m32, np.float32))
        now[1].from_numpy(np.ascontiguousarray(m16, self._p_numpy))
