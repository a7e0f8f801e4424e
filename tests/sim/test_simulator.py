"""The coupled simulator on small grids: rest, drag, symmetry, falling, divergence, repeats."""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InfeasibleDesign, InvalidInput, SimulationDiverged
from shared.schemas import InitialCondition, SimulationSpec, WallRule
from shared.sim import simulate, simulate_batch
from shared.sim.lattice import WALL_RULES
from shared.sim.simulator import RunOptions
from shared.sim.testing import flat_disk, flat_plate, single_wing, twisted_plate
from shared.sim.trajectory import Trajectory


def test_seed_at_rest_without_gravity_stays_put(taichi_cpu: str) -> None:
    spec = SimulationSpec(grid=16, steps=100, gravity=0.0, record_every=20)
    traj = simulate(single_wing(2.5), np.zeros(3), InitialCondition(euler=(0.3, 0.2, 0.1)), spec)
    assert np.abs(traj.velocity).max() < 1e-6  # m/s
    assert np.abs(traj.angular_velocity).max() < 1e-4  # rad/s
    assert np.abs(traj.position).max() < 1e-9  # m


def _held_plate_loads(
    kernels: str, n: int, speed: float, steps: int, wall: WallRule = "bounce_back"
) -> np.ndarray:
    """(steps, 6) force and torque (lattice units) on a broadside square plate held in a
    uniform stream along +z."""
    from shared.sim.backends import make_cut_cells, make_fluid
    from shared.sim.cutcells import Surface
    from shared.sim.simulator import grid_center

    spec = SimulationSpec(grid=n)
    fluid = make_fluid(
        n,
        1,
        kernels=kernels,
        tau=0.5 + 3 * spec.viscosity * spec.dt / spec.dx**2,
        smagorinsky=spec.smagorinsky,
        wall=wall,
    )
    params = np.zeros((1, 12), np.float32)
    params[0, 5] = speed
    params[0, 9:12] = grid_center(n)
    fluid.set_params(params)
    fluid.fill_uniform()
    plate = flat_plate(4.0 / 3.0, 4.0 / 3.0)  # 8 × 8 cells at 3 cells per unit
    verts = plate.vertices * spec.cells_per_unit
    surface = Surface(verts, plate.faces, np.zeros(len(verts)), np.zeros(plate.n_faces))
    cuts = make_cut_cells(n, 1, surface, np.array([64.0]), kernels=kernels)
    cuts.update(np.eye(3)[None], fluid.params)
    loads = []
    for _ in range(steps):
        fluid.step(cuts)
        loads.append(fluid.take_wall_load()[0])
    return np.asarray(loads)


@pytest.fixture(
    scope="module",
    params=[(k, w) for k in ("native", "taichi") for w in WALL_RULES],
    ids=lambda p: "-".join(p),
)
def held_plate(request: pytest.FixtureRequest) -> np.ndarray:
    """Loads on the held plate, from each kernel implementation under each wall rule."""
    kernels, wall = request.param
    if kernels == "taichi":
        request.getfixturevalue("taichi_cpu")
    return _held_plate_loads(kernels, 24, 0.02, 500, wall)


def test_flat_plate_drag_coefficient_is_physical(held_plate: np.ndarray) -> None:
    cd = _drag_coefficient(held_plate)
    # a broadside flat plate at high Reynolds number: Cd ≈ 1.17 unconfined. This one blocks
    # 11 % of a box whose faces hold the far-field velocity 8 cells away (the flow cannot
    # spread sideways nor the wake recover freely), which raises it; docs/fidelity.md gives
    # the converged value (≈ 2.4)
    assert 1.0 < cd < 3.5


def _drag_coefficient(loads: np.ndarray, speed: float = 0.02, area: float = 64.0) -> float:
    """Cd of the held plate from its loads (steps, 6), past the impulsive start."""
    return float(loads[250:, 2].mean() / (0.5 * speed**2 * area))


