"""The seed on the finest of nested levels (docs/studies/refinement.md §3), native kernels:
the held plate's drag and a free flight against the uniform lattice of the finest
spacing, the size rule, and what is refused. The cases are those of
``docs/data/refinement/seed.py`` (``shared.sim.testing``), whose JSON holds the numbers quoted here."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from shared.errors import ConfigurationError, InfeasibleDesign
from shared.schemas import InitialCondition, SimulationSpec
from shared.shapes.mesh_io import save_mesh
from shared.sim.checks import FIT_MARGIN_CELLS, check_fit, fewest_level_cells, fit_level_cells
from shared.sim.masses import mass_model
from shared.sim.simulator import RunOptions, simulate
from shared.sim.testing import (
    LEVELS_FLIGHT,
    LEVELS_SMALL_PLATE,
    LEVELS_SPHERE,
    LEVELS_TINY_PLATE,
    flat_disk,
    flat_plate,
)

pytestmark = pytest.mark.usefixtures("native_kernels")

FLIGHT_TAU = 0.50018
"""τ of the flights' air (dx 5 mm, dt 0.1 ms)."""


# -- the held plate ---------------------------------------------------------------------
def test_a_held_plate_at_two_levels_drags_as_on_the_uniform_fine_lattice() -> None:
    """A plate of 4 × 4 level-0 cells, 1.5 cells off the centre of mass, broadside to a
    stream of 0.02 on 20³, its walls on a finer level over 14³ nodes: Cd within 1 % of the
    uniform lattice of the finer spacing (40³, two steps a step), and the drag's arm about
    the centre of mass (the torque about y over the drag) within 1 % of the 1.5 cells.
    Measured (seed.json): Cd 1.0034 of the uniform fine lattice's, the arm 1.5005 on both;
    the uniform 20³ lattice, too coarse for the plate, gives 1.54 of the drag. A force left
    in the finer level's units (8 times too large) or a torque's arm in its cells (twice
    too long) fails by far."""
    plate = LEVELS_SMALL_PLATE
    nested, load = plate.drag(FLIGHT_TAU, levels=2, level_cells=plate.level_cells)
    fine, _ = plate.drag(FLIGHT_TAU, factor=2)
    assert nested / fine == pytest.approx(1.0, abs=0.01), (nested, fine)
    arm = -load[4] / load[2]
    assert arm == pytest.approx(plate.offset * plate.cells, rel=0.01)
    assert np.abs(load[[0, 1, 3, 5]]).max() < 1e-3 * load[2]  # mirror-symmetric in y


@pytest.mark.long
def test_a_held_plate_at_three_levels_drags_as_on_the_uniform_lattice_four_times_finer() -> None:
    """The 2 × 2-cell plate, 1.5 cells off the centre of mass, on 22³ with two finer levels
    of 16 cells (the finest a quarter of the spacing): Cd within 1 % of the uniform 88³
    lattice's (four steps a step), the arm within 1 % of 1.5 cells. Measured (seed.json):
    1.0023 of it, the arm 1.5006; two levels give 1.19 of it and the uniform 22³ lattice
    2.6. Load conversions of the two levels' factors (64 and 256) that were right for 2
    levels only would fail it four times over."""
    plate = LEVELS_TINY_PLATE
    nested, load = plate.drag(FLIGHT_TAU, levels=3, level_cells=plate.level_cells)
    fine, _ = plate.drag(FLIGHT_TAU, factor=4)
    assert nested / fine == pytest.approx(1.0, abs=0.01), (nested, fine)
    assert -load[4] / load[2] == pytest.approx(plate.offset * plate.cells, rel=0.01)


def test_a_held_sphere_at_two_levels_drags_as_on_the_uniform_fine_lattice() -> None:
    """A closed sphere 3 level-0 cells across in a stream of 0.02 on 20³, its walls on a
    finer level over 14³ nodes: Cd within 3 % of the uniform lattice of the finer spacing
    (40³, two steps a step), and no side force or torque. Measured (seed.json): Cd 1.4925
    against 1.4906, 1.0013 of it; the uniform 20³ lattice, on which the sphere is a few
    staircase cells, gives 2.542, 1.71 of it."""
    sphere = LEVELS_SPHERE
    nested, load = sphere.drag(FLIGHT_TAU, levels=2, level_cells=sphere.level_cells)
    fine, _ = sphere.drag(FLIGHT_TAU, factor=2)
    assert nested / fine == pytest.approx(1.0, abs=0.03), (nested, fine)
    assert np.abs(load[[0, 1, 3, 4, 5]]).max() < 1e-3 * load[2]


