"""A block of its own for each finer level (docs/studies/refinement.md §1.1, §3.3): the
geometry and its refusals, ``level_cells`` fit on three levels (the finest fitted to the
seed, level 1 the fewest that hold it), the spec, the outputs and the command line, and a
flight and the air on such blocks, native kernels."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from typer.testing import CliRunner

from shared.errors import InfeasibleDesign, InvalidInput
from shared.nesting import (
    cells_diagnostics,
    center_of,
    fewest_parent_cells,
    flown_cells,
    holding_cells,
    largest_cells,
    nest,
    reported_cells,
)
from shared.schemas import InitialCondition, SimulationSpec
from shared.shapes.mesh_io import save_mesh
from shared.sim.checks import check_fit, fit_level_cells
from shared.sim.simulator import RunOptions, simulate
from shared.sim.testing import LEVELS_FLIGHT, flat_disk, taylor_green

WING = 4.85
"""The built-in wing's reach about its centre of mass, level-0 cells (LEVELS_FLIGHT)."""


# -- geometry ---------------------------------------------------------------------------
def test_each_finer_level_takes_its_own_block_centred_between_nodes() -> None:
    """Level 1 covers 24 level-0 nodes of 41³ and level 2 covers 42 of level 1's 50: each
    block centred on the centre of mass, 4 nodes to its parent's outer layer; one number
    is the same nesting as that number on every level."""
    nesting = nest(41, 3, (24, 42))
    assert nesting.cells == (24, 42) and nesting.edges == (41, 50, 86)
    assert nesting.offsets == (9, 4)
    for level in (1, 2):
        coords = np.asarray(nesting.coordinates(level))
        h = 0.5**level
        assert np.abs(coords - center_of(41)).min() == pytest.approx(h / 2)
        assert nesting.origin(level) + center_of(nesting.edges[level]) * h == pytest.approx(
            center_of(41)
        )
    assert nesting.finest_half_width() == 10.5  # 42 cells of level 1, half a level-0 cell each
    assert nesting.updates_per_step == 41**3 + 2 * 48**3 + 4 * 84**3
    assert nest(41, 3, 20) == nest(41, 3, (20, 20)) == nest(41, 3, [20, 20])
    # a node of level 2 maps into the level-1 node (and the level-0 node) whose cell holds it
    fine = np.arange(86)
    coarse = nesting.to_level(2, fine, 1)
    coords1, coords2 = (np.asarray(nesting.coordinates(k)) for k in (1, 2))
    assert np.all(np.abs(coords2 - coords1[coarse]) <= 0.25 + 1e-12)  # half a level-1 cell
    assert np.array_equal(nesting.to_level(1, coarse, 0), nesting.to_grid(2, fine))
    assert np.array_equal(nesting.to_level(2, fine, 2), fine)
    with pytest.raises(ValueError, match="no map from level 1 to level 2"):
        nesting.to_level(1, fine, 2)


def test_bad_blocks_are_refused_with_the_numbers() -> None:
    cases = {
        (24, 43): "even numbers of at least 2.*got 43 in 24,43",
        (24,): "lists 1 blocks \\(24\\) and 3 levels have 2 finer levels",
        (24, 42, 40): "lists 3 blocks",
        (36, 42): "level 1 of 36 cells does not fit the 41³ grid.*at most 34",
        (22, 42): "level 2 of 42 cells does not fit level 1 \\(46 nodes an edge\\).*leaves 2 nodes"
        ".*at most 40 cells",
    }
    for cells, message in cases.items():
        with pytest.raises(InvalidInput, match=message):
            nest(41, 3, cells)
    with pytest.raises(InvalidInput, match="one-level lattice has no finer level"):
        nest(41, 1, (24,))


def test_the_fewest_and_the_largest_blocks() -> None:
    """A parent holds a child of K with the margin from (K + 4)/2 cells up (even); the
    largest blocks of 41³ are 34 then 64 (level 1's 70 nodes less 3 a side)."""
    assert [fewest_parent_cells(k) for k in (4, 14, 24, 42)] == [4, 10, 14, 24]
    for k in (4, 14, 24, 42, 64):
        parent = fewest_parent_cells(k)
        nest(2 * parent + 2, 2, k)  # holds it
        with pytest.raises(InvalidInput):
            nest(2 * (parent - 2) + 2, 2, k)  # the next smaller does not
    assert holding_cells(42, 3) == (24, 42) and holding_cells(42, 4) == (14, 24, 42)
    assert holding_cells(14, 2) == (14,)
    assert largest_cells(41, 3) == (34, 64) and largest_cells(41, 1) == ()


