"""The size refusal: a seed whose radius about its centre of mass, plus the margin, does not
fit the lattice is refused before anything runs, whatever its launch orientation."""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InfeasibleDesign
from shared.schemas import InitialCondition, SimulationSpec
from shared.sim import simulate
from shared.sim.checks import FIT_MARGIN_CELLS, check_fit, fit_half_width, smallest_fitting_grid
from shared.sim.masses import mass_model
from shared.sim.simulator import grid_center
from shared.sim.testing import flat_disk


def test_half_width_is_the_distance_from_the_centre_to_the_nearest_border_node() -> None:
    for n in (12, 16, 24, 41, 81):
        c = grid_center(n)[0]
        assert fit_half_width(n) == min(c, n - 1 - c)
    assert fit_half_width(41) == 19.5 and fit_half_width(24) == 11.5


def test_the_rule_is_radius_plus_margin_within_the_half_width() -> None:
    spec = SimulationSpec(grid=41)
    room = fit_half_width(41) - FIT_MARGIN_CELLS
    check_fit(room * spec.dx, spec)  # exactly at the limit: flies
    with pytest.raises(InfeasibleDesign) as info:
        check_fit((room + 0.1) * spec.dx, spec)
    assert info.value.reason == "size"
    message = str(info.value)
    assert "does not fit" in message and "17.6 cells" in message and "41³" in message
    assert "leaves 17.5" in message and "at least 42 cells" in message
    # the grid it names is the first that fits
    assert smallest_fitting_grid(17.6, 41) == 42
    check_fit(17.6 * spec.dx, SimulationSpec(grid=42))


@pytest.mark.parametrize("euler", [(0.0, 0.0, 0.0), (0.3, 0.7, 0.0), (np.pi / 2, 0.0, 0.0)])
def test_a_seed_too_big_is_refused_at_any_launch_orientation(euler: tuple[float, ...]) -> None:
    """A disk of 5.7 cells on 16³ (5.5 of room): its axis-aligned extent at launch does not
    matter, since it turns during the flight and the grid follows its centre of mass."""
    spec = SimulationSpec(grid=16, steps=2, record_every=1)
    disk = flat_disk(1.9)  # 3 cells per template unit
    assert mass_model(disk, np.zeros(3), spec).radius / spec.dx == pytest.approx(5.7, abs=0.01)
    with pytest.raises(InfeasibleDesign, match=r"does not fit.*5\.7 cells.*16³"):
        simulate(disk, np.zeros(3), InitialCondition(euler=euler), spec)  # type: ignore[arg-type]


def test_a_seed_within_the_margin_flies() -> None:
    spec = SimulationSpec(grid=16, steps=2, record_every=1)
    traj = simulate(flat_disk(1.8), np.zeros(3), InitialCondition(euler=(0.3, 0.7, 0.0)), spec)
    assert traj.diagnostics["steps"] == 2