def test_the_two_wall_rules_hold_the_plate_measurably_apart() -> None:
    """The wall rules differ on the held plate, bounce-back's drag the higher: the gap is
    held to 0.1-0.4, so the test fails if the two rules gave the same wall or swapped
    their order."""
    cd = {
        wall: _drag_coefficient(_held_plate_loads("native", 24, 0.02, 500, wall))
        for wall in WALL_RULES
    }
    gap = cd["bounce_back"] - cd["regularised"]
    assert 0.1 < gap < 0.4, cd


def test_mirror_symmetric_plate_gets_no_lateral_force_or_torque(held_plate: np.ndarray) -> None:
    mean = held_plate[250:].mean(axis=0)
    drag = mean[2]
    assert np.abs(mean[[0, 1]]).max() < 1e-3 * drag
    assert np.abs(mean[3:]).max() < 1e-3 * drag * 4.0  # torques: arm up to the half-width


def test_falling_disk_reaches_a_terminal_velocity_far_below_free_fall(taichi_cpu: str) -> None:
    spec = SimulationSpec(grid=24, steps=1500, seed_mass=5e-5, record_every=50)
    traj = simulate(flat_disk(1.5), np.zeros(3), InitialCondition(), spec)
    vz = traj.velocity[:, 2]
    free_fall = spec.gravity * traj.t[-1]
    assert -vz[-1] < 0.6 * free_fall
    late_accel = (vz[-1] - vz[-6]) / (traj.t[-1] - traj.t[-6])
    assert abs(late_accel) < 0.2 * spec.gravity  # it has (nearly) stopped accelerating
    assert np.abs(traj.angular_velocity).max() < 0.5  # a symmetric disk does not spin up


@pytest.mark.parametrize("wall", WALL_RULES)
def test_spinning_disk_in_still_air_slows_down_and_drags_the_air_along(wall: WallRule) -> None:
    """Sign check of the coupling: friction takes spin from the body and gives it to the air."""
    from shared.sim.masses import mass_model
    from shared.sim.simulator import grid_center

    n = 24
    spec = SimulationSpec(grid=n, steps=400, record_every=50, gravity=0.0, wall=wall)
    disk = flat_disk(2.0)
    spin = mass_model(disk, np.zeros(3), spec).inertia @ np.array([0.0, 0.0, 20.0])
    x, y, _ = np.meshgrid(*[np.arange(n) - grid_center(n)[0]] * 3, indexing="ij")
    air_spin: list[float] = []

    def on_flow(step: int, rho: np.ndarray, vel: np.ndarray, blocked: np.ndarray) -> None:
        air_spin.append(float((rho * (x * vel[..., 1] - y * vel[..., 0])).sum()))

    options = RunOptions(flow_every=200, on_flow=on_flow)
    traj = simulate(
        disk, np.zeros(3), InitialCondition(angular_momentum=tuple(spin)), spec, options=options
    )
    omega = traj.angular_velocity[:, 2]
    assert omega[0] == pytest.approx(20.0)
    assert np.all(np.diff(omega) < 0) and omega[-1] > 0.5 * omega[0]  # slows, never reverses
    assert np.abs(traj.angular_velocity[:, :2]).max() < 1e-3 * omega[0]  # about z only
    assert len(air_spin) == 2 and 0 < air_spin[0] < air_spin[1]  # the air turns the same way


def test_falling_twisted_plates_spin_the_way_their_twist_drives_them() -> None:
    """A pinwheel turns clockwise seen from above (see ``twisted_plate``); its mirror image
    turns the other way at the same rate."""
    spec = SimulationSpec(grid=24, steps=1000, record_every=100)
    twisted, mirrored = simulate_batch(
        [
            (twisted_plate(0.5, 2.0, 0.25), np.zeros(3), InitialCondition()),
            (twisted_plate(0.5, 2.0, -0.25), np.zeros(3), InitialCondition()),
        ],
        spec,
    )
    assert isinstance(twisted, Trajectory) and isinstance(mirrored, Trajectory)
    spin, spin_mirrored = twisted.angular_velocity[:, 2], mirrored.angular_velocity[:, 2]
    assert np.all(np.diff(spin) < 0) and spin[-1] < -0.3  # rad/s after 0.1 s, still spinning up
    np.testing.assert_allclose(spin_mirrored, -spin, atol=0.02 * abs(spin[-1]))