# -- a free flight ----------------------------------------------------------------------
def _flight(name: str) -> Any:
    mesh, nut = LEVELS_FLIGHT.seed()
    spec = LEVELS_FLIGHT.specs()[name]
    initial = InitialCondition(euler=LEVELS_FLIGHT.euler)
    return simulate(mesh, nut, initial, spec, options=RunOptions(kernels="native"))


@pytest.mark.slow
def test_the_built_in_wing_falls_at_two_levels_as_on_the_uniform_fine_lattice() -> None:
    """The built-in single wing (1.5 cells a unit, 5·10⁻⁵ kg) released from rest on 20³ with
    a finer level over 14³ nodes, 400 level-0 steps (40 ms): it falls, without diverging
    (simulate raises), its drop is within 1 % of the same flight at one level on the
    uniform lattice of the finer spacing (39³, 800 steps), and its angular velocity within
    2 % of that flight's (the norm of the difference over the norm). Measured (seed.json):
    1.0017 of the drop and 0.16 % off the spin; the uniform 20³ lattice drops 0.952 of it,
    free fall 1.198, and its spin is 77 % off."""
    nested, fine = _flight("nested"), _flight("uniform_fine")
    assert np.array_equal(nested.t, fine.t)
    z, vz = nested.position[:, 2], nested.velocity[:, 2]
    assert np.all(np.diff(z) < 0) and vz[-1] < 0  # it falls, and keeps falling
    drop, fine_drop = -z[-1], -fine.position[-1, 2]
    assert drop / fine_drop == pytest.approx(1.0, abs=0.01), (drop, fine_drop)
    assert vz[-1] / fine.velocity[-1, 2] == pytest.approx(1.0, abs=0.01)
    assert drop < 0.95 * 0.5 * 9.8 * nested.t[-1] ** 2  # the air holds it back
    assert np.abs(nested.position[-1, :2]).max() < 0.1 * drop
    spin, fine_spin = nested.angular_velocity[-1], fine.angular_velocity[-1]
    assert np.linalg.norm(spin - fine_spin) < 0.02 * np.linalg.norm(fine_spin), (spin, fine_spin)


@pytest.mark.long
def test_seed30_flies_at_two_levels_as_on_the_uniform_lattice_twice_as_fine(
    seeds_dir: Path,
) -> None:
    """natural5000's seed30 under the `paper` masses, 0.3 s released level from rest, on
    41³ with one finer level (24 level cells, the fewest that hold it) and on uniform 81³:
    descent and mean |ω_z| over the last 30 % within 5 %, as the project asks; uniform 41³
    is 6 % and 45 % off (docs/data/refinement/flights.json: 1.0007 and 0.9975 at 0.3 s,
    1.0014 and 1.0054 over 0.8 s; refinement.md §3.5). About 2 CPU minutes."""
    from shared.schemas import ShapeWeights
    from shared.shapes.library import load_library
    from shared.shapes.seed import shoot_seed
    from shared.sim.motion import tail_motion

    seed = shoot_seed(
        load_library("natural5000", [seeds_dir]), ShapeWeights(weights={"seed30": 1.0})
    )
    spec = SimulationSpec(mass_model="paper", steps=3000, record_every=100)
    nested = spec.model_copy(update={"levels": 2, "level_cells": 24})
    options = RunOptions(threads=1, kernels="native")
    motions = {
        name: tail_motion(simulate(seed.mesh, seed.nut, InitialCondition(), s, options=options))
        for name, s in (("nested", nested), ("fine", spec.refined(2)))
    }
    for figure in ("descent_speed", "spin_rate"):
        ratio = getattr(motions["nested"], figure) / getattr(motions["fine"], figure)
        assert abs(ratio - 1) <= 0.05, (figure, ratio)
    assert motions["nested"].spin_rate > 5.0  # a seed that has started to spin, not a fall