def test_the_outputs_name_one_number_for_one_block_else_one_a_level() -> None:
    assert reported_cells(()) is None
    assert reported_cells((24,)) == 24 and reported_cells((20, 20)) == 20
    assert reported_cells((24, 42)) == [24, 42]
    assert cells_diagnostics((24, 42)) == {
        "level_cells": 42.0,
        "level_cells_1": 24.0,
        "level_cells_2": 42.0,
    }
    for cells in ((24,), (20, 20), (24, 42)):
        assert flown_cells(cells_diagnostics(cells)) == reported_cells(cells)
    assert flown_cells({"level_cells": 16.0}) == 16  # a trajectory written before the levels'
    assert flown_cells({"steps": 2.0}) is None


# -- the spec and the size rule ---------------------------------------------------------
def test_the_spec_takes_a_block_a_level_and_refines_and_costs_them() -> None:
    spec = SimulationSpec(grid=41, levels=3, level_cells=[24, 42])
    assert spec.level_cells == (24, 42)
    assert SimulationSpec.model_validate_json(spec.model_dump_json()) == spec
    assert spec.cost == nest(41, 3, (24, 42)).updates_per_step * spec.steps
    assert spec.refined(2).level_cells == (48, 84)
    odd = SimulationSpec(grid=41, levels=3, level_cells=(24, 42), steps=8, record_every=4)
    with pytest.raises(InvalidInput, match=r"gives 52.5 for level_cells\[1\] \(42 × 1.25\)"):
        odd.refined(1.25)
    with pytest.raises(ValidationError, match="got 63 in 36,63"):
        spec.refined(1.5)
    with pytest.raises(ValidationError, match="level 1 of 36 cells does not fit"):
        SimulationSpec(grid=41, levels=3, level_cells=(36, 42))
    with pytest.raises(ValidationError, match="lists 2 blocks"):
        SimulationSpec(grid=41, levels=2, level_cells=(24, 42))
    # fit: the limits count the largest blocks fit can take
    fit = SimulationSpec(grid=41, levels=3, level_cells="fit")
    assert fit.cost == nest(41, 3, (34, 64)).updates_per_step * fit.steps


def test_fit_on_three_levels_fits_the_finest_to_the_seed_and_level_1_to_it() -> None:
    """The wing on 20³ at 3 levels needs a finest block of 24 (level-1 cells), which a
    uniform block cannot give (20³ takes at most 14): level 1 of 14 holds it. A seed of
    9.5 level-0 cells on 41³ (a natural single wing) gets 24 then 42."""
    spec = SimulationSpec(grid=20, cells_per_unit=1.5, levels=3, level_cells="fit")
    fitted = fit_level_cells(WING * spec.dx, spec)
    assert fitted.level_cells == (14, 24)
    check_fit(WING * spec.dx, fitted)
    with pytest.raises(InfeasibleDesign, match="finest block of at least 24"):
        check_fit(WING * spec.dx, fitted.model_copy(update={"level_cells": (14, 22)}))
    with pytest.raises(InfeasibleDesign, match="level_cells of at least 24"):
        check_fit(WING * spec.dx, spec.model_copy(update={"level_cells": 14}))
    natural = SimulationSpec(grid=41, levels=3, level_cells="fit")
    assert fit_level_cells(9.5 * natural.dx, natural).level_cells == (24, 42)
    two = fit_level_cells(9.5 * natural.dx, natural.model_copy(update={"levels": 2}))
    assert two.level_cells == 24  # one finer level: one number, as before
    with pytest.raises(InfeasibleDesign) as refused:
        fit_level_cells(16.0 * natural.dx, natural)  # needs 68: level 1 of 36, past 34
    text = str(refused.value)
    assert "at least 68 (blocks 36,68)" in text and "at most 34 for level 1" in text


