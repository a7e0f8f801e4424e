"""A single-winged seed autorotates about the vertical; a symmetric flat disk does not.

Long (1 s of flight on the default 41³ grid, two or three seeds in one batch: about half a
minute to a minute with the native kernels).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pytest

from shared.schemas import InitialCondition, SimulationSpec
from shared.sim import FlightItem, simulate_batch
from shared.sim.motion import DEFAULT_CRITERIA, spins, tail_motion
from shared.sim.testing import flat_disk
from shared.sim.trajectory import Trajectory

if TYPE_CHECKING:
    from shared.shapes.seed import SeedShape


@pytest.mark.long
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="seed70 does not spin steadily at the default configuration "
    "(docs/data/fidelity/summary.json: an oscillating descent, its spin changing sense); "
    "at 3 cells a template unit a wing's chord is 3-6 cells, and seed70's centre of mass "
    "sits at mid-span and mid-chord under the shell masses (docs/studies/autorotation.md)",
)
def test_single_wing_autorotates_and_a_disk_does_not(
    natural_seed: Callable[[str], SeedShape],
) -> None:
    seed70 = natural_seed("seed70")
    spec = SimulationSpec(steps=10_000, record_every=50)
    wing, disk = simulate_batch(
        [
            (seed70.mesh, seed70.nut, InitialCondition()),
            (flat_disk(2.0), np.zeros(3), InitialCondition()),
        ],
        spec,
    )
    assert isinstance(wing, Trajectory) and isinstance(disk, Trajectory)
    wing_motion, disk_motion = tail_motion(wing), tail_motion(disk)
    assert spins(wing_motion)
    assert disk_motion.spin_rate < 0.1 * wing_motion.spin_rate


@pytest.mark.long
def test_a_wing_with_a_leading_edge_vein_autorotates_led_by_its_heavy_edge() -> None:
    """The built-in maple-like wing with 30 % of its shell's mass on a leading-edge vein
    (docs/studies/autorotation.md: 15-30 % all spin steadily on this lattice, the uniform shell of
    docs/architecture.md §5 tumbles): it settles into a steady spin about the vertical, turning so that
    the heavy edge leads, the other way round when the vein is on the other edge; the flat
    disk does not spin."""
    from shared.shapes.procedural import leading_edge, procedural_targets

    wing, disk_mesh = procedural_targets()["single_wing"], flat_disk(2.0)
    # the disk's vein runs along both its ±x edges: the body stays mirror-symmetric
    rim = np.union1d(leading_edge(disk_mesh, side=1.0), leading_edge(disk_mesh, side=-1.0))
    spec = SimulationSpec(steps=10_000, record_every=50, vein_fraction=0.3)
    nut = np.zeros(3)
    flights = simulate_batch(
        [
            FlightItem(wing, nut, InitialCondition(), leading_edge(wing, side=1.0)),
            FlightItem(wing, nut, InitialCondition(), leading_edge(wing, side=-1.0)),
            FlightItem(disk_mesh, nut, InitialCondition(), rim),
        ],
        spec,
    )
    assert all(isinstance(f, Trajectory) for f in flights)
    plus_x, minus_x, disk = (f.angular_velocity for f in flights if isinstance(f, Trajectory))
    second_half, tail = slice(100, None), slice(-40, None)  # the last 0.5 s, 0.2 s
    # the wing lies along +y from its nut: with its +x edge leading it turns clockwise
    # seen from above (ω_z < 0), with its −x edge leading anticlockwise
    for spin, sign in ((plus_x, -1.0), (minus_x, 1.0)):
        assert np.all(sign * spin[second_half, 2] > 0)  # steady: no tumbling
        tail_spin = np.abs(spin[tail, 2]).mean()
        assert tail_spin >= 0.9 * np.linalg.norm(spin[tail], axis=1).mean()  # about z
    wing_spin = np.abs(plus_x[tail, 2]).mean()
    assert wing_spin >= DEFAULT_CRITERIA.spin_rad_s
    assert np.abs(disk[tail, 2]).mean() < 0.1 * wing_spin


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,
    reason="measured (docs/data/fidelity/summary.json): at the default configuration (shell "
    "masses, 41³, C = 0) seed70's tail spin changes sense and falls short of "
    "shared.sim.motion's criterion; under the natural masses "
    "(docs/data/mass-models/natural.json) it holds one sense but descends faster than "
    "1.8 m/s",
)
def test_a_natural_single_wing_autorotates_at_the_default_configuration(
    natural_seed: Callable[[str], SeedShape],
) -> None:
    """seed70 (Securidaca inappendiculata) released from rest at the default
    configuration for 1 s: over the last 0.3 s it spins about the vertical at 10 rad/s or
    more, never changing sense, and descends at 1.8 m/s or less (``shared.sim.motion``)."""
    from shared.sim import simulate
    from shared.sim.fidelity import summarise
    from shared.sim.masses import mass_model

    seed = natural_seed("seed70")
    spec = SimulationSpec(steps=10_000, record_every=50)
    flight = simulate(seed.mesh, seed.nut, InitialCondition(), spec)
    center = mass_model(seed.mesh, seed.nut, spec).center / (spec.cells_per_unit * spec.dx)
    summary = summarise("seed70", flight, seed.mesh, center)
    assert summary.autorotates, summary


@pytest.mark.long
def test_seed120_with_the_default_shell_masses_flies_its_whole_second(
    natural_seed: Callable[[str], SeedShape],
) -> None:
    """seed120 (`natural5000`) under the default spec, `shell` masses, released level from
    rest: it tumbles (|ω_x| ≈ 13 rad/s by 0.45 s), and cells in the creases of its surface,
    most of their 26 links cut, grow an undamped odd-even oscillation under bounce-back until
    the lattice leaves its bounds (step 4650 with the recursive rebuild, 5300 with the plain
    one: docs/studies/divergence.md, its JSON lines). Under the default `regularised` wall it
    must fly all 10,000 steps, every cell below the limit."""
    from shared.sim import simulate

    seed = natural_seed("seed120")
    spec = SimulationSpec(steps=10_000, record_every=100)
    flight = simulate(seed.mesh, seed.nut, InitialCondition(), spec)
    assert flight.diagnostics["steps"] == 10_000
    assert flight.diagnostics["max_mach"] < spec.mach_limit
    assert np.isfinite(flight.position).all()