def test_the_nut_is_counted_in_cells_of_the_finest_level() -> None:
    """The nut's sphere is NUT_RADIUS_CELLS cells of the level the seed's walls are on, so a
    nested flight and the one-level flight on the uniform lattice of the finest spacing fly
    the same body; the level-0 lattice's nut is larger (the wing's inertia about y by 45 %)."""
    mesh, nut = LEVELS_FLIGHT.seed()
    specs = LEVELS_FLIGHT.specs()
    inertia = {name: mass_model(mesh, nut, spec).inertia for name, spec in specs.items()}
    assert np.allclose(inertia["nested"], inertia["uniform_fine"], rtol=1e-9, atol=0.0)
    assert inertia["uniform_coarse"][1, 1] > 1.4 * inertia["nested"][1, 1]


# -- the size rule and the refusals -------------------------------------------------------
def _wing_radius_cells(spec: SimulationSpec) -> float:
    mesh, nut = LEVELS_FLIGHT.seed()
    return float(mass_model(mesh, nut, spec).radius / spec.dx)


def test_a_seed_too_big_for_the_finest_level_is_refused_with_the_numbers() -> None:
    """The flight's wing reaches 4.85 level-0 cells from its centre of mass: a finer block
    of 14 cells (7 to its faces, 5 with the margin) holds it, one of 12 (6, 4) does not,
    and the refusal names both sizes and the level_cells that would do."""
    spec = SimulationSpec(
        grid=20, cells_per_unit=LEVELS_FLIGHT.cells_per_unit, levels=2, level_cells=14
    )
    radius = _wing_radius_cells(spec)
    assert 6 - FIT_MARGIN_CELLS < radius <= 7 - FIT_MARGIN_CELLS
    check_fit(radius * spec.dx, spec)  # fits
    small = spec.model_copy(update={"level_cells": 12})
    with pytest.raises(InfeasibleDesign) as refused:
        check_fit(radius * spec.dx, small)
    text = str(refused.value)
    assert refused.value.reason == "size"
    assert f"reaches {radius:.1f} cells" in text and "finest of 2 levels" in text
    assert "block of 12 cells" in text and "leaves 4.0" in text
    assert "level_cells of at least 14" in text
    mesh, nut = LEVELS_FLIGHT.seed()
    with pytest.raises(InfeasibleDesign, match="finest of 2 levels"):
        simulate(mesh, nut, InitialCondition(), small.model_copy(update={"steps": 1}))


def test_level_cells_fit_is_the_fewest_the_size_rule_takes() -> None:
    """fit gives the block the refusal names: the wing (4.85 level-0 cells) needs 14 at 2
    levels (7 cells to the faces, 5 with the margin) and 24 cells of level 1 at 3 (6
    level-0 cells, 5 with the margin of 2 level-1 cells); the block before it refuses the
    wing, the fitted one holds it, and a ball exactly at a block's room takes that block."""
    spec = SimulationSpec(
        grid=20, cells_per_unit=LEVELS_FLIGHT.cells_per_unit, levels=2, level_cells="fit"
    )
    radius = _wing_radius_cells(spec)
    fitted = fit_level_cells(radius * spec.dx, spec)
    assert fitted.level_cells == fewest_level_cells(radius, 2) == 14
    assert fewest_level_cells(radius, 3) == 24
    check_fit(radius * spec.dx, fitted)
    with pytest.raises(InfeasibleDesign, match="level_cells of at least 14"):
        check_fit(radius * spec.dx, fitted.model_copy(update={"level_cells": 12}))
    assert fewest_level_cells(5.0, 2) == 14 and fewest_level_cells(5.0 + 1e-6, 2) == 16
    assert fewest_level_cells(2.5, 3) == 14  # 3.5 level-0 cells to the faces, 2.5 past 1
    assert fit_level_cells(0.01, spec.model_copy(update={"levels": 1})).level_cells is None
    assert fit_level_cells(0.01, fitted) is fitted  # a number stays


