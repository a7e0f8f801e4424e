"""The paper's task settings (docs/architecture.md §6), α sampling and its seeding."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from shared.schemas import AlphaDistribution, SimulationSpec, TaskSpec, UniformBox
from shared.tasks import alpha_for, get_task, nominal_alpha, sample_alpha, simulation_for


def test_steps_per_task() -> None:
    steps = {
        kind: get_task(kind).default_simulation.steps
        for kind in ("descent", "spin", "distance", "boomerang")
    }
    assert steps == {"descent": 10_000, "spin": 10_000, "distance": 40_000, "boomerang": 8_000}


def test_release_and_throw_distributions() -> None:
    descent = get_task("descent").default_alpha
    assert descent.euler.low == (-0.005,) * 3 and descent.euler.high == (0.005,) * 3
    assert descent.velocity.high == (0.0, 0.0, 0.0)
    distance = get_task("distance").default_alpha
    assert distance.euler.high == (0.6,) * 3
    assert distance.velocity.low == distance.velocity.high == (10.0, 0.0, 0.0)


def test_boomerang_spin_follows_the_lattice_units() -> None:
    task = get_task("boomerang")
    spin = task.default_alpha.angular_momentum.low[1]
    # 1e3 lattice units = 1e3 · ρ dx⁵ / dt ≈ 4.0e-5 kg·m²/s at the defaults (docs/architecture.md §6).
    assert spin == pytest.approx(4.03e-5, rel=1e-3)
    # the public code's launch: (0.1, 0, 0.05) lattice units = (5, 0, 2.5) m/s, upright
    assert task.default_alpha.velocity.low == (5.0, 0.0, 2.5)
    assert task.default_alpha.euler.low == task.default_alpha.euler.high == (np.pi / 2, 0, 0)
    coarse = SimulationSpec(dx=0.01)
    assert task.alpha_for(coarse).angular_momentum.low[1] == pytest.approx(32 * spin)


def test_task_spec_defaults_resolve_through_its_simulation() -> None:
    spec = TaskSpec(kind="boomerang", bases=["a"], simulation=SimulationSpec(dx=0.01, steps=50))
    assert simulation_for(spec).steps == 50
    assert alpha_for(spec).angular_momentum.low[1] == pytest.approx(32 * 4.03125e-5)
    own = AlphaDistribution(velocity=UniformBox(low=(1, 1, 1), high=(2, 2, 2)))
    assert alpha_for(TaskSpec(kind="boomerang", bases=["a"], alpha=own)) == own


def test_samples_stay_in_their_box_and_are_seeded() -> None:
    dist = get_task("distance").default_alpha
    draws = [sample_alpha(dist, np.random.default_rng(7)) for _ in range(2)]
    assert draws[0] == draws[1]
    rng = np.random.default_rng(1)
    eulers = np.array([sample_alpha(dist, rng).euler for _ in range(500)])
    assert np.all(np.abs(eulers) <= 0.6)
    # Spread over the whole box, not a corner of it.
    assert eulers.min() < -0.55 and eulers.max() > 0.55
    assert sample_alpha(dist, rng).velocity == (10.0, 0.0, 0.0)
    other = sample_alpha(dist, np.random.default_rng(8))
    assert other != draws[0]


def test_nominal_alpha_is_the_box_centre() -> None:
    alpha = nominal_alpha(get_task("distance").default_alpha)
    assert alpha.euler == (0.0, 0.0, 0.0) and alpha.velocity == (10.0, 0.0, 0.0)


def test_inverted_bounds_are_refused() -> None:
    with pytest.raises(ValidationError, match=r"low\[1\] = 0.2 is above high\[1\] = 0.1"):
        UniformBox(low=(0, 0.2, 0), high=(1, 0.1, 1))
