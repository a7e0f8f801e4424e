"""The paired comparison on synthetic losses whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest

from services.paired import BETTER, UNDECIDED, WORSE, paired_difference


def _launches(rng: np.random.Generator, n: int, spread: float) -> np.ndarray:
    """The launches' own effect on a flight's loss, shared by every design flown under them."""
    return rng.normal(0.0, spread, n)


def test_a_true_gain_smaller_than_either_spread_is_found_by_pairing() -> None:
    # a 1 % gain; the launches move every design's loss by 0.3 (ten times the gain), the
    # design's own noise per flight is 0.01
    rng = np.random.Generator(np.random.PCG64(1))
    launch = _launches(rng, 12, 0.3)
    reference = -3.0 + launch + rng.normal(0, 0.01, 12)
    design = -3.03 + launch + rng.normal(0, 0.01, 12)
    assert abs(np.mean(design) - np.mean(reference)) < np.std(reference)
    c = paired_difference(list(design), list(reference))
    assert c["verdict"] == BETTER
    assert c["pairs"] == 12
    low, high = c["ci95"]
    assert low < -0.01 < high < 0  # the interval holds the true relative change
    assert c["p_value"] < 0.001
    assert c["relative_change"] == pytest.approx(c["mean_difference"] / abs(c["reference_mean"]))


def test_a_true_loss_is_reported_worse() -> None:
    rng = np.random.Generator(np.random.PCG64(2))
    launch = _launches(rng, 8, 0.2)
    reference = 1.0 + launch + rng.normal(0, 0.01, 8)
    design = 1.2 + launch + rng.normal(0, 0.01, 8)
    c = paired_difference(list(design), list(reference))
    assert c["verdict"] == WORSE
    assert c["ci95"][0] > 0


@pytest.mark.parametrize("n", [8, 12])
def test_no_gain_is_called_better_at_the_stated_rate(n: int) -> None:
    # 4000 seeded trials of two designs equal in law: the two-sided 95 % interval lies
    # wholly below zero in 2.5 % of them (binomial sd 0.25 %), and holds the true
    # difference (zero) in 95 %
    rng = np.random.Generator(np.random.PCG64([3, n]))
    trials = 4000
    better = covered = 0
    for _ in range(trials):
        launch = _launches(rng, n, 0.5)
        reference = -2.0 + launch + rng.normal(0, 0.05, n)
        design = -2.0 + launch + rng.normal(0, 0.05, n)
        c = paired_difference(list(design), list(reference))
        better += c["verdict"] == BETTER
        low, high = c["ci95_difference"]
        covered += low <= 0.0 <= high
    assert 0.018 < better / trials < 0.032
    assert 0.94 < covered / trials < 0.96


def test_heavy_tailed_noise_keeps_the_false_better_rate_near_its_level() -> None:
    # launch-to-launch differences from Student's t with 3 degrees of freedom
    rng = np.random.Generator(np.random.PCG64(4))
    trials, n = 4000, 12
    better = 0
    for _ in range(trials):
        d = rng.standard_t(3, n) * 0.05
        c = paired_difference(list(-1.0 + d), [-1.0] * n)
        better += c["verdict"] == BETTER
    assert better / trials < 0.035


def test_a_flight_the_design_lost_is_no_pair_and_bars_better() -> None:
    reference = [-3.0, -3.1, -2.9, -3.0, -3.05]
    design = [-4.0, None, -3.9, -4.1, float("nan")]
    c = paired_difference(design, reference)
    assert c["pairs"] == 3
    assert c["lost"] == {"design": 2, "reference": 0}
    assert c["ci95"][1] < 0  # the three pairs alone would say better
    assert c["verdict"] == UNDECIDED


def test_a_flight_the_reference_lost_is_dropped() -> None:
    reference = [-3.0, None, -2.9, -3.0, -3.05, -3.1]
    design = [-4.0, -4.2, -3.9, -4.1, -4.0, -4.05]
    c = paired_difference(design, reference)
    assert c["pairs"] == 5
    assert c["lost"] == {"design": 0, "reference": 1}
    assert c["verdict"] == BETTER


def test_one_exact_launch_is_its_own_interval_and_one_drawn_launch_decides_nothing() -> None:
    exact = paired_difference([0.2], [0.5], exact=True)
    assert exact["verdict"] == BETTER
    assert exact["ci95_difference"] == [pytest.approx(-0.3), pytest.approx(-0.3)]
    assert exact["p_value"] is None
    drawn = paired_difference([0.2], [0.5])
    assert drawn["verdict"] == UNDECIDED
    assert drawn["ci95"] is None
    assert drawn["mean_difference"] == pytest.approx(-0.3)


def test_no_pair_at_all_and_mismatched_lengths() -> None:
    c = paired_difference([None, None], [-1.0, -2.0])
    assert c["pairs"] == 0 and c["mean_difference"] is None and c["verdict"] == UNDECIDED
    with pytest.raises(ValueError, match="3 design losses against 2"):
        paired_difference([1.0, 2.0, 3.0], [1.0, 2.0])


def test_a_study_compares_the_optimised_design_with_the_best_base_and_the_start() -> None:
    from services.paired import study_comparison

    table = {
        "start": {"per_launch": [1.0, 1.1, 0.9, 1.0]},
        "base:a": {"per_launch": [0.8, 0.85, 0.75, 0.8]},
        "base:b": {"per_launch": [1.0, 1.1, 0.9, 1.0]},
        "optimised": {"per_launch": [0.79, 0.85, 0.76, 0.8]},
    }
    c = study_comparison(table, "a")
    assert c is not None and c["best_base"] == "a"
    assert c["verdict"] == UNDECIDED and c["ci95"][0] < 0 < c["ci95"][1]
    assert c["start"]["verdict"] == BETTER
    assert c["start"]["relative_change"] == pytest.approx(-0.2, abs=0.01)
    assert study_comparison({k: v for k, v in table.items() if k != "optimised"}, "a") is None
    assert study_comparison(table, None) is None


def test_a_percentile_bootstrap_would_call_equal_designs_better_too_often() -> None:
    # why the comparison is a t interval: over 8 launches a seeded percentile bootstrap of the
    # mean difference lies wholly below zero for about 6 % of equal designs, not 2.5 %
    rng = np.random.Generator(np.random.PCG64(5))
    trials, n, resamples = 1500, 8, 1000
    bootstrap = t_interval = 0
    for _ in range(trials):
        d = rng.normal(0.0, 1.0, n)
        means = rng.choice(d, (resamples, n)).mean(axis=1)
        bootstrap += np.quantile(means, 0.975) < 0
        t_interval += paired_difference(list(d), [0.0] * n)["verdict"] == BETTER
    assert bootstrap / trials > 0.045
    assert t_interval / trials < 0.035


def _old_design(losses: list[float], flights: int) -> dict[str, object]:
    """A design's entry in a study.json written before ``per_launch``: its finished losses."""
    return {"flights": flights, "done": len(losses), "losses": losses, "complete": None}


def test_an_older_study_is_paired_from_its_losses_only_where_their_order_is_known() -> None:
    from services.paper.evaluation import recorded_comparison

    report = {
        "evaluation": {
            "best_base": "a",
            "designs": {
                "start": _old_design([3.0, 3.2, 2.9, 3.1], 4),
                "base:a": _old_design([2.0, 2.3, 1.9, 2.1], 4),
                "optimised": _old_design([1.0, 1.2, 1.0, 1.1], 4),
            },
        }
    }
    c = recorded_comparison(report)
    assert c is not None and c["recorded_from"] == "losses"
    assert c["pairs"] == 4 and c["verdict"] == "better"
    assert c["mean_difference"] == pytest.approx(-1.0)
    assert c["start"]["mean_difference"] == pytest.approx(-1.975)
    # a base that lost a flight: its three losses no longer say which launch each came from
    report["evaluation"]["designs"]["base:a"] = _old_design([2.0, 2.3, 1.9], 4)
    lost = recorded_comparison(report)
    assert lost is not None and lost["pairs"] == 0 and lost["verdict"] != "better"
    # a study that kept its own comparison is read as it is
    assert recorded_comparison({"comparison": {"verdict": "worse"}}) == {"verdict": "worse"}