def test_a_spec_fitting_level_cells_validates_costs_and_refines() -> None:
    """fit keeps to the spec through refinement (the seed's cells double with the grid's),
    costs the most the grid takes (the limits' bound), and a grid that takes no block of 4
    cells, the least fit gives, is refused as it is for a number."""
    spec = SimulationSpec(grid=20, levels=2, level_cells="fit")
    assert spec.refined(2).level_cells == "fit"
    assert spec.cost == SimulationSpec(grid=20, levels=2, level_cells=14).cost
    assert SimulationSpec.model_validate_json(spec.model_dump_json()) == spec
    with pytest.raises(ValueError, match="level 1 of 4 cells does not fit the 9³ grid"):
        SimulationSpec(grid=9, levels=2, level_cells="fit")
    with pytest.raises(ValueError):
        SimulationSpec.model_validate({"grid": 20, "levels": 2, "level_cells": "half"})


def test_a_flight_fitting_level_cells_flies_as_with_that_number() -> None:
    """The wing with fit flies the block of 14 and the trajectory of level_cells 14, and
    says so in its diagnostics; a seed no block of the grid holds is refused with the
    numbers before anything is built."""
    mesh, nut = LEVELS_FLIGHT.seed()
    nested = LEVELS_FLIGHT.specs()["nested"].model_copy(update={"steps": 8, "record_every": 4})
    fit = nested.model_copy(update={"level_cells": "fit"})
    options = RunOptions(kernels="native", threads=1)
    a = simulate(mesh, nut, InitialCondition(), nested, options=options)
    b = simulate(mesh, nut, InitialCondition(), fit, options=options)
    assert a.diagnostics["level_cells"] == b.diagnostics["level_cells"] == 14
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.angular_velocity, b.angular_velocity)
    big = fit.model_copy(update={"cells_per_unit": 2.0})  # 6.5 cells: needs 18, 20³ takes 14
    with pytest.raises(InfeasibleDesign) as refused:
        simulate(mesh, nut, InitialCondition(), big, options=options)
    text = str(refused.value)
    assert refused.value.reason == "size" and "at any level_cells" in text
    assert "at least 18" in text and "at most 14" in text


def test_the_finest_level_keeps_the_cut_cells_off_its_ghosts_at_any_orientation() -> None:
    """The grid travels with the centre of mass and the block is centred on it, so the size
    rule at launch holds for the whole flight: at any orientation every cut cell of the
    wing that just fits, and every node it pulls from, is one of the finest level's own."""
    from scipy.spatial.transform import Rotation

    from shared.sim.backends import make_cut_cells, make_fluid
    from shared.sim.cutcells import Surface
    from shared.sim.fluid import PARAMS_WIDTH

    spec = SimulationSpec(
        grid=20, cells_per_unit=LEVELS_FLIGHT.cells_per_unit, levels=2, level_cells=14
    )
    mesh, nut = LEVELS_FLIGHT.seed()
    model = mass_model(mesh, nut, spec)
    fluid = make_fluid(20, 1, kernels="native", tau=FLIGHT_TAU, levels=2, level_cells=14)
    params = np.zeros((1, PARAMS_WIDTH), np.float32)
    params[0, 9:12] = 9.5
    fluid.set_params(params)
    verts = model.vertices * (fluid.wall_scale / spec.dx)
    surface = Surface(verts, mesh.faces, np.zeros(len(verts)), np.zeros(mesh.n_faces))
    cuts = make_cut_cells(fluid.wall_edge, 1, surface, np.array([400.0]), kernels="native")
    m = fluid.wall_edge
    for rot in Rotation.random(24, random_state=3).as_matrix():
        cuts.update(rot[None], fluid.wall_params)
        cells = cuts.slot_cell[: cuts.n_slots, 1:]
        assert cuts.n_slots > 0
        assert cells.min() >= 2 and cells.max() <= m - 3  # pulls reach 1 … m − 2


