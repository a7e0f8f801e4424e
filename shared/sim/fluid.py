"""The air: B lattices of n³ cells in moment-encoded storage, advanced one step at a time.

Two implementations of one interface: :class:`TaichiFluid` (Taichi kernels on any arch; the
GPU path) and :class:`NativeFluid` (the C kernels of :mod:`shared.sim.native`; the fast CPU
path). :func:`make_fluid` picks one. Call order: construct (state uniform at rest in the far
field), then per step ``set_params`` → ``step(cuts)`` → ``take_wall_load``; ``health`` and
the state accessors whenever wanted. Both hold the same layout (see
:mod:`shared.sim.kernels.stream`), so their states can be compared value for value.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Literal

import numpy as np

from shared.errors import ConfigurationError
from shared.sim.lattice import P_SCALE, Storage, StorageLayout

PARAMS_WIDTH = 12
"""Columns of the per-simulation parameter block (see ``kernels.stream``)."""

Kernels = Literal["auto", "native", "taichi"]
"""Which lattice kernels: ``native`` (C, CPU only), ``taichi``, or ``auto`` (native on the
CPU where gcc can build it, else Taichi)."""


class Fluid(ABC):
    """Lattice state of ``batch`` simulations on an ``n``³ grid.

    Two copies of the ten moments (read, write) swap every step; with ``mixed16`` storage
    that is 56 bytes a cell.
    """

    def __init__(
        self,
        n: int,
        batch: int = 1,
        *,
        tau: float,
        storage: Storage = "mixed16",
        periodic: bool = False,
        smagorinsky: float = 0.0,
    ) -> None:
        self.n, self.batch, self.tau = int(n), int(batch), float(tau)
        self.smag = float(smagorinsky) ** 2
        self.storage: Storage = storage
        self.periodic = bool(periodic)
        self.layout = StorageLayout(storage)
        self.p_scale = P_SCALE if storage == "mixed16" else 1.0
        self.shape = (self.batch, self.n, self.n, self.n)
        self.params: Any = None
        """The parameter block as the kernels read it (a Taichi ndarray or numpy)."""
        self.cells = self.n**3
        self.total = self.batch * self.cells
        self._host_params = np.zeros((self.batch, PARAMS_WIDTH), np.float32)
        self.current = 0

    @property
    def _p_numpy(self) -> type:
        return np.float16 if self.storage == "mixed16" else np.float32

    # -- what an implementation provides ------------------------------------------------------
    @abstractmethod
    def set_params(self, params: np.ndarray) -> None:
        """Upload (B, 12) float32: frame acceleration, far-field velocity, ω, centre (grid)."""

    @abstractmethod
    def fill_uniform(self) -> None:
        """Every cell at rest relative to the far field: ρ = 1, v = far-field velocity."""

    @abstractmethod
    def step(self, cuts: Any = None) -> None:
        """One fused stream–collide step; momentum exchange accumulates into the wall load.
        ``cuts``: the cut cells of the same kind (:func:`shared.sim.cutcells.make_cut_cells`)."""

    @abstractmethod
    def take_wall_load(self) -> np.ndarray:
        """(B, 6) float64 force and torque (lattice units) since the last call; resets it."""

    @abstractmethod
    def health(self) -> np.ndarray:
        """(B, 4): min ρ, max ρ, max |v|², number of non-finite cells."""

    @abstractmethod
    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the current (4·N,) float32 and (6·N,) second-order arrays."""

    @abstractmethod
    def _write(self, m32: np.ndarray, m16: np.ndarray) -> None:
        """Replace the current state by these (4·N,) and (6·N,) arrays."""

    # -- state access (tests, output) -----------------------------------------------------
    def macroscopic(self) -> tuple[np.ndarray, np.ndarray]:
        """Density (B, n, n, n) and velocity (B, n, n, n, 3), float32 numpy copies.

        The velocity is the stored post-collision one (u + F/2ρ), within half a step's
        body force of the hydrodynamic velocity.
        """
        m = np.moveaxis(self._read()[0].reshape(4, *self.shape), 0, -1)
        return np.ascontiguousarray(m[..., 0]), np.ascontiguousarray(m[..., 1:4])

    def second_order(self) -> np.ndarray:
        """(B, n, n, n, 6) float32: the stored non-equilibrium second-order moments P."""
        p = self._read()[1].astype(np.float32) / self.p_scale
        return np.ascontiguousarray(np.moveaxis(p.reshape(6, *self.shape), 0, -1))

    def set_macroscopic(
        self, rho: np.ndarray, velocity: np.ndarray, second: np.ndarray | None = None
    ) -> None:
        """Set ρ (B, n, n, n), v (B, n, n, n, 3) and optionally P (B, n, n, n, 6)."""
        m = np.concatenate(
            [np.asarray(rho, np.float32)[..., None], np.asarray(velocity, np.float32)], axis=-1
        )
        p = np.zeros((*m.shape[:-1], 6), np.float32) if second is None else second
        scaled: np.ndarray = (np.asarray(p, np.float32) * self.p_scale).astype(self._p_numpy)
        self._write(
            np.ascontiguousarray(np.moveaxis(m, -1, 0).reshape(-1)),
            np.ascontiguousarray(np.moveaxis(scaled, -1, 0).reshape(-1)),
        )


