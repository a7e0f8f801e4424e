"""The scheme of nested lattice levels, whatever the kernels: each level's relaxation time,
the rescaling of the non-equilibrium stress between levels, each level's parameter block,
each node's share of the composite volume (docs/studies/refinement.md), and the nested
fluid's order of a step and host side (:class:`NestedFluid`, whose hooks each backend's
kernels fill in).

Where the levels sit is :mod:`shared.nesting`. A finer level halves the spacing and the
time step (acoustic scaling): lattice velocities are the same on every level, the
lattice viscosity doubles, τ_f − ½ = 2 (τ_c − ½), and a frame acceleration or an angular
velocity per step halves. The stored stress is the post-collision non-equilibrium part,
P = (1 − 1/τ) Π_neq with Π_neq ≈ −2ρ c_s² τ S δt (Chapman–Enskog; S the strain rate in
lattice units of the level, which halves on the finer one), so that

    P_f / P_c = (τ_f − 1) / (2 (τ_c − 1))

(Dupuis & Chopard's rescaling of f_neq by τ_f / (2 τ_c), carried to the post-collision
stress the lattice stores). It is undefined where a level's τ is 1: there the stored
stress is zero whatever the strain, so a nesting is refused when any level's τ comes within
:data:`TAU_GAP` of 1 (the flights' τ is about ½, the finer levels' closer still).
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from shared.errors import ConfigurationError
from shared.nesting import Nesting
from shared.sim.fluid import PARAMS_WIDTH, Fluid

TAU_GAP = 0.05
"""How close to 1 a level's τ may come when levels are coupled: the stress ratio grows as
1/(τ − 1) and amplifies the parent's rounding with it."""


@dataclass(frozen=True)
class LevelPlan:
    """The levels of one nested lattice and their relaxation times."""

    nesting: Nesting
    taus: tuple[float, ...]
    """τ of each level, coarsest first."""

    @classmethod
    def of(cls, nesting: Nesting, tau: float) -> LevelPlan:
        """The plan of ``nesting`` whose coarsest level relaxes with ``tau``;
        :class:`ConfigurationError` where a coupled level's τ is too near 1."""
        taus = [float(tau)]
        for _ in nesting.cells:
            taus.append(0.5 + 2.0 * (taus[-1] - 0.5))
        if nesting.levels > 1:
            for level, t in enumerate(taus):
                if abs(t - 1.0) < TAU_GAP:
                    raise ConfigurationError(
                        f"level {level} of a {nesting.levels}-level lattice relaxes with "
                        f"τ = {t:.4g}, within {TAU_GAP} of 1, where its stored stress carries "
                        "no strain for the coupling to rescale; change the viscosity, dx or "
                        "dt (τ − ½ doubles on each finer level)"
                    )
        return cls(nesting, tuple(taus))

    @property
    def ratios(self) -> tuple[float, ...]:
        """P of each finer level over P of its parent at the same strain rate."""
        t = self.taus
        return tuple((t[i + 1] - 1.0) / (2.0 * (t[i] - 1.0)) for i in range(len(t) - 1))

    @property
    def strains(self) -> tuple[float, ...]:
        """P over ρS of each finer level at a uniform strain rate S (lattice units of the
        level): 2 c_s² (1 − τ), exact for a uniform shear at any τ. The ghosts' stress takes
        the finer level's own velocities through it (``levels.c``: the strain correction)."""
        return tuple(2.0 / 3.0 * (1.0 - t) for t in self.taus[1:])

    def level_params(self, params: np.ndarray, out: list[np.ndarray]) -> None:
        """Write each level's (B, 12) parameter block into ``out`` from the coarsest one's
        ``params``: the frame acceleration and ω·δt halve from level to level, the far
        field stays, the centre is moved into the level's node coordinates."""
        out[0][...] = params
        for i, lo in enumerate(self.nesting.offsets):
            parent, child = out[i], out[i + 1]
            child[:, 0:3] = 0.5 * parent[:, 0:3]
            child[:, 3:6] = parent[:, 3:6]
            child[:, 6:9] = 0.5 * parent[:, 6:9]
            child[:, 9:12] = 2.0 * (parent[:, 9:12] - lo) + 1.5

    @staticmethod
    def shift(parent: np.ndarray, child: np.ndarray, out: np.ndarray) -> None:
        """The (B, 3) change of the stored velocity v* = u + g/2 from a parent to a child
        (g = −a, the frame's body force per mass, of each level's block) into ``out``."""
        out[...] = 0.5 * (parent[:, 0:3] - child[:, 0:3])

    def weights(self, level: int) -> np.ndarray:
        """(m, m, m) share of the composite volume of each stored node of a level, in
        level-0 cells: 8⁻ˡᵉᵛᵉˡ where the level holds the flow, 0 on its ghost layer and
        under a finer level's block (those nodes only mirror it)."""
        nest = self.nesting
        m = nest.edges[level]
        w = np.full((m, m, m), 0.125**level)
        if level > 0:
            inner = np.zeros((m, m, m), bool)
            inner[1:-1, 1:-1, 1:-1] = True
            w[~inner] = 0.0
        if level + 1 < nest.levels:
            lo, k = nest.offsets[level], nest.cells[level]
            w[lo : lo + k, lo : lo + k, lo : lo + k] = 0.0
        return w

    def composite(self, values: list[np.ndarray]) -> np.ndarray:
        """(B,) integral over the box of a per-node quantity given on every level as
        (B, m, m, m) (float64 sums, in level-0 cells)."""
        return np.asarray(
            sum(
                np.einsum("bxyz,xyz->b", np.asarray(v, np.float64), self.weights(i))
                for i, v in enumerate(values)
            )
        )


