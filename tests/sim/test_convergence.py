"""Richardson extrapolation over nested levels (shared.sim.convergence)."""

from __future__ import annotations

import math

import pytest

from shared.sim.convergence import (
    CONVERGED,
    MONOTONE,
    NOT_CONVERGING,
    OSCILLATING,
    richardson,
)


@pytest.mark.parametrize(
    ("order", "limit", "c"), [(2.0, 1.0, 3.0), (1.0, 22.0, -40.0), (1.4, -5.0, 0.7)]
)
def test_a_power_law_gives_back_its_order_and_limit(order: float, limit: float, c: float) -> None:
    h = 0.25
    values = [limit + c * (h / 2**k) ** order for k in range(3)]
    got = richardson(*values)
    assert got.verdict == MONOTONE
    assert got.order == pytest.approx(order, rel=1e-9)
    assert got.limit == pytest.approx(limit, rel=1e-9, abs=1e-9)


def test_the_ratio_is_the_refinement_of_the_spacing() -> None:
    values = [7.0 + (0.3 / 3**k) ** 2 for k in range(3)]
    assert richardson(*values, ratio=3.0).order == pytest.approx(2.0)
    assert richardson(*values, ratio=2.0).order == pytest.approx(2.0 * math.log(3) / math.log(2))


def test_no_estimate_where_the_values_do_not_converge_monotonically() -> None:
    assert richardson(13.0, 22.3, 18.0).verdict == OSCILLATING
    assert richardson(13.0, 13.0, 18.0).verdict == OSCILLATING
    got = richardson(13.0, 22.3, 39.1)  # the differences grow: not yet in the asymptotic range
    assert (got.verdict, got.order, got.limit) == (NOT_CONVERGING, None, None)
    assert richardson(13.0, 22.3, 22.3) == richardson(1.0, 22.3, 22.3)
    assert richardson(13.0, 22.3, 22.3).verdict == CONVERGED
    assert richardson(13.0, 22.3, 22.3).limit == 22.3


def test_bad_values_are_refused() -> None:
    with pytest.raises(ValueError, match="three finite values"):
        richardson(1.0, float("nan"), 2.0)
    with pytest.raises(ValueError, match="must exceed 1"):
        richardson(1.0, 2.0, 2.5, ratio=1.0)
