"""A single-winged seed autorotates about the vertical; a symmetric flat disk does not.

Long (1 s of flight on the default 41³ grid, two seeds in one batch: about half a minute
with the native kernels).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shared.schemas import InitialCondition, ShapeWeights, SimulationSpec
from shared.sim import simulate_batch
from shared.sim.testing import flat_disk
from shared.sim.trajectory import Trajectory


@pytest.mark.long
@pytest.mark.xfail(
    strict=True,
    reason="known gap (docs/fidelity.md §5): at 3 cells a template unit a wing's chord is "
    "3-6 cells, too few to carry a stalled blade's pressure (a held pinwheel turns from "
    "driving to braking at 8-10 rad/s, with or without wall shear), and seed70's centre of "
    "mass sits at mid-span and mid-chord; it glides nut-first (tail |ω_z| ≈ 0.3-1 rad/s)",
)
def test_single_wing_autorotates_and_a_disk_does_not(seeds_dir: Path) -> None:
    from shared.shapes.library import load_library
    from shared.shapes.seed import shoot_seed

    library = load_library("natural5000", search_dirs=[seeds_dir])
    seed70 = shoot_seed(library, ShapeWeights(weights={"seed70": 1.0}))
    spec = SimulationSpec(steps=10_000, record_every=50)
    wing, disk = simulate_batch(
        [
            (seed70.mesh, seed70.nut, InitialCondition()),
            (flat_disk(2.0), np.zeros(3), InitialCondition()),
        ],
        spec,
    )
    assert isinstance(wing, Trajectory) and isinstance(disk, Trajectory)
    tail = slice(-40, None)  # the last 0.2 s
    wing_spin = np.abs(wing.angular_velocity[tail, 2]).mean()
    disk_spin = np.abs(disk.angular_velocity[tail, 2]).mean()
    assert wing_spin > 10.0  # rad/s: autorotation (measured maples: ~100 rad/s)
    assert disk_spin < 0.1 * wing_spin