def test_cut_cells_of_the_grid_are_refused_by_a_nested_fluid() -> None:
    from shared.sim.backends import make_cut_cells, make_fluid
    from shared.sim.cutcells import Surface

    fluid = make_fluid(16, 1, kernels="native", tau=FLIGHT_TAU, levels=2)
    plate = flat_plate(1.0, 1.0)
    surface = Surface(plate.vertices, plate.faces, np.zeros(len(plate.vertices)), np.zeros(128))
    cuts = make_cut_cells(16, 1, surface, np.array([4.0]), kernels="native")
    with pytest.raises(ConfigurationError, match="belong to its finest level, 18³"):
        fluid.step(cuts)


def test_simulate_takes_levels_and_refuses_fewer_than_one(tmp_path: Path) -> None:
    from cli import _assemble
    from cli.apps import app

    _assemble()
    runner = CliRunner()
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(0.8), mesh)  # 2.4 cells: inside 20³'s default block of 10 (room 3)
    out = tmp_path / "t.npz"
    common = ["simulate", "--mesh", str(mesh), "--grid", "20", "--steps", "4", "--out", str(out)]
    flown = runner.invoke(app, [*common, "--levels", "2", "--kernels", "native", "--json"])
    assert flown.exit_code == 0, flown.output
    payload = json.loads(flown.stdout)
    assert payload["levels"] == 2 and payload["level_cells"] == 10 and payload["steps"] == 4
    assert payload["final_position"][2] < 0
    for bad in ("0", "-1"):
        refused = runner.invoke(app, [*common, "--levels", bad])
        assert refused.exit_code == 2 and "levels" in refused.stderr, refused.output
    small = runner.invoke(app, [*common, "--levels", "2", "--level-cells", "8"])
    assert small.exit_code == 2 and "finest of 2 levels" in small.stderr, small.output


def test_a_nested_flight_writes_level_0_flow_with_the_finest_cut_cells_on_the_grid() -> None:
    """The flow output of a nested flight is level 0's, and its blocked cells are the
    grid's cells holding a cut cell of the finest level: the same cells, within a node, as
    the seed's own cut cells on a one-level grid."""
    blocked: dict[int, np.ndarray] = {}
    disk = flat_disk(0.8)
    for levels in (1, 2):

        def on_flow(step: int, rho: np.ndarray, vel: np.ndarray, mask: np.ndarray) -> None:
            assert rho.shape == vel.shape[:3] == mask.shape == (20, 20, 20)
            blocked[levels] = mask  # noqa: B023  (called within this iteration)

        spec = SimulationSpec(grid=20, steps=2, record_every=1, levels=levels)
        options = RunOptions(kernels="native", flow_every=2, on_flow=on_flow)
        simulate(disk, np.zeros(3), InitialCondition(), spec, options=options)
    one, two = (np.argwhere(blocked[levels]) for levels in (1, 2))
    assert len(one) and len(two)
    assert np.abs(two - 9.5).max() <= 4  # the disk's 2.4 cells about the centre, and a node
    assert set(map(tuple, one)) <= set(map(tuple, two))