class TaichiFluid(Fluid):
    """The lattice on Taichi ndarrays and kernels. Call
    :func:`shared.sim.runtime.ensure_taichi` first."""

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
        from shared.sim.kernels import stream

        stream.fill_uniform(
            self._m32[self.current], self._m16[self.current], self.params, self.cells, self._p_dtype
        )

    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        return self._m32[self.current].to_numpy(), self._m16[self.current].to_numpy()

    def _write(self, m32: np.ndarray, m16: np.ndarray) -> None:
        self._m32[self.current].from_numpy(m32)
        self._m16[self.current].from_numpy(m16)

    def step(self, cuts: Any = None) -> None:
        from shared.sim.kernels import stream

        walls = cuts if cuts is not None else _no_cuts(self.batch, self.n)
        src, dst = self.current, 1 - self.current
        arrays = (self._m32[src], self._m16[src], self._m32[dst], self._m16[dst], self.params)
        common = (self.tau, self.smag, self.p_scale)
        stream.stream_bulk(*arrays, self.batch, self.n, *common, self._p_dtype)
        stream.stream_border(
            *arrays,
            walls.slot,
            walls.slot_mask,
            walls.slot_q,
            self.wall_load,
            self.batch,
            self.n,
            *common,
            self.periodic,
            self._p_dtype,
        )
        if cuts is not None:
            stream.stream_cut(
                *arrays,
                cuts.slot_cell,
                cuts.slot_mask,
                cuts.slot_q,
                cuts.counters,
                self.wall_load,
                self.n,
                *common,
                self._p_dtype,
            )
        self.current = dst

    def take_wall_load(self) -> np.ndarray:
        from shared.sim.kernels.stream import FORCE_SCALE

        load = self.wall_load.to_numpy().astype(np.float64) / FORCE_SCALE
        self.wall_load.fill(0)
        return load

    def health(self) -> np.ndarray:
        from shared.sim.kernels import stream

        stream.health(self._m32[self.current], self._health, self.cells)
        return self._health.to_numpy().astype(np.float64)


class NativeFluid(Fluid):
    """The lattice on numpy arrays and the C kernels (CPU); ``threads`` None: all cores."""

    def __init__(self, n: int, batch: int = 1, *, threads: int | None = None, **kw: Any) -> None:
        from shared.sim.native import LatticeArgs

        super().__init__(n, batch, **kw)
        self._args = LatticeArgs(
            self.batch,
            self.n,
            self.tau,
            self.smag,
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

    def step(self, cuts: Any = None) -> None:
        bound = self._bound[self.current]
        self._args.stream(bound)
        from shared.sim.cutcells import NativeCutCells

        if cuts is not None and cuts.n_slots:
            if not isinstance(cuts, NativeCutCells):
                raise ConfigurationError(
                    "NativeFluid needs native cut cells (make_cut_cells(kernels='native'))"
                )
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


def resolve_kernels(kernels: Kernels, arch: str) -> Literal["native", "taichi"]:
    """The kernels to use for a request and the arch Taichi runs on (``cpu``/``cuda``)."""
    if kernels == "taichi":
        return "taichi"
    if arch != "cpu":
        if kernels == "native":
            raise ConfigurationError(f"the native kernels run on the CPU, not on {arch}")
        return "taichi"
    from shared.sim import native

    if native.available():
        return "native"
    if kernels == "native":
        native.LIBRARY.load()  # raises the build error itself
    return "taichi"


def make_fluid(
    n: int,
    batch: int = 1,
    *,
    kernels: Literal["native", "taichi"],
    threads: int | None = None,
    **kw: Any,
) -> Fluid:
    """A fluid on the given (resolved) kernels; ``kw`` as for :class:`Fluid`."""
    if kernels == "native":
        return NativeFluid(n, batch, threads=threads, **kw)
    return TaichiFluid(n, batch, **kw)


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
