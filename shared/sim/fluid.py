"""The air: B lattices of n³ cells in moment-encoded storage, advanced one step at a time.

:class:`Fluid` is the interface; each simulator backend (:mod:`shared.sim.backends`) has its
implementation in its own sub-package and makes it with ``make_fluid``; this module
imports no backend (the seam runs one way: backends import the interface). Call order:
construct (state uniform at rest in the far field), then per step ``set_params`` →
``step(cuts)`` → ``take_wall_load``; ``health`` and the state accessors whenever wanted.
Every implementation holds the same layout (see :mod:`shared.sim.backends.taichi.stream`),
so that states of two backends compare value for value.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from shared.errors import ConfigurationError
from shared.nesting import LevelCells, nest
from shared.sim.lattice import P_SCALE, WALL_RULES, Storage, StorageLayout

if TYPE_CHECKING:
    from shared.schemas import WallRule
    from shared.sim.cutcells import CutCells

PARAMS_WIDTH = 12
"""Columns of the per-simulation parameter block (see ``backends.taichi.stream``)."""


class Fluid(ABC):
    """Lattice state of ``batch`` simulations on an ``n``³ grid.

    Two copies of the ten moments (read, write) swap every step; with ``mixed16`` storage
    that is 56 bytes a cell.
    """

    backend: ClassVar[str]
    """The name of the backend whose kernels these are; it steps only its own cut cells."""

    def __init__(
        self,
        n: int,
        batch: int = 1,
        *,
        tau: float,
        storage: Storage = "mixed16",
        periodic: bool = False,
        smagorinsky: float = 0.0,
        positivity: bool = False,
        wall: WallRule = "bounce_back",
        levels: int = 1,
        level_cells: LevelCells = None,
    ) -> None:
        if wall not in WALL_RULES:
            raise ConfigurationError(f"unknown wall rule {wall!r}: known {', '.join(WALL_RULES)}")
        self.n, self.batch, self.tau = int(n), int(batch), float(tau)
        self.smag = float(smagorinsky) ** 2
        self.positivity = bool(positivity)
        """Apply the positivity limiter in the collision (docs/studies/mass-models.md)."""
        self.wall: WallRule = wall
        """How a pull along a cut link is filled (:data:`shared.sim.lattice.WALL_RULES`)."""
        self.wall_index = WALL_RULES.index(wall)
        """The rule as the kernels take it."""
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
        self.nesting = nest(self.n, levels, level_cells)
        """The lattice's levels (:mod:`shared.nesting`); the state accessors below read and
        write level 0, the grid (a nested fluid adds its own for the finer levels)."""
        self.levels = self.nesting.levels

    # -- where the seed's walls live -------------------------------------------------------
    @property
    def wall_edge(self) -> int:
        """Nodes an edge of the level that carries the cut cells (their ``n``): the grid."""
        return self.n

    @property
    def wall_scale(self) -> int:
        """Cells of that level per level-0 cell along an axis (a seed's vertices in level-0
        cells times this are in its cells)."""
        return 1

    @property
    def wall_params(self) -> Any:
        """The parameter block the cut cells are placed by (``CutCells.update``)."""
        return self.params

    def calm(self, b: int) -> None:
        """Simulation ``b`` of the batch at rest (ρ = 1, v = 0, no stress); the others stay."""
        rho, vel = self.macroscopic()
        rho[b], vel[b] = 1.0, 0.0
        keep = (np.arange(self.batch) != b)[:, None, None, None, None]
        self.set_macroscopic(rho, vel, self.second_order() * keep)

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

    def step(self, cuts: CutCells | None = None) -> None:
        """One fused stream–collide step; momentum exchange accumulates into the wall load.
        ``cuts``: cut cells made by the same backend (its ``make_cut_cells``), or None."""
        if cuts is not None and cuts.backend != self.backend:
            raise ConfigurationError(
                f"a {self.backend} fluid cannot step {cuts.backend} cut cells: make both "
                "with one backend"
            )
        self._step(cuts)

    @abstractmethod
    def _step(self, cuts: Any) -> None:
        """:meth:`step` of the implementation, ``cuts`` already known to be its own."""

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
