"""The air on nested lattice levels, on the C kernels: each level a lattice of
:mod:`.library`, coupled by ``levels.c`` (the scheme: :mod:`shared.sim.levels`; where the
levels sit: :mod:`shared.nesting`; docs/studies/refinement.md).

One step of a level, from its time t to t + 1 (level 0's step is the fluid's step):

1. stream–collide the level (its covered nodes too: their results are replaced in 3);
2. twice, for the finer level's two half steps: fill its ghost layer from this level at
   t and at t + ½ (the mean of this level's states at t and t + 1), the face ghosts'
   stress corrected by the strain of the finer level's own departure from that
   interpolant (``levels.c``: at τ near ½ the stress must agree with the strain the
   finer level's links see), then step it;
3. restrict: fill the finer level's ghosts at t + 1, then set this level's covered nodes at
   t + 1 from the finer level's nodes about them (a filter over four an axis, which
   reaches the ghosts), the stress taken as the mean of the finer level's last two
   half steps: at τ near ½ the stored stress flips sign from one step to the next, and
   the finer level's flip, two to a parent step, would otherwise enter the parent as a
   steady stress;
4. reflux: the nodes of this level around the block give up, in mass and momentum, what the
   finer level took in through its ghosts over its two half steps, in place of what this
   level's own stream moved into the block (both recorded as the streams run, the
   difference spread over those nodes), so that the composite lattice conserves both.

The stream of a finer level leaves its ghost rows alone, so its nodes next to the ghosts
pull what step 2 put there.

The seed lives on the finest level alone: its cut cells are found on that level's nodes
(:attr:`NestedNativeFluid.wall_edge`, the vertices in its cells, placed by its parameter
block, whose centre and ω·δt are in its units), the wall rule redoes them after each of
its streams as on one level, and the positivity limiter acts there only. The size rule
(``shared.sim.checks.check_fit``) keeps every cut cell and the nodes it pulls from off the
finest level's ghosts, so no wall meets the interface. The momentum exchange of the
finest level's 2ᴸ⁻¹ steps within one level-0 step is summed and turned into level-0
units: momentum scales as δx⁴/δt, a factor 8 a level, and angular momentum (the torque's
arm in the finer cells) as δx⁵/δt, 16 a level, so :meth:`take_wall_load` returns the mean
force and torque over the level-0 step in level-0 lattice units, and the body is advanced
once a level-0 step as on one level (docs/studies/refinement.md §3).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.errors import ConfigurationError
from shared.sim.backends.native.library import CouplingArgs, LatticeArgs, LevelArrays
from shared.sim.fluid import PARAMS_WIDTH, Fluid
from shared.sim.levels import LevelPlan


class _Level:
    """One level's two states, its parameter block and its stream–collide."""

    def __init__(self, args: LatticeArgs, p_dtype: type) -> None:
        self.args = args
        self.m32 = [np.zeros(4 * args.total, np.float32) for _ in range(2)]
        self.m16: list[np.ndarray] = [np.zeros(6 * args.total, p_dtype) for _ in range(2)]
        self.params = np.zeros((args.batch, PARAMS_WIDTH), np.float32)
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


