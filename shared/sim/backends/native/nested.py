"""The air on nested lattice levels on the C kernels: each level a lattice of
:mod:`.library`, coupled by ``levels.c`` (the order of a step and the host side:
:class:`shared.sim.levels.NestedFluid`; where the levels sit: :mod:`shared.nesting`;
docs/studies/refinement.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.sim.backends.native.library import CouplingArgs, LatticeArgs, LevelArrays
from shared.sim.levels import NestedFluid


class _Level:
    """One level's two states, its parameter block and its stream–collide."""

    def __init__(self, args: LatticeArgs, p_dtype: type, params: np.ndarray) -> None:
        self.args = args
        self.m32 = [np.zeros(4 * args.total, np.float32) for _ in range(2)]
        self.m16: list[np.ndarray] = [np.zeros(6 * args.total, p_dtype) for _ in range(2)]
        self.params = params
        self._bound = [
            args.bind((self.m32[s], self.m16[s], self.m32[1 - s], self.m16[1 - s], self.params))
            for s in (0, 1)
        ]
        self.current = 0

    def state(self, which: int) -> LevelArrays:
        return self.m32[which], self.m16[which]

    @property
    def now(self) -> LevelArrays:
        """The state at the level's time t."""
        return self.state(self.current)

    @property
    def next(self) -> LevelArrays:
        """The state the stream writes: t + 1 once :meth:`stream` has run."""
        return self.state(1 - self.current)

    def stream(self) -> None:
        self.args.stream(self._bound[self.current])

    def walls(self, cuts: Any, load: np.ndarray) -> None:
        """Redo the cut cells of the stream just run by the wall rule; their load into
        ``load`` (this level's lattice units)."""
        self.args.walls(
            self._bound[self.current],
            cuts.n_slots,
            cuts.slot_cell,
            cuts.slot_mask,
            cuts.slot_q,
            load,
        )

    def swap(self) -> None:
        self.current = 1 - self.current


class NestedNativeFluid(NestedFluid):
    """:class:`NestedFluid` on the C kernels; ``threads`` None: all cores."""

    backend = "native"

    def __init__(self, n: int, batch: int = 1, *, threads: int | None = None, **kw: Any) -> None:
        self.threads = threads
        super().__init__(n, batch, **kw)

    def _make_levels(self) -> None:
        half = self.storage == "mixed16"
        last = self.levels - 1
        self._levels = [
            _Level(
                LatticeArgs(
                    self.batch,
                    edge,
                    tau,
                    self.smag,
                    self.positivity and level == last,
                    self.wall_index,
                    self.p_scale,
                    half,
                    self.periodic and level == 0,
                    self.threads,
                    border=0 if level == 0 else 1,
                ),
                self._p_numpy,
                self.level_params[level],
            )
            for level, (edge, tau) in enumerate(
                zip(self.nesting.edges, self.plan.taus, strict=True)
            )
        ]
        self._couplings = [
            CouplingArgs(self._levels[i].args, self._levels[i + 1].args, lo)
            for i, lo in enumerate(self.nesting.offsets)
        ]
        self.params = self._host_params
        self._fine_load = np.zeros((self.batch, 6), np.float64)
        """The finest level's momentum exchange since :meth:`_take_fine_load`, its units."""
        self._health = np.zeros((self.batch, 4), np.float64)

    def _upload_params(self) -> None:
        pass  # the kernels read level_params, shifts and unshifts where they are

    @property
    def wall_params(self) -> np.ndarray:
        return self.level_params[-1]

    def _stream(self, level: int, cuts: Any) -> None:
        lv = self._levels[level]
        lv.stream()
        if cuts is not None:
            lv.walls(cuts, self._fine_load)

    def _ghosts(self, level: int, theta: float, strain: float, every: bool = False) -> None:
        parent, child = self._levels[level], self._levels[level + 1]
        self._couplings[level].ghosts(
            parent.now,
            parent.now if every else parent.next,
            theta,
            child.now,
            self.plan.ratios[level],
            self.shifts[level],
            every=every,
            strain=strain,
        )

    def _restrict(self, level: int, p_mix: float, stress: bool) -> None:
        parent, child = self._levels[level], self._levels[level + 1]
        self._couplings[level].restrict(
            parent.next,
            child.now,
            1.0 / self.plan.ratios[level],
            self.unshifts[level],
            child.next,
            p_mix,
            self.restriction,
            stress,
        )

    def _exchange(self, level: int, side: int) -> None:
        self._couplings[level].exchange(side, self._levels[level + side].now)

    def _reflux(self, level: int) -> None:
        self._couplings[level].reflux(self._levels[level].next)

    def _swap(self, level: int) -> None:
        self._levels[level].swap()

    def _take_fine_load(self) -> np.ndarray:
        load = self._fine_load.copy()
        self._fine_load[...] = 0.0
        return load

    def _level_health(self, level: int) -> np.ndarray:
        lv = self._levels[level]
        lv.args.health(lv.now[0], self._health)
        return self._health.copy()

    def _level_arrays(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        m32, m16 = self._levels[level].now
        return m32.copy(), m16.copy()

    def _set_level_arrays(self, level: int, m32: np.ndarray, m16: np.ndarray) -> None:
        now = self._levels[level].now
        now[0][:] = m32
        now[1][:] = m16
