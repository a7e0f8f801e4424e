"""The air on numpy arrays and the C kernels of :mod:`shared.sim.backends.native.library`."""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.errors import ConfigurationError
from shared.sim.fluid import Fluid


class NativeFluid(Fluid):
    """The lattice on numpy arrays and the C kernels (CPU); ``threads`` None: all cores."""

    backend = "native"

    def __init__(self, n: int, batch: int = 1, *, threads: int | None = None, **kw: Any) -> None:
        from shared.sim.backends.native.library import LatticeArgs

        super().__init__(n, batch, **kw)
        if self.levels != 1:
            raise ConfigurationError("a NativeFluid is one level: make nested ones with make_fluid")
        self._args = LatticeArgs(
            self.batch,
            self.n,
            self.tau,
            self.smag,
            self.positivity,
            self.wall_index,
            self.p_scale,
            self.storage == "mixed16",
            self.periodic,
            threads,
        )
        self._m32 = [np.zeros(4 * self.total, np.float32) for _ in range(2)]
        self._m16: list[np.ndarray] = [np.zeros(6 * self.total, self._p_numpy) for _ in range(2)]
        self.params = self._host_params
        # the two directions of the read/write swap, pointers checked once
        self._bound = [
            self._args.bind(
                (
                    self._m32[src],
                    self._m16[src],
                    self._m32[1 - src],
                    self._m16[1 - src],
                    self.params,
                )
            )
            for src in (0, 1)
        ]
        self.wall_load = np.zeros((self.batch, 6), np.float64)
        self._health = np.zeros((self.batch, 4), np.float64)
        self.fill_uniform()

    def set_params(self, params: np.ndarray) -> None:
        self._host_params[...] = params

    def fill_uniform(self) -> None:
        m32 = self._m32[self.current].reshape(4, self.batch, self.cells)
        m32[0] = 1.0
        m32[1:4] = self._host_params[:, 3:6].T[:, :, None]
        self._m16[self.current][:] = 0

    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        return self._m32[self.current].copy(), self._m16[self.current].copy()

    def _write(self, m32: np.ndarray, m16: np.ndarray) -> None:
        self._m32[self.current][:] = m32
        self._m16[self.current][:] = m16

    def _step(self, cuts: Any) -> None:
        bound = self._bound[self.current]
        self._args.stream(bound)
        if cuts is not None and cuts.n_slots:
            self._args.walls(
                bound,
                cuts.n_slots,
                cuts.slot_cell,
                cuts.slot_mask,
                cuts.slot_q,
                self.wall_load,
            )
        self.current = 1 - self.current

    def take_wall_load(self) -> np.ndarray:
        load = self.wall_load.copy()
        self.wall_load[...] = 0.0
        return load

    def health(self) -> np.ndarray:
        self._args.health(self._m32[self.current], self._health)
        return self._health.copy()