class NestedNativeFluid(Fluid):
    """Nested lattice levels (``levels`` ≥ 2, ``level_cells`` as for
    :func:`shared.nesting.nest`) on the C kernels; ``n``, ``tau`` and the state accessors of
    :class:`Fluid` are level 0's, :meth:`level_state` and :meth:`set_level_state` reach every
    level. ``threads`` None: all cores."""

    backend = "native"

    def __init__(
        self,
        n: int,
        batch: int = 1,
        *,
        threads: int | None = None,
        reflux: bool = True,
        restriction: int = 4,
        stress_mean: bool = True,
        ghost_strain: bool = True,
        **kw: Any,
    ) -> None:
        super().__init__(n, batch, **kw)
        # the scheme's choices can be taken back one by one, for the study that measures
        # what each does (docs/studies/refinement.md)
        self.reflux = bool(reflux)
        """Correct the parent's nodes around each finer level by the interface's flux
        mismatch (step 4)."""
        self.restriction = int(restriction)
        """The restriction filter's nodes an axis: 4 (cubic) or 2 (the children's mean)."""
        self.stress_mean = bool(stress_mean)
        """Restrict the mean stress of the finer level's last two half steps (step 3)."""
        self.ghost_strain = bool(ghost_strain)
        """Correct the face ghosts' stress by the strain of the finer level's departure from
        the parent's interpolant (step 2; ``levels.c``)."""
        self.plan = LevelPlan.of(self.nesting, self.tau)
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
                    threads,
                    border=0 if level == 0 else 1,
                ),
                self._p_numpy,
            )
            for level, (edge, tau) in enumerate(
                zip(self.nesting.edges, self.plan.taus, strict=True)
            )
        ]
        self._couplings = [
            CouplingArgs(self._levels[i].args, self._levels[i + 1].args, lo)
            for i, lo in enumerate(self.nesting.offsets)
        ]
        # v* shifts of each coupling: parent → child for ghosts, child → parent (negated)
        self._shifts = [np.zeros((self.batch, 3), np.float32) for _ in self._couplings]
        self._unshifts = [np.zeros((self.batch, 3), np.float32) for _ in self._couplings]
        self.params = self._host_params
        self.wall_load = np.zeros((self.batch, 6), np.float64)
        self._fine_load = np.zeros((self.batch, 6), np.float64)
        """The finest level's momentum exchange over the current level-0 step, its units."""
        self._cuts: Any = None
        self._health = np.zeros((self.batch, 4), np.float64)
        self.set_params(self._host_params)
        self.fill_uniform()

    def set_params(self, params: np.ndarray) -> None:
        self._host_params[...] = params
        self.plan.level_params(self._host_params, [lv.params for lv in self._levels])
        for i, (shift, unshift) in enumerate(zip(self._shifts, self._unshifts, strict=True)):
            LevelPlan.shift(self._levels[i].params, self._levels[i + 1].params, shift)
            unshift[...] = -shift

    def fill_uniform(self) -> None:
        """Every level at ρ = 1 and the far field's velocity u: level 0 stores v* = the far
        field, as one level does, and each finer one v* shifted by the change of the half
        step's body force (u = v* − g/2 is the same on every level)."""
        shift = np.zeros((self.batch, 3), np.float32)
        for i, lv in enumerate(self._levels):
            if i > 0:
                shift += self._shifts[i - 1]
            m32, m16 = lv.now
            m32v = m32.reshape(4, self.batch, -1)
            m32v[0] = 1.0
            m32v[1:4] = (lv.params[:, 3:6] + shift).T[:, :, None]
            m16[:] = 0

    # -- the seed on the finest level ---------------------------------------------------
    @property
    def wall_edge(self) -> int:
        return self.nesting.edges[-1]

    @property
    def wall_scale(self) -> int:
        return self.nesting.finest_scale

    @property
    def wall_params(self) -> np.ndarray:
        return self._levels[-1].params

    def _step(self, cuts: Any) -> None:
        if cuts is not None and cuts.n != self.wall_edge:
            raise ConfigurationError(
                f"cut cells of a {cuts.n}³ lattice on a nested fluid: they belong to its "
                f"finest level, {self.wall_edge}³ (make them with n = fluid.wall_edge)"
            )
        self._cuts = cuts if cuts is not None and cuts.n_slots else None
        self._advance(0)
        if self._cuts is not None:
            # momentum ∝ δx⁴/δt: 8 a level; angular momentum ∝ δx⁵/δt: 16 a level
            f = self.nesting.finest_scale
            self.wall_load[:, :3] += self._fine_load[:, :3] / f**3
            self.wall_load[:, 3:] += self._fine_load[:, 3:] / f**4
            self._fine_load[...] = 0.0

    def _advance(self, level: int) -> None:
        """One step of ``level`` and, inside it, two of each finer level (module docstring)."""
        lv = self._levels[level]
        lv.stream()
        if level == self.levels - 1 and self._cuts is not None:
            lv.walls(self._cuts, self._fine_load)
        if level + 1 < self.levels:
            coupling, child = self._couplings[level], self._levels[level + 1]
            ratio = self.plan.ratios[level]
            strain = self.plan.strains[level] if self.ghost_strain else 0.0
            if self.reflux:
                coupling.exchange(0, lv.now)
            for theta in (0.0, 0.5):
                coupling.ghosts(
                    lv.now, lv.next, theta, child.now, ratio, self._shifts[level], strain=strain
                )
                if self.reflux:
                    coupling.exchange(1, child.now)
                self._advance(level + 1)
            # the restriction's stencil reaches the ghosts: bring them to t + 1 first (step 3)
            coupling.ghosts(
                lv.now, lv.next, 1.0, child.now, ratio, self._shifts[level], strain=strain
            )
            coupling.restrict(
                lv.next,
                child.now,
                1.0 / ratio,
                self._unshifts[level],
                child.next,
                0.5 if self.stress_mean else 0.0,
                self.restriction,
            )
            if self.reflux:
                coupling.reflux(lv.next)
        lv.swap()

    def take_wall_load(self) -> np.ndarray:
        """(B, 6) the mean force and torque of the finest level's walls over the level-0
        steps since the last call, summed over those steps, in level-0 lattice units."""
        load = self.wall_load.copy()
        self.wall_load[...] = 0.0
        return load

    def health(self) -> np.ndarray:
        """(B, 4) over every level's stored nodes (a finer level's ghosts hold its parent's
        values at the same time)."""
        out = np.empty((self.batch, 4), np.float64)
        for i, lv in enumerate(self._levels):
            lv.args.health(lv.now[0], self._health)
            if i == 0:
                out[...] = self._health
                continue
            out[:, 0] = np.minimum(out[:, 0], self._health[:, 0])
            out[:, 1:3] = np.maximum(out[:, 1:3], self._health[:, 1:3])
            out[:, 3] += self._health[:, 3]
        return out

    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        m32, m16 = self._levels[0].now
        return m32.copy(), m16.copy()

    def _write(self, m32: np.ndarray, m16: np.ndarray) -> None:
        """Level 0's state; every finer level starts again from its parent's, interpolated
        as its ghosts are."""
        now = self._levels[0].now
        now[0][:] = m32
        now[1][:] = m16
        for i, coupling in enumerate(self._couplings):
            parent = self._levels[i].now
            coupling.ghosts(
                parent,
                parent,
                0.0,
                self._levels[i + 1].now,
                self.plan.ratios[i],
                self._shifts[i],
                every=True,
            )

    def calm(self, b: int) -> None:
        """Simulation ``b`` at rest on every level (its parameter block is still air then, so
        no level's v* is shifted); the others stay as they are."""
        for level in range(self.levels):
            rho, v, p = self.level_state(level)
            rho[b], v[b], p[b] = 1.0, 0.0, 0.0
            self.set_level_state(level, rho, v, p)

    # -- every level's state (tests, output) ----------------------------------------------
    def level_state(self, level: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Copies of a level's ρ (B, m, m, m), v* (B, m, m, m, 3) and P (B, m, m, m, 6) over
        its m³ stored nodes (``shared.sim.levels.LevelPlan.weights`` says which hold the
        flow)."""
        m = self.nesting.edges[level]
        shape = (self.batch, m, m, m)
        m32, m16 = self._levels[level].now
        q = np.moveaxis(m32.reshape(4, *shape), 0, -1)
        p = np.moveaxis(m16.astype(np.float32).reshape(6, *shape), 0, -1) / self.p_scale
        return q[..., 0].copy(), q[..., 1:4].copy(), np.ascontiguousarray(p)

    def set_level_state(
        self, level: int, rho: np.ndarray, velocity: np.ndarray, second: np.ndarray | None = None
    ) -> None:
        """Set a level's ρ, v* and optionally P (zero otherwise), shaped as
        :meth:`level_state` returns them; the other levels stay as they are."""
        m = self.nesting.edges[level]
        shape = (self.batch, m, m, m)
        p = np.zeros((*shape, 6), np.float32) if second is None else second
        m32, m16 = self._levels[level].now
        m32.reshape(4, *shape)[0] = rho
        m32.reshape(4, *shape)[1:4] = np.moveaxis(np.asarray(velocity, np.float32), -1, 0)
        scaled = np.moveaxis(np.asarray(p, np.float32) * self.p_scale, -1, 0)
        m16.reshape(6, *shape)[...] = scaled.astype(self._p_numpy)