def test_a_nested_flight_writes_each_finer_level_where_it_sits(tmp_path: Path) -> None:
    """``--vtk`` of a nested flight: beside level 0's frame one of each finer level, its
    nodes placed and spaced as the nesting puts them, its cut cells those of the finest
    level, the same air (at rest where the seed is released from rest, far from it) and the
    nodes that hold the flow marked."""
    from shared.sim.flow_output import FlowFrame, FlowWriter

    frames: list[FlowFrame] = []
    writer = FlowWriter(tmp_path, 0.005, png=True)

    def keep(step: int, got: list[FlowFrame]) -> None:
        frames[:] = got
        writer.finer(step, got)

    spec = SimulationSpec(grid=20, steps=4, record_every=2, levels=3, level_cells="fit")
    options = RunOptions(kernels="native", flow_every=4, on_flow=writer, on_level_flow=keep)
    traj = simulate(flat_disk(0.8), np.zeros(3), InitialCondition(), spec, options=options)
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == [
        "flow_0000004.png",
        "flow_0000004.vti",
        "flow_0000004_L1.vti",
        "flow_0000004_L2.png",
        "flow_0000004_L2.vti",
    ], names
    from shared.nesting import flown_cells
    from shared.nesting import nest as make_nesting

    nesting = make_nesting(20, 3, flown_cells(traj.diagnostics))
    assert [f.level for f in frames] == [1, 2]
    for f in frames:
        m = nesting.edges[f.level]
        assert f.density.shape == f.blocked.shape == f.holds.shape == (m, m, m)
        assert f.spacing == pytest.approx(0.005 * 0.5**f.level)
        np.testing.assert_allclose(f.origin, nesting.origin(f.level) * 0.005)
        assert not f.holds[0].any() and f.holds[1:-1, 1:-1, 1:-1].any()
        np.testing.assert_allclose(f.density, 1.0, atol=0.05)
        assert np.isfinite(f.velocity).all() and np.abs(f.velocity).max() < 0.1  # m/s
    finest = frames[-1]
    assert finest.blocked.any() and not frames[0].holds[finest.blocked.shape[0] // 2].all()
    # the disk's cut cells on level 1 are where the finest level's fall, mapped a level up
    cut = np.argwhere(finest.blocked)
    mapped = {tuple(nesting.to_level(2, c, 1)) for c in cut}
    assert mapped == set(map(tuple, np.argwhere(frames[0].blocked)))
    text = (tmp_path / "flow_0000004_L2.vti").read_bytes()
    assert b'Name="flow"' in text and f'Spacing="{0.005 * 0.25}'.encode() in text


def test_calming_one_simulation_of_a_nested_batch_leaves_the_other() -> None:
    """A stopped simulation's air is calmed on every level; the others' levels stay as they
    were (starting them again from level 0 would lose what the finer levels resolve)."""
    from shared.sim.backends import make_fluid
    from shared.sim.testing import taylor_green

    fluid = make_fluid(12, 2, kernels="native", tau=0.56, levels=2, periodic=True)
    for level in range(2):
        u = taylor_green(np.asarray(fluid.nesting.coordinates(level)), 12, 0.02)
        fluid.set_level_state(level, np.ones((2, *u.shape[:-1])), np.stack([u, u]))
    for _ in range(3):
        fluid.step()
    before = [fluid.level_state(level) for level in range(2)]
    fluid.calm(0)
    for level in range(2):
        rho, v, p = fluid.level_state(level)
        assert np.all(rho[0] == 1.0) and np.all(v[0] == 0.0) and np.all(p[0] == 0.0)
        for now, was in zip((rho, v, p), before[level], strict=True):
            assert np.array_equal(now[1], was[1])
        assert np.abs(before[level][1][0]).max() > 1e-3  # there was flow to calm


def test_nested_flights_in_a_batch_fly_as_alone_on_any_thread_count() -> None:
    """Two seeds in one batch at 2 levels fly as each does alone, and one flight is the same
    to the bit on 1 and 2 threads (the walls' loads are summed in slot order)."""
    from shared.sim.simulator import simulate_batch
    from shared.sim.testing import single_wing

    spec = SimulationSpec(grid=20, steps=40, record_every=10, levels=2, level_cells=12)
    wing, disk = single_wing(1.5), flat_disk(0.8)
    alpha = InitialCondition(euler=(0.2, -0.1, 0.3), velocity=(0.3, 0.0, -0.2))
    alone = [
        simulate(wing, np.zeros(3), alpha, spec, options=RunOptions(kernels="native", threads=t))
        for t in (1, 2)
    ]
    np.testing.assert_array_equal(alone[0].position, alone[1].position)
    np.testing.assert_array_equal(alone[0].angular_velocity, alone[1].angular_velocity)
    assert np.abs(alone[0].angular_velocity).max() > 0.01  # the wing turns: walls at work
    batch = simulate_batch(
        [(disk, np.zeros(3), InitialCondition()), (wing, np.zeros(3), alpha)],
        spec,
        options=RunOptions(kernels="native"),
    )
    together = batch[1]
    assert not isinstance(together, Exception)
    np.testing.assert_allclose(together.position, alone[0].position, rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(
        together.angular_velocity, alone[0].angular_velocity, rtol=1e-5, atol=1e-9
    )
