"""The autorotation criterion and the motion pattern on made-up tails (shared.sim.motion)."""

from __future__ import annotations

import numpy as np
import pytest

from shared.sim.motion import (
    DEFAULT_CRITERIA,
    PATTERNS,
    TailMotion,
    autorotates,
    axis_offset,
    pattern,
    spins,
    tail_motion,
)
from shared.sim.trajectory import Trajectory


def _flight(spin_z: np.ndarray, descent: float, sway: float = 0.0) -> Trajectory:
    """A 1-s flight sampled 101 times: ω_z as given, v_z = −descent, v_x swinging by ±sway."""
    n = len(spin_z)
    t = np.linspace(0.0, 1.0, n)
    velocity = np.zeros((n, 3))
    velocity[:, 2] = -descent
    velocity[:, 0] = sway * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    omega = np.zeros((n, 3))
    omega[:, 2] = spin_z
    position = np.cumsum(velocity, axis=0) * 0.01
    return Trajectory(t, position, np.repeat(np.eye(3)[None], n, axis=0), velocity, omega)


def test_the_tail_is_the_last_30_percent_and_its_means_are_the_flights() -> None:
    spin = np.concatenate([np.full(70, -50.0), np.full(31, 12.0)])  # reverses before the tail
    motion = tail_motion(_flight(spin, 1.5, sway=0.1))
    assert motion.spin_rate == pytest.approx(12.0) and motion.spin_sign_held
    assert motion.descent_speed == pytest.approx(1.5)
    assert motion.lateral_sway == pytest.approx(0.1, rel=0.02)


@pytest.mark.parametrize(
    ("rate", "held", "descent", "expected"),
    [
        (10.0, True, 1.8, True),  # both bounds are inclusive
        (9.99, True, 1.0, False),  # too slow a spin
        (40.0, False, 1.0, False),  # fast but reversing: a tumble
        (40.0, True, 1.81, False),  # a spinning dive
    ],
)
def test_autorotation_needs_a_steady_spin_and_a_slow_descent(
    rate: float, held: bool, descent: float, expected: bool
) -> None:
    motion = TailMotion(descent, rate, held, 0.0)
    assert autorotates(motion) is expected
    assert spins(motion) is (held and rate >= DEFAULT_CRITERIA.spin_rad_s)


def test_a_sign_change_in_the_tail_is_not_a_spin() -> None:
    spin = np.full(101, 30.0)
    spin[-5] = -1.0
    motion = tail_motion(_flight(spin, 1.0))
    assert not motion.spin_sign_held and not autorotates(motion)


def test_the_pattern_follows_the_spin_the_axis_and_the_sway() -> None:
    spinning, swaying, still = (
        TailMotion(1.5, 20.0, True, 0.3),
        TailMotion(1.5, 20.0, False, 0.3),  # fast but reversing: swaying, not spinning
        TailMotion(1.5, 2.0, True, 0.01),
    )
    assert pattern(spinning, 0.5) == PATTERNS[0]
    assert pattern(spinning, 0.1) == PATTERNS[1]
    assert pattern(swaying, 0.5) == PATTERNS[2]
    assert pattern(still, 0.5) == PATTERNS[3]
    # a spinning dive keeps its pattern; it does not autorotate
    assert pattern(TailMotion(4.0, 20.0, True, 0.0), 0.5) == PATTERNS[0]


def test_axis_offset_is_zero_for_a_symmetric_seed_and_half_for_a_wing_from_its_root() -> None:
    square = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    assert axis_offset(square, np.zeros(3)) == pytest.approx(0.0)
    strip = np.array([[0.0, 0.0, 0.0], [0.0, 2.0, 0.0]])  # a span from its root at the origin
    assert axis_offset(strip, np.zeros(3)) == pytest.approx(0.5)
