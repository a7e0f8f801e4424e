"""The one picture of a flight, from a stored summary or from a whole trajectory."""

from __future__ import annotations

from pathlib import Path

import pytest
from picture_support import assert_drawn


def test_one_trajectory_picture_from_a_stored_summary_or_a_whole_flight(tmp_path: Path) -> None:
    from services.plots import trajectory_png

    t = [0.0, 0.1, 0.2]
    position = [(0.0, 0.0, 0.0), (0.001, 0.0, -0.05), (0.002, 0.001, -0.1)]
    spin = [(0.0, 0.0, 0.0), (0.0, 0.0, 3.0), (0.0, 0.0, 6.0)]
    summary, whole = tmp_path / "summary.png", tmp_path / "whole.png"
    trajectory_png(summary, t, position, angular_velocity=spin)
    trajectory_png(whole, t, position, velocity=position, angular_velocity=spin)
    for picture in (summary, whole):
        assert_drawn(picture, (11 * 110, 363), panels=3)  # 11 × 3.3 inches at 110 dpi


def test_a_flight_without_samples_is_drawn_without_failing(tmp_path: Path) -> None:
    from services.plots import trajectory_png

    empty = tmp_path / "empty.png"
    trajectory_png(empty, [], [])
    with pytest.raises(AssertionError, match="blank"):
        assert_drawn(empty, (11 * 110, 363), panels=3)  # nothing to draw: the check tells