class NestedFluid(Fluid):
    """The air on nested lattice levels (``levels`` ≥ 2, ``level_cells`` as for
    :func:`shared.nesting.nest`), whatever the kernels: the order of one step and the host
    side of the levels live here, each backend's kernels behind the hooks at the end.
    ``n``, ``tau`` and the state accessors of :class:`Fluid` are level 0's,
    :meth:`level_state` and :meth:`set_level_state` reach every level.

    One step of a level, from its time t to t + 1 (level 0's step is the fluid's step):

    1. stream–collide the level (its covered nodes too: their results are replaced in 3);
    2. twice, for the finer level's two half steps: fill its ghost layer from this level at
       t and at t + ½ (the mean of this level's states at t and t + 1), the face ghosts'
       stress corrected by the strain of the finer level's own departure from that
       interpolant (at τ near ½ the stress must agree with the strain the finer level's
       links see), then step it;
    3. restrict: fill the finer level's ghosts at t + 1, then set this level's covered
       nodes at t + 1 from the finer level's nodes about them (a filter over four an axis,
       which reaches the ghosts), the stress taken as the mean of the finer level's last
       two half steps: at τ near ½ the stored stress flips sign from one step to the next,
       and the finer level's flip, two to a parent step, would otherwise enter the parent
       as a steady stress (``restrict_stress`` off: the covered nodes take ρ and ρv* only
       and keep the stress of this level's own collision in step 1, which agrees with the
       strain of this level's field as its links see it; docs/studies/refinement.md §2.2);
    4. reflux: the nodes of this level around the block give up, in mass and momentum, what
       the finer level took in through its ghosts over its two half steps, in place of what
       this level's own stream moved into the block (both recorded as the streams run, the
       difference spread over those nodes), so that the composite lattice conserves both.

    The stream of a finer level leaves its ghost layer alone, so its nodes next to the
    ghosts pull what step 2 put there.

    The seed lives on the finest level alone: its cut cells are found on that level's nodes
    (:attr:`wall_edge`, the vertices in its cells, placed by its parameter block, whose
    centre and ω·δt are in its units), the wall rule redoes them after each of its streams
    as on one level, and the positivity limiter acts there only. The size rule
    (``shared.sim.checks.check_fit``) keeps every cut cell and the nodes it pulls from off
    the finest level's ghosts, so no wall meets the interface. The momentum exchange of the
    finest level's 2ᴸ⁻¹ steps within one level-0 step is summed and turned into level-0
    units: momentum scales as δx⁴/δt, a factor 8 a level, and angular momentum (the torque's
    arm in the finer cells) as δx⁵/δt, 16 a level, so :meth:`take_wall_load` returns the
    mean force and torque over the level-0 step in level-0 lattice units, and the body is
    advanced once a level-0 step as on one level (docs/studies/refinement.md §3).

    The scheme's choices can be taken back one by one, for the study that measures what
    each does (docs/studies/refinement.md): ``reflux`` (step 4), ``restriction`` (the
    filter's nodes an axis: 4, cubic, or 2, the children's mean), ``ghost_strain`` (step
    2's correction), ``stress_mean`` (step 3's mean stress) and ``restrict_stress`` (off:
    step 3 leaves the covered nodes the stress of their own collision).
    """

    def __init__(
        self,
        n: int,
        batch: int = 1,
        *,
        reflux: bool = True,
        restriction: int = 4,
        stress_mean: bool = True,
        ghost_strain: bool = True,
        restrict_stress: bool = True,
        **kw: Any,
    ) -> None:
        super().__init__(n, batch, **kw)
        if restriction not in (2, 4):
            raise ConfigurationError(f"restriction order {restriction}: 2 or 4")
        self.reflux = bool(reflux)
        self.restriction = int(restriction)
        self.stress_mean = bool(stress_mean)
        self.ghost_strain = bool(ghost_strain)
        self.restrict_stress = bool(restrict_stress)
        self.plan = LevelPlan.of(self.nesting, self.tau)
        self.level_params = [
            np.zeros((self.batch, PARAMS_WIDTH), np.float32) for _ in range(self.levels)
        ]
        """Each level's (B, 12) parameter block, as the host writes it."""
        couplings = range(self.levels - 1)
        self.shifts = [np.zeros((self.batch, 3), np.float32) for _ in couplings]
        """The v* shift of each coupling from parent to child (the ghosts')."""
        self.unshifts = [np.zeros((self.batch, 3), np.float32) for _ in couplings]
        """The same from child to parent (the restriction's)."""
        self.wall_load = np.zeros((self.batch, 6), np.float64)
        self._cuts: Any = None
        self._make_levels()
        self.set_params(self._host_params)
        self.fill_uniform()

    def set_params(self, params: np.ndarray) -> None:
        self._host_params[...] = params
        self.plan.level_params(self._host_params, self.level_params)
        for i, (shift, unshift) in enumerate(zip(self.shifts, self.unshifts, strict=True)):
            LevelPlan.shift(self.level_params[i], self.level_params[i + 1], shift)
            unshift[...] = -shift
        self._upload_params()

    def fill_uniform(self) -> None:
        """Every level at ρ = 1 and the far field's velocity u: level 0 stores v* = the far
        field, as one level does, and each finer one v* shifted by the change of the half
        step's body force (u = v* − g/2 is the same on every level)."""
        shift = np.zeros((self.batch, 3), np.float32)
        for level in range(self.levels):
            if level > 0:
                shift += self.shifts[level - 1]
            m = self.nesting.edges[level]
            v = (self.level_params[level][:, 3:6] + shift)[:, None, None, None, :]
            self.set_level_state(
                level, np.ones((self.batch, m, m, m)), np.broadcast_to(v, (self.batch, m, m, m, 3))
            )

    # -- the seed on the finest level ---------------------------------------------------
    @property
    def wall_edge(self) -> int:
        return self.nesting.edges[-1]

    @property
    def wall_scale(self) -> int:
        return self.nesting.finest_scale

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
            fine = self._take_fine_load()
            self.wall_load[:, :3] += fine[:, :3] / f**3
            self.wall_load[:, 3:] += fine[:, 3:] / f**4

    def _advance(self, level: int) -> None:
        """One step of ``level`` and, inside it, two of each finer level (class docstring)."""
        finest = level == self.levels - 1
        self._stream(level, self._cuts if finest else None)
        if not finest:
            strain = self.plan.strains[level] if self.ghost_strain else 0.0
            if self.reflux:
                self._exchange(level, 0)
            for theta in (0.0, 0.5):
                self._ghosts(level, theta, strain)
                if self.reflux:
                    self._exchange(level, 1)
                self._advance(level + 1)
            # the restriction's stencil reaches the ghosts: bring them to t + 1 first (step 3)
            self._ghosts(level, 1.0, strain)
            self._restrict(level, 0.5 if self.stress_mean else 0.0, self.restrict_stress)
            if self.reflux:
                self._reflux(level)
        self._swap(level)

    def take_wall_load(self) -> np.ndarray:
        """(B, 6) the mean force and torque of the finest level's walls over the level-0
        steps since the last call, summed over those steps, in level-0 lattice units."""
        load = self.wall_load.copy()
        self.wall_load[...] = 0.0
        return load

    def health(self) -> np.ndarray:
        """(B, 4) over every level's stored nodes (a finer level's ghosts hold its parent's
        values at the same time)."""
        out = self._level_health(0).copy()
        for level in range(1, self.levels):
            h = self._level_health(level)
            out[:, 0] = np.minimum(out[:, 0], h[:, 0])
            out[:, 1:3] = np.maximum(out[:, 1:3], h[:, 1:3])
            out[:, 3] += h[:, 3]
        return out

    def _read(self) -> tuple[np.ndarray, np.ndarray]:
        return self._level_arrays(0)

    def _write(self, m32: np.ndarray, m16: np.ndarray) -> None:
        """Level 0's state; every finer level starts again from its parent's, interpolated
        as its ghosts are."""
        self._set_level_arrays(0, m32, m16)
        for level in range(self.levels - 1):
            self._ghosts(level, 0.0, 0.0, every=True)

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
        its m³ stored nodes (:meth:`LevelPlan.weights` says which hold the flow)."""
        m = self.nesting.edges[level]
        shape = (self.batch, m, m, m)
        m32, m16 = self._level_arrays(level)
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
        m32 = np.empty((4, *shape), np.float32)
        m32[0] = rho
        m32[1:4] = np.moveaxis(np.asarray(velocity, np.float32), -1, 0)
        p = np.zeros((*shape, 6), np.float32) if second is None else second
        scaled = np.moveaxis(np.asarray(p, np.float32) * self.p_scale, -1, 0)
        m16: np.ndarray = np.ascontiguousarray(scaled.astype(self._p_numpy))
        self._set_level_arrays(level, m32.reshape(-1), m16.reshape(-1))

    # -- what the kernels provide -----------------------------------------------------------
    @abstractmethod
    def _make_levels(self) -> None:
        """Allocate every level's two states and the couplings' work (``level_params``,
        ``shifts`` and ``unshifts`` exist, their values not yet)."""

    @abstractmethod
    def _upload_params(self) -> None:
        """Hand ``level_params``, ``shifts`` and ``unshifts`` to the kernels."""

    @abstractmethod
    def _stream(self, level: int, cuts: Any) -> None:
        """Stream–collide ``level`` from its state at t into the one at t + 1 (a finer
        level's ghost layer left alone); with ``cuts`` (the finest level's) redo its cut
        cells by the wall rule and add their load to the finest level's sum."""

    @abstractmethod
    def _ghosts(self, level: int, theta: float, strain: float, every: bool = False) -> None:
        """Fill the ghost layer (``every``: all nodes) of level ``level`` + 1's state at its
        time from level ``level`` at its time t + ``theta``, between its states at t and t + 1
        (the latter read only where ``theta`` > 0); ``strain``: the face ghosts' strain
        correction (:attr:`LevelPlan.strains`; 0: none)."""

    @abstractmethod
    def _restrict(self, level: int, p_mix: float, stress: bool) -> None:
        """Set level ``level``'s covered nodes at t + 1 from level ``level`` + 1's state at
        its time by the filter of :attr:`restriction`, the stress mixed with ``p_mix`` of
        its previous half step's; ``stress`` False: ρ and ρv* only, their stress left as
        this level's stream wrote it."""

    @abstractmethod
    def _exchange(self, level: int, side: int) -> None:
        """Record one side of the exchange across the interface below level ``level``: its
        own stream's (``side`` 0, its state at t) or one half step of the finer level's (1)."""

    @abstractmethod
    def _reflux(self, level: int) -> None:
        """Take the recorded mismatch away from level ``level``'s nodes around the block (its
        state at t + 1), the rounding carried to the next step, and clear the record."""

    @abstractmethod
    def _swap(self, level: int) -> None:
        """Make ``level``'s state at t + 1 its current one."""

    @abstractmethod
    def _take_fine_load(self) -> np.ndarray:
        """(B, 6) float64 the finest level's wall load since the last call, its units; resets."""

    @abstractmethod
    def _level_health(self, level: int) -> np.ndarray:
        """(B, 4) :meth:`Fluid.health` of one level's stored nodes."""

    @abstractmethod
    def _level_arrays(self, level: int) -> tuple[np.ndarray, np.ndarray]:
        """Copies of a level's current (4·N,) float32 and (6·N,) second-order arrays."""

    @abstractmethod
    def _set_level_arrays(self, level: int, m32: np.ndarray, m16: np.ndarray) -> None:
        """Replace a level's current state by these arrays."""