# -- flights and the air ----------------------------------------------------------------
@pytest.mark.usefixtures("native_kernels")
def test_the_wing_flies_three_levels_on_20_cubed_with_fit_as_with_those_blocks() -> None:
    """fit flies the blocks (14, 24) to the bit of naming them, reports them in the
    diagnostics, and one number flies as that number on every level to the bit."""
    mesh, nut = LEVELS_FLIGHT.seed()
    base = LEVELS_FLIGHT.specs()["nested"].model_copy(
        update={"levels": 3, "steps": 6, "record_every": 3}
    )
    options = RunOptions(kernels="native", threads=1)
    fit = simulate(
        mesh,
        nut,
        InitialCondition(),
        base.model_copy(update={"level_cells": "fit"}),
        options=options,
    )
    named = simulate(
        mesh,
        nut,
        InitialCondition(),
        base.model_copy(update={"level_cells": (14, 24)}),
        options=options,
    )
    assert flown_cells(fit.diagnostics) == [14, 24] and fit.diagnostics["level_cells"] == 24
    np.testing.assert_array_equal(fit.position, named.position)
    np.testing.assert_array_equal(fit.angular_velocity, named.angular_velocity)
    assert fit.position[-1, 2] < 0
    small = base.model_copy(update={"cells_per_unit": 0.6})  # a wing of 1.9 cells
    one = simulate(mesh, nut, InitialCondition(), small.model_copy(update={"level_cells": 14}))
    both = simulate(
        mesh, nut, InitialCondition(), small.model_copy(update={"level_cells": (14, 14)})
    )
    np.testing.assert_array_equal(one.position, both.position)
    assert flown_cells(one.diagnostics) == 14


@pytest.mark.usefixtures("native_kernels")
def test_the_air_keeps_its_mass_on_blocks_of_their_own() -> None:
    """A vortex carried through a periodic 16³ box with level 1 over 8³ and level 2 over
    12³ of level 1's 18³ nodes (3 to its ghosts): 200 level-0 steps, mass to 10⁻⁷ of
    itself, as on one block size (tests/sim/test_levels_backends.py)."""
    from shared.sim.backends import make_fluid

    fluid = make_fluid(
        16, 1, kernels="native", tau=0.56, levels=3, level_cells=(8, 12), periodic=True
    )
    assert fluid.nesting.edges == (16, 18, 26)
    for level in range(3):
        u = taylor_green(
            np.asarray(fluid.nesting.coordinates(level)), 16, 0.02, np.array([0.05, 0, 0])
        )
        fluid.set_level_state(level, np.ones((1, *u.shape[:-1])), u[None])

    def mass() -> float:
        states = [fluid.level_state(level) for level in range(3)]
        return float(fluid.plan.composite([r for r, _, _ in states])[0])

    before, worst = mass(), 0.0
    for step in range(1, 201):
        fluid.step()
        if step % 20 == 0:
            worst = max(worst, abs(mass() / before - 1.0))
    assert worst < 1e-7, worst


@pytest.mark.usefixtures("native_kernels")
def test_simulate_takes_a_block_a_level_and_refuses_bad_ones(tmp_path: Path) -> None:
    from cli import _assemble
    from cli.apps import app

    _assemble()
    runner = CliRunner()
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(0.8), mesh)  # 2.4 cells: a finest block of 14 level-1 cells holds it
    out = tmp_path / "t.npz"
    common = ["simulate", "--mesh", str(mesh), "--grid", "20", "--steps", "2", "--out", str(out)]
    common += ["--levels", "3", "--kernels", "native"]
    flown = runner.invoke(app, [*common, "--level-cells", "10,16", "--json"])
    assert flown.exit_code == 0, flown.output
    payload = json.loads(flown.stdout)
    assert payload["level_cells"] == [10, 16] and payload["level_cells_fit"] is False
    assert payload["diagnostics"]["level_cells_1"] == 10
    fit = runner.invoke(app, [*common, "--level-cells", "fit", "--json"])
    assert fit.exit_code == 0, fit.output
    assert json.loads(fit.stdout)["level_cells"] == [10, 14]  # 14 holds the disk, 10 holds 14
    for bad, message in (
        ("10,17", "got 17 in 10,17"),
        ("10", "it needs level_cells of at least 14"),  # the int form: 10 on both levels
        ("10,16,16", "lists 3 blocks (10,16,16) and 3 levels have 2 finer levels"),
        ("16,16", "level 1 of 16 cells does not fit the 20³ grid"),
        ("10,18", "level 2 of 18 cells does not fit level 1 (22 nodes an edge)"),
        ("10,12", "it needs a finest block of at least 14"),
        ("8,x", "an even number or fit"),
    ):
        refused = runner.invoke(app, [*common, "--level-cells", bad])
        assert refused.exit_code == 2, (bad, refused.output)
        assert message in " ".join(refused.stderr.split()), (bad, refused.stderr)
