"""The coupled flight simulation: air on a translating grid, the seed's cut cells, 6-DoF.

Per step (docs/architecture.md §1, paper Sec. 6): rebuild the cut links for the seed's
current orientation (on the finest of nested levels, docs/studies/refinement.md §3);
stream–collide the air with the frame's body force −ρa and the far field at −v_seed; turn
the momentum exchange into force and torque; advance the rigid body (the linear
acceleration goes to the air next step as the frame's inertial force, the rotation is
resolved on the grid). The seed's centre of mass stays at the grid centre.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from shared.errors import SimulationDiverged
from shared.nesting import cells_diagnostics, center_of
from shared.schemas import InitialCondition, SimulationSpec
from shared.shapes.mesh import TriangleMesh
from shared.sim.backends import Kernels, SimulatorBackend, select_backend
from shared.sim.checks import (
    DEFAULT_LIMITS,
    DivergenceLimits,
    check_body,
    check_fit,
    check_lattice,
    check_launch,
    fit_level_cells,
)
from shared.sim.lattice import Storage
from shared.sim.masses import mass_model
from shared.sim.rigid import Bodies, BodyState, MassModel, advance, euler_matrix
from shared.sim.trajectory import Trajectory
from shared.sim.units import LatticeUnits

if TYPE_CHECKING:
    from shared.sim.flow_output import FlowFrame

Progress = Callable[[int, int], None]
"""Called as progress(steps_done, steps_total) every ``record_every`` steps."""

DEFAULT_STORAGE: Storage = "mixed16"
"""Lattice storage of production runs: 56 bytes a cell (see ``shared.sim.lattice``)."""


class FlightItem(NamedTuple):
    """One simulation of a batch: the seed mesh (template units), its nut (3,) and α; and
    its leading-edge vein, (k,) int vertex indices, where it has one (see
    ``SimulationSpec.vein_fraction``)."""

    mesh: TriangleMesh
    nut: np.ndarray
    initial: InitialCondition
    vein: np.ndarray | None = None


@dataclass(frozen=True)
class RunOptions:
    """How to run (not what to simulate): threads, storage, checks, flow output."""

    threads: int | None = None
    """CPU threads (Taichi and the native kernels); None: all cores."""
    kernels: Kernels | SimulatorBackend = "auto"
    """The simulator backend (:mod:`shared.sim.backends`): ``auto``, a name (``native`` C on
    the CPU, ``taichi``), or a backend object with its own options."""
    storage: Storage = DEFAULT_STORAGE
    limits: DivergenceLimits = DEFAULT_LIMITS
    flow_every: int = 0
    """Call ``on_flow`` every this many steps (0: never)."""
    on_flow: Callable[[int, np.ndarray, np.ndarray, np.ndarray], None] | None = None
    """on_flow(step, density (n,n,n), velocity (n,n,n,3) m/s world frame, blocked (n,n,n)
    bool) of the first simulation of the batch."""
    on_level_flow: Callable[[int, list[FlowFrame]], None] | None = None
    """on_level_flow(step, frames): on nested levels, at the steps of ``on_flow``, a frame
    of each finer level of the first simulation (:class:`shared.sim.flow_output.FlowFrame`,
    coarsest first)."""


def grid_center(n: int) -> np.ndarray:
    """(3,) where the centre of mass sits, in grid coordinates: the domain's centre for an
    even n, half a cell past it for an odd n, so that planes through the centre of mass run
    between lattice nodes (a flat seed never has nodes on its surface at release)."""
    return np.full(3, center_of(n))


def simulate(
    mesh: TriangleMesh,
    nut: np.ndarray,
    initial: InitialCondition,
    spec: SimulationSpec,
    progress: Progress | None = None,
    options: RunOptions | None = None,
    vein: np.ndarray | None = None,
) -> Trajectory:
    """Simulate one flight; raises :class:`SimulationDiverged` (reason, step) on blow-up and
    :class:`InfeasibleDesign` for a seed too big for the lattice or spun past its Mach limit.

    ``mesh`` is in template units (scaled by ``spec.cells_per_unit`` cells per unit), ``nut``
    (3,) the nut position in the same units, ``vein`` as in :class:`FlightItem`.
    Deterministic for the same inputs, arch and thread count.
    """
    item = FlightItem(mesh, np.asarray(nut), initial, vein)
    result = simulate_batch([item], spec, progress, options)[0]
    if isinstance(result, SimulationDiverged):
        raise result
    return result


def simulate_batch(
    items: Sequence[FlightItem | tuple[TriangleMesh, np.ndarray, InitialCondition]],
    spec: SimulationSpec,
    progress: Progress | None = None,
    options: RunOptions | None = None,
) -> list[Trajectory | SimulationDiverged]:
    """Simulate B flights (shared spec) with the same kernels, one launch per stage.

    Returns one entry per item: its Trajectory, or the SimulationDiverged that stopped it
    (the others go on). Before anything runs, the whole batch is refused for a seed that
    does not fit the lattice (:class:`InfeasibleDesign`, see ``checks.check_fit``), a launch
    above the Mach limit (:class:`InvalidInput`) or a spin that takes a seed's tips past it
    (:class:`InfeasibleDesign`).
    """
    opts = options or RunOptions()
    flights = [FlightItem(*it) for it in items]
    if not flights:
        return []
    backend = select_backend(opts.kernels, spec.arch, opts.threads)
    run = _BatchRun(flights, spec, opts, backend)
    return run.run(progress)


class _BatchRun:
    """State of one batched run; the host side of every step lives here."""

    def __init__(
        self,
        flights: list[FlightItem],
        spec: SimulationSpec,
        opts: RunOptions,
        backend: SimulatorBackend,
    ) -> None:
        from shared.sim.cutcells import Surface
        from shared.sim.fluid import PARAMS_WIDTH

        self.spec, self.opts = spec, opts
        self.units = LatticeUnits.from_spec(spec)
        self.batch, self.n = len(flights), spec.grid
        self.models: list[MassModel] = [mass_model(f.mesh, f.nut, spec, f.vein) for f in flights]
        self.inertia = Bodies.of(self.models)
        self.radius = np.array([m.radius for m in self.models])
        # all B bodies stacked: the host side of a step is a few array operations
        self.bodies = BodyState(
            np.zeros((self.batch, 3)),
            np.array([f.initial.velocity for f in flights], np.float64),
            np.stack([euler_matrix(f.initial.euler) for f in flights]),
            np.array([f.initial.angular_momentum for f in flights], np.float64),
        )
        self.omega = self.bodies.angular_velocity(self.inertia)
        for b, f in enumerate(flights):
            check_fit(self.radius[b], spec)
            check_launch(f.initial, spec, self.radius[b], self.omega[b])
        # level_cells fit: the fewest that hold the batch's largest seed, from here on
        self.spec = spec = fit_level_cells(float(self.radius.max()), spec)
        self.center = grid_center(self.n)
        self.params = np.zeros((self.batch, PARAMS_WIDTH), np.float32)
        self.accel = np.zeros((self.batch, 3))
        self.prev_load = np.zeros((self.batch, 6))
        self.alive = np.ones(self.batch, bool)
        self._fill_params()
        self.backend = backend
        self.fluid = backend.make_fluid(
            self.n,
            self.batch,
            tau=self.units.tau(spec.viscosity),
            storage=opts.storage,
            smagorinsky=spec.smagorinsky,
            positivity=spec.positivity,
            wall=spec.wall,
            levels=spec.levels,
            level_cells=None if spec.level_cells == "fit" else spec.level_cells,
        )
        self.fluid.set_params(self.params)
        self.fluid.fill_uniform()
        # the seed's walls live on the level the fluid names (the finest of nested levels):
        # its vertices in that level's cells
        scale = self.fluid.wall_scale
        verts, faces, vb, fb, areas = [], [], [], [], []
        offset = 0
        for b, (f, model) in enumerate(zip(flights, self.models, strict=True)):
            v = model.vertices * (scale / spec.dx)
            verts.append(v)
            faces.append(np.asarray(f.mesh.faces) + offset)
            vb.append(np.full(len(v), b))
            fb.append(np.full(len(f.mesh.faces), b))
            areas.append(f.mesh.area() * (spec.cells_per_unit * scale) ** 2)
            offset += len(v)
        surface = Surface(
            np.concatenate(verts), np.concatenate(faces), np.concatenate(vb), np.concatenate(fb)
        )
        self.cuts = backend.make_cut_cells(
            self.fluid.wall_edge, self.batch, surface, np.asarray(areas)
        )
        self.errors: list[SimulationDiverged | None] = [None] * self.batch
        self.max_mach = np.zeros(self.batch)
        self.cut_links = 0

    def _fill_params(self) -> None:
        """Per-simulation block: frame acceleration, far field, ω, centre (lattice units);
        a stopped simulation gets still air."""
        u, live = self.units, self.alive[:, None]
        self.params[:, 0:3] = np.where(live, self.accel / u.acceleration, 0.0)
        self.params[:, 3:6] = np.where(live, -self.bodies.velocity / u.velocity, 0.0)
        self.params[:, 6:9] = np.where(live, self.omega * u.dt, 0.0)
        self.params[:, 9:12] = self.center

    def _advance_bodies(self, load: np.ndarray, step: int) -> None:
        """One rigid-body step of every live seed under its load (lattice units)."""
        spec, u, bodies = self.spec, self.units, self.bodies
        before = (bodies.position, bodies.velocity, bodies.rotation, bodies.angular_momentum)
        accel = advance(
            bodies,
            self.inertia,
            load[:, :3] * u.force,
            load[:, 3:] * u.torque,
            spec.gravity,
            spec.dt,
        )
        if not self.alive.all():  # stopped seeds stay where they stopped
            keep = ~self.alive
            for new, old in zip(
                (bodies.position, bodies.velocity, bodies.rotation, bodies.angular_momentum),
                before,
                strict=True,
            ):
                new[keep] = old[keep]
            accel[keep] = 0.0
        self.accel = accel
        self.omega = bodies.angular_velocity(self.inertia)
        for b in (int(i) for i in np.flatnonzero(self.alive)):
            err = check_body(
                bodies.velocity[b],
                self.omega[b],
                bodies.rotation[b],
                self.radius[b],
                step,
                spec,
                self.opts.limits,
            )
            if err is not None:
                self._kill(b, err)

    def run(self, progress: Progress | None) -> list[Trajectory | SimulationDiverged]:
        spec = self.spec
        steps, every = spec.steps, spec.record_every
        records: list[list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]] = [
            [] for _ in range(self.batch)
        ]
        self._record(records, 0)
        start = time.perf_counter()
        for step in range(1, steps + 1):
            self.cuts.update(self.bodies.rotation, self.fluid.wall_params)
            self.cut_links += self.cuts.n_links
            self.fluid.step(self.cuts)
            raw = self.fluid.take_wall_load()
            # the average of two steps: at τ ≈ 0.5 the non-equilibrium moments next to the
            # wall flip sign every step, and that odd-even mode must not drive the body
            load = 0.5 * (raw + self.prev_load) if step > 1 else raw
            self.prev_load = raw
            self._advance_bodies(load, step)
            if step % self.opts.limits.check_every == 0 or step == steps:
                self._check_lattice(step)
            self._fill_params()
            self.fluid.set_params(self.params)
            if step % every == 0 or step == steps:
                self._record(records, step)
                if progress is not None:
                    progress(step, steps)
            if (
                self.opts.on_flow is not None
                and self.opts.flow_every
                and (step % self.opts.flow_every == 0 or step == steps)
            ):
                self._emit_flow(step)
            if not self.alive.any():
                break
        wall = time.perf_counter() - start
        done = step
        results: list[Trajectory | SimulationDiverged] = []
        for b in range(self.batch):
            err = self.errors[b]
            if err is not None:
                results.append(err)
                continue
            t, pos, rot, vel, omg = (np.array(x) for x in zip(*records[b], strict=True))
            diag = {
                "steps": float(done),
                "max_mach": float(self.max_mach[b]),
                "wall_seconds": wall,
                "mlups": self.batch * self.fluid.nesting.updates_per_step * done / wall / 1e6,
                "batch": float(self.batch),
                "mean_cut_links": self.cut_links / max(done, 1) / self.batch,
            }
            # the finer levels' blocks: the finest (the seed's) and each level's
            diag |= cells_diagnostics(self.fluid.nesting.cells)
            results.append(Trajectory(t, pos, rot, vel, omg, diag, self.models[b]))
        return results

    def _record(
        self,
        records: list[list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]],
        step: int,
    ) -> None:
        bodies = self.bodies
        for b in (int(i) for i in np.flatnonzero(self.alive)):
            records[b].append(
                (
                    step * self.spec.dt,
                    bodies.position[b].copy(),
                    bodies.rotation[b].copy(),
                    bodies.velocity[b].copy(),
                    self.omega[b].copy(),
                )
            )

    def _check_lattice(self, step: int) -> None:
        health = self.fluid.health()
        for b in (int(i) for i in np.flatnonzero(self.alive)):
            mach = float(np.sqrt(max(health[b, 2], 0.0)) * np.sqrt(3.0))
            self.max_mach[b] = max(self.max_mach[b], mach)
            err = check_lattice(health[b], step, self.spec.mach_limit, self.opts.limits)
            if err is not None:
                self._kill(b, err)

    def _kill(self, b: int, err: SimulationDiverged) -> None:
        """Stop simulation b: keep its error, freeze its body, calm its air."""
        self.errors[b] = err
        self.alive[b] = False
        self.accel[b] = 0.0
        if not self.alive.any():
            return
        self.fluid.calm(b)

    def _emit_flow(self, step: int) -> None:
        assert self.opts.on_flow is not None
        rho, vel = self.fluid.macroscopic()
        world = (
            vel[0].astype(np.float64) * self.units.velocity
            + self.bodies.velocity[0][None, None, None, :]
        )
        self.opts.on_flow(step, rho[0], world, self._blocked())
        if self.opts.on_level_flow is not None and self.fluid.nesting.levels > 1:
            self.opts.on_level_flow(step, self._finer_frames())

    def _finer_frames(self) -> list[FlowFrame]:
        """Each finer level of the first simulation as a frame: its v* brought back to level
        0's (less the shifts of the couplings above it), then as ``on_flow``'s velocity."""
        from shared.sim.flow_output import FlowFrame
        from shared.sim.levels import NestedFluid

        fluid, nesting = self.fluid, self.fluid.nesting
        assert isinstance(fluid, NestedFluid)
        finest = nesting.levels - 1
        cut = np.nonzero(self.cuts.blocked_mask()[0] != 0)
        shift = np.zeros(3)
        frames = []
        for level in range(1, nesting.levels):
            shift += fluid.shifts[level - 1][0]
            rho, v, _ = fluid.level_state(level)
            world = (v[0] - shift) * self.units.velocity + self.bodies.velocity[0]
            blocked = np.zeros(rho.shape[1:], bool)
            blocked[tuple(nesting.to_level(finest, i, level) for i in cut)] = True
            frames.append(
                FlowFrame(
                    level=level,
                    density=rho[0],
                    velocity=world,
                    blocked=blocked,
                    holds=fluid.plan.weights(level) > 0,
                    origin=np.full(3, nesting.origin(level) * self.spec.dx),
                    spacing=self.spec.dx * 0.5**level,
                )
            )
        return frames

    def _blocked(self) -> np.ndarray:
        """(n, n, n) bool of the first simulation: the grid's cells holding a cut cell of
        the level the walls live on (on nested levels, a cell any of whose finest nodes
        does)."""
        mask = self.cuts.blocked_mask()[0] != 0
        nesting = self.fluid.nesting
        if nesting.levels == 1:
            return mask
        out = np.zeros((self.n,) * 3, bool)
        out[tuple(nesting.to_grid(nesting.levels - 1, i) for i in np.nonzero(mask))] = True
        return out