def test_launch_above_the_mach_limit_is_refused(taichi_cpu: str) -> None:
    spec = SimulationSpec(grid=16, steps=10)
    with pytest.raises(InvalidInput, match="Mach limit"):
        simulate(flat_disk(1.0), np.zeros(3), InitialCondition(velocity=(20.0, 0.0, 0.0)), spec)


def test_a_launch_spin_past_the_mach_limit_makes_the_design_infeasible() -> None:
    """The same spin is a fact about the design: the tips' speed is ω·r with ω = I⁻¹L."""
    spec = SimulationSpec(grid=16, steps=10)
    spin = InitialCondition(angular_momentum=(0.0, 0.0, 1e-4))  # ~2500 rad/s, tips ~37 m/s
    with pytest.raises(InfeasibleDesign, match="tip speed") as info:
        simulate(flat_disk(1.0), np.zeros(3), spin, spec)
    assert info.value.reason == "mach"


def test_divergence_is_detected_within_100_steps(taichi_cpu: str) -> None:
    """A featherweight seed (1 µg) is flung about by the air it moves: a runaway body."""
    spec = SimulationSpec(grid=16, steps=400, seed_mass=1e-9, record_every=10)
    with pytest.raises(SimulationDiverged) as info:
        simulate(single_wing(2.5), np.zeros(3), InitialCondition(euler=(0.4, 0.3, 0.0)), spec)
    assert info.value.reason in {"runaway", "mach", "nan", "density"}
    assert info.value.step <= 100


def test_identical_runs_are_identical_and_batch_matches_single(taichi_cpu: str) -> None:
    spec = SimulationSpec(grid=16, steps=60, record_every=10)
    wing, disk = single_wing(2.5), flat_disk(1.2)
    alpha = InitialCondition(euler=(0.2, -0.1, 0.3), velocity=(0.5, 0.0, -0.2))
    first = simulate(wing, np.zeros(3), alpha, spec)
    second = simulate(wing, np.zeros(3), alpha, spec)
    np.testing.assert_array_equal(first.position, second.position)
    np.testing.assert_array_equal(first.rotation, second.rotation)
    batch = simulate_batch(
        [(disk, np.zeros(3), InitialCondition()), (wing, np.zeros(3), alpha)], spec
    )
    together = batch[1]
    assert not isinstance(together, SimulationDiverged)
    np.testing.assert_allclose(together.position, first.position, rtol=1e-6, atol=1e-12)
    assert batch[0].diagnostics["batch"] == 2.0  # type: ignore[union-attr]


def _fly(kernels: str, threads: int | None = None, wall: WallRule = "bounce_back") -> Trajectory:
    spec = SimulationSpec(grid=20, steps=60, record_every=10, wall=wall)
    alpha = InitialCondition(euler=(0.3, 0.2, 0.1), velocity=(0.3, 0.0, -0.5))
    options = RunOptions(kernels=kernels, threads=threads)  # type: ignore[arg-type]
    return simulate(single_wing(2.5), np.zeros(3), alpha, spec, options=options)


@pytest.mark.parametrize("wall", WALL_RULES)
def test_native_and_taichi_kernels_fly_the_same_seed(taichi_cpu: str, wall: WallRule) -> None:
    """The two implementations of one scheme agree to float32 rounding over 60 steps."""
    native, taichi = _fly("native", wall=wall), _fly("taichi", wall=wall)
    scale = np.abs(taichi.velocity).max()
    np.testing.assert_allclose(native.velocity, taichi.velocity, rtol=0, atol=1e-5 * scale)
    spin = np.abs(taichi.angular_velocity).max()
    assert spin > 0.01  # the wing has turned: the wall terms are exercised
    np.testing.assert_allclose(
        native.angular_velocity, taichi.angular_velocity, rtol=0, atol=1e-4 * spin
    )
    assert native.diagnostics["mean_cut_links"] == taichi.diagnostics["mean_cut_links"]


def test_native_kernels_give_the_same_flight_on_any_thread_count() -> None:
    one, two = _fly("native", threads=1), _fly("native", threads=2)
    np.testing.assert_array_equal(one.position, two.position)
    np.testing.assert_array_equal(one.angular_velocity, two.angular_velocity)
