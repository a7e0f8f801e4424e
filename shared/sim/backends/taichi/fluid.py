"""The air on Taichi ndarrays and kernels (:mod:`shared.sim.backends.taichi.stream`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.sim.fluid import PARAMS_WIDTH, Fluid


class TaichiFluid(Fluid):
    """The lattice on Taichi ndarrays and kernels. Make it with
    :meth:`TaichiBackend.make_fluid <shared.sim.backends.taichi.TaichiBackend.make_fluid>`
    (Taichi initialised first)."""

    backend = "taichi"

    def __init__(self, n: int, batch: int = 1, **kw: Any) -> None:
        import taichi as ti

        super().__init__(n, batch, **kw)
        second = ti.f16 if self.storage == "mixed16" else ti.f32
        self._p_dtype = second
        self._m32 = [ti.ndarray(ti.f32, (self.total * 4,)) for _ in range(2)]
        self._m16 = [ti.ndarray(second, (self.total * 6,)) for _ in range(2)]
        self.params = ti.ndarray(ti.f32, (self.batch, PARAMS_WIDTH))
        self.wall_load = ti.ndarray(ti.i64, (self.batch, 6))
        self._health = ti.ndarray(ti.f32, (self.batch, 4))
        self.set_params(self._host_params)
        self.fill_uniform()

    def set_params(self, params: np.ndarray) -> None:
        self._host_params[...] = params
        self.params.from_numpy(self._host_params)

    def fill_uniform(self) -> None:
        from shared.sim.backends.taichi import stream

        stream.fill_uniform(
            self._m32[self.current], self._m16[self.current], self.params, self.cells, self._p_dtype
        )

    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        return self._m32[self.current].to_numpy(), self._m16[self.current].to_numpy()

    def _write(self, m32: np.ndarray, m16: np.ndarray) -> None:
        self._m32[self.current].from_numpy(m32)
        self._m16[self.current].from_numpy(m16)

    def _step(self, cuts: Any) -> None:
        walls = cuts if cuts is not None else _no_cuts(self.batch, self.n)
        src, dst = self.current, 1 - self.current
        arrays = (self._m32[src], self._m16[src], self._m32[dst], self._m16[dst], self.params)
        common = (self.tau, self.smag, int(self.positivity), self.p_scale)
        stream_lattice(
            arrays,
            self.batch,
            self.n,
            common,
            self._p_dtype,
            self.wall_load,
            self.wall_index,
            border=walls,
            periodic=self.periodic,
            cuts=cuts,
        )
        self.current = dst

    def take_wall_load(self) -> np.ndarray:
        from shared.sim.backends.taichi.stream import FORCE_SCALE

        load = self.wall_load.to_numpy().astype(np.float64) / FORCE_SCALE
        self.wall_load.fill(0)
        return load

    def health(self) -> np.ndarray:
        from shared.sim.backends.taichi import stream

        stream.health(self._m32[self.current], self._health, self.cells)
        return self._health.to_numpy().astype(np.float64)


def stream_lattice(
    arrays: tuple[Any, ...],
    batch: int,
    n: int,
    common: tuple[float, float, int, float],
    p_dtype: Any,
    wall_load: Any,
    wall_index: int,
    *,
    border: Any,
    periodic: bool,
    cuts: Any,
) -> None:
    """One stream–collide of a lattice of ``batch`` × ``n``³ nodes (``arrays``: src32,
    src16, dst32, dst16, params; ``common``: τ, C², positivity, P scale): the bulk, then the
    border cells unless ``border`` is None (a finer level of nested ones, whose ghost layer
    the coupling fills; else the cut cells' dense slots there), then the interior cut cells
    of ``cuts`` (None: none), their load into ``wall_load``."""
    from shared.sim.backends.taichi import stream

    stream.stream_bulk(*arrays, batch, n, *common, p_dtype)
    if border is not None:
        stream.stream_border(
            *arrays,
            border.slot,
            border.slot_mask,
            border.slot_q,
            wall_load,
            wall_index,
            batch,
            n,
            *common,
            periodic,
            p_dtype,
        )
    if cuts is not None:
        stream.stream_cut(
            *arrays,
            cuts.slot_cell,
            cuts.slot_mask,
            cuts.slot_q,
            cuts.counters,
            wall_load,
            wall_index,
            n,
            *common,
            p_dtype,
        )


_EMPTY_CACHE: dict[tuple[int, int], Any] = {}


class _NoCuts:
    """A cut-cell set with no cut cells (the empty domain)."""

    def __init__(self, batch: int, n: int) -> None:
        import taichi as ti

        self.slot = ti.ndarray(ti.i32, (batch * n**3,))
        self.slot.fill(-1)
        self.slot_mask = ti.ndarray(ti.i32, (1,))
        self.slot_q = ti.ndarray(ti.f32, (1, 27))


def _no_cuts(batch: int, n: int) -> Any:
    key = (batch, n)
    if key not in _EMPTY_CACHE:
        _EMPTY_CACHE[key] = _NoCuts(batch, n)
    return _EMPTY_CACHE[key]
