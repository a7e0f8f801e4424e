"""Each task's loss on hand-made trajectories, and the custom loss's vocabulary."""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import InvalidInput, UnknownKey
from shared.schemas import LossTerm
from shared.sim.trajectory import Trajectory
from shared.tasks import TASKS, get_task, term_names


def flight(
    end: tuple[float, float, float],
    omega_end: tuple[float, float, float] = (0.0, 0.0, 0.0),
    duration: float = 1.0,
    n: int = 5,
) -> Trajectory:
    """A straight flight from the origin to ``end``, ω ramping linearly to ``omega_end``."""
    s = np.linspace(0.0, 1.0, n)
    position = s[:, None] * np.array(end)
    omega = s[:, None] * np.array(omega_end)
    return Trajectory(
        t=s * duration,
        position=position,
        rotation=np.repeat(np.eye(3)[None], n, axis=0),
        velocity=np.repeat((np.array(end) / duration)[None], n, axis=0),
        angular_velocity=omega,
    )


def test_descent_is_minus_final_height() -> None:
    assert get_task("descent").loss(flight((0.1, 0.0, -0.8))) == pytest.approx(0.8)
    # Falling less is better.
    assert get_task("descent").loss(flight((0, 0, -0.5))) < get_task("descent").loss(
        flight((0, 0, -0.8))
    )


def test_spin_rewards_either_direction() -> None:
    spin = get_task("spin")
    assert spin.loss(flight((0, 0, -1), (0.0, 0.0, 30.0))) == pytest.approx(-30.0)
    assert spin.loss(flight((0, 0, -1), (5.0, 1.0, -30.0))) == pytest.approx(-30.0)


def test_distance_far_high_and_straight() -> None:
    loss = get_task("distance").loss(flight((3.0, -0.5, -1.0)))
    assert loss == pytest.approx(-3.0 + 1.0 + 0.5)


def test_boomerang_is_the_change_of_axis_distance_over_the_second_half() -> None:
    # straight out: 0.5 m from the axis at the end, 0.25 m halfway
    assert get_task("boomerang").loss(flight((0.3, 0.4, 2.0))) == pytest.approx(0.25)
    # out to 1 m along x by halfway (t = 0.5 s, between samples), back to 0.2 m at the end
    t = np.array([0.0, 0.4, 0.6, 1.0])
    x = np.array([0.0, 0.8, 1.2, 0.2])
    back = Trajectory(
        t=t,
        position=np.stack([x, np.zeros(4), np.zeros(4)], axis=1),
        rotation=np.repeat(np.eye(3)[None], 4, axis=0),
        velocity=np.zeros((4, 3)),
        angular_velocity=np.zeros((4, 3)),
    )
    assert get_task("boomerang").loss(back) == pytest.approx(0.2 - 1.0)
    assert get_task("custom").loss(back, [LossTerm(term="axis_distance")]) == pytest.approx(0.2)


def test_custom_is_weighted_sum_of_terms() -> None:
    terms = [
        LossTerm(term="final_z", coefficient=-2.0),
        LossTerm(term="mean_abs_omega_z", coefficient=0.5),
    ]
    tr = flight((0.0, 0.0, -1.0), (0.0, 0.0, 10.0))
    # ω_z ramps 0 → 10 linearly: its time average is 5.
    assert get_task("custom").loss(tr, terms) == pytest.approx(2.0 + 2.5)


def test_the_tail_spin_tells_a_steady_spin_from_a_wobble_caught_at_its_peak() -> None:
    """Both flights end at ω_z = 20 rad/s, so the paper's spin loss (|ω_z| at the end)
    ranks them equal; over the last 30 % one turns steadily at 20, the other swings
    between −20 and +20 and averages |ω_z| ≈ 12.7 (2/π of 20)."""
    n = 101
    t = np.linspace(0.0, 1.0, n)
    steady = np.full(n, 20.0)
    wobble = 20.0 * np.cos(2 * np.pi * 10 * (t - 1.0))  # ten swings a second, +20 at the end

    def spinning(omega_z: np.ndarray) -> Trajectory:
        return Trajectory(
            t=t,
            position=np.zeros((n, 3)),
            rotation=np.repeat(np.eye(3)[None], n, axis=0),
            velocity=np.zeros((n, 3)),
            angular_velocity=np.stack([np.zeros(n), np.zeros(n), omega_z], axis=1),
        )

    tail = [LossTerm(term="tail_abs_omega_z")]
    custom, spin = get_task("custom"), get_task("spin")
    assert spin.loss(spinning(steady)) == pytest.approx(spin.loss(spinning(wobble)))
    assert custom.loss(spinning(steady), tail) == pytest.approx(20.0)
    # the tail is samples 70..100 of 101; the mean of |cos| over whole swings is 2/π
    assert custom.loss(spinning(wobble), tail) == pytest.approx(20.0 * 2 / np.pi, rel=0.05)


def test_metrics_hold_every_term() -> None:
    tr = flight((1.0, 2.0, -2.0), (0.0, 0.0, 4.0), duration=2.0)
    metrics = get_task("spin").metrics(tr)
    assert list(metrics) == term_names()
    assert metrics["mean_descent_speed"] == pytest.approx(1.0)
    assert metrics["path_length"] == pytest.approx(3.0)
    assert metrics["final_tilt"] == pytest.approx(0.0)


def test_custom_refuses_unknown_term() -> None:
    with pytest.raises(UnknownKey, match=r"unknown loss term.*exec"):
        get_task("custom").loss(flight((0, 0, -1)), [LossTerm(term="exec")])


def test_custom_needs_terms_and_paper_tasks_refuse_them() -> None:
    with pytest.raises(InvalidInput, match="at least one"):
        get_task("custom").loss(flight((0, 0, -1)))
    with pytest.raises(InvalidInput, match="only accepted by the custom task"):
        get_task("spin").loss(flight((0, 0, -1)), [LossTerm(term="final_z")])


def test_unknown_task_kind() -> None:
    with pytest.raises(UnknownKey, match=r"unknown task kind 'glide'.*descent"):
        get_task("glide")


def test_task_specs_take_the_catalogs_kinds_and_no_other() -> None:
    from pydantic import ValidationError

    from shared.schemas import TaskSpec
    from shared.tasks.vocabulary import entry_context

    def entered(**fields: object) -> TaskSpec:
        return TaskSpec.model_validate(fields, context=entry_context())

    for kind in TASKS:
        terms = [{"term": "final_z"}] if kind == "custom" else []
        assert entered(kind=kind, bases=["a"], loss_terms=terms).kind == kind
    with pytest.raises(ValidationError, match=r"unknown task kind 'glide'.*descent"):
        entered(kind="glide", bases=["a"])


def test_empty_or_misshapen_trajectory_is_refused() -> None:
    tr = flight((0, 0, -1))
    tr.position = tr.position[:, :2]
    with pytest.raises(InvalidInput, match="position"):
        get_task("descent").loss(tr)


def test_nan_flight_gives_nan_loss() -> None:
    tr = flight((0, 0, -1))
    tr.position[-1, 2] = np.nan
    assert np.isnan(get_task("descent").loss(tr))


def _settling(n: int = 101, duration: float = 1.0) -> Trajectory:
    """A fall from rest at v(t) = −2 (1 − e^(−t/0.1)) m/s: 2 m/s by the tail, drifting out
    along x at 0.5 m/s, y swinging ±0.1 m."""
    t = np.linspace(0.0, duration, n)
    tau = 0.1
    z = -2.0 * (t - tau * (1.0 - np.exp(-t / tau)))
    position = np.stack([0.5 * t, 0.1 * np.sin(2 * np.pi * 10 * t), z], axis=1)
    velocity = np.gradient(position, t, axis=0)
    return Trajectory(
        t=t,
        position=position,
        rotation=np.repeat(np.eye(3)[None], n, axis=0),
        velocity=velocity,
        angular_velocity=np.zeros((n, 3)),
    )


def test_the_steady_descent_reads_the_terminal_speed_not_the_free_fall() -> None:
    tr = _settling()
    descent = get_task("descent")
    # the tail (t ≥ 0.7 s, seven time constants) falls at the terminal 2 m/s
    assert descent.loss(tr, form="steady") == pytest.approx(2.0, rel=1e-3)
    # the paper's loss is the height lost, free fall included: 2 (1 − 0.1) m
    assert descent.loss(tr) == pytest.approx(1.8, rel=1e-3)
    # a seed twice as slow in its steady fall has half the steady loss
    tr.position[:, 2] *= 0.5
    assert descent.loss(tr, form="steady") == pytest.approx(1.0, rel=1e-3)


def test_the_steady_distance_averages_the_tail_positions() -> None:
    tr = _settling()
    tail = slice(70, 101)
    expected = (-tr.position[tail, 0].mean() - tr.position[tail, 2].mean()) + np.abs(
        tr.position[tail, 1]
    ).mean()
    assert get_task("distance").loss(tr, form="steady") == pytest.approx(expected)
    # the swing in y: |y| at the end is 0, over the tail near 2/π of the 0.1 m amplitude
    assert abs(tr.position[-1, 1]) < 1e-12
    assert 0.05 < np.abs(tr.position[tail, 1]).mean() < 0.07


def test_the_steady_boomerang_compares_the_tail_with_the_window_before_halfway() -> None:
    # out along x to 1 m at halfway and back to 0.2 m at the end, linearly
    n = 101
    t = np.linspace(0.0, 1.0, n)
    x = np.where(t <= 0.5, 2.0 * t, 1.0 - 1.6 * (t - 0.5))
    back = Trajectory(
        t=t,
        position=np.stack([x, np.zeros(n), np.zeros(n)], axis=1),
        rotation=np.repeat(np.eye(3)[None], n, axis=0),
        velocity=np.zeros((n, 3)),
        angular_velocity=np.zeros((n, 3)),
    )
    boomerang = get_task("boomerang")
    assert boomerang.loss(back) == pytest.approx(0.2 - 1.0)
    # tail t ∈ [0.7, 1]: mean x = 1 − 1.6 · 0.35 = 0.44; window t ∈ [0.2, 0.5]: mean 0.7
    assert boomerang.loss(back, form="steady") == pytest.approx(0.44 - 0.7, abs=1e-9)


def test_every_paper_task_has_a_steady_form_and_custom_has_none() -> None:
    for kind, task in TASKS.items():
        if kind == "custom":
            with pytest.raises(InvalidInput, match="no steady form"):
                task.terms([LossTerm(term="final_z")], "steady")
            continue
        steady = task.terms(form="steady")
        assert steady and steady != task.terms()
        assert all(t.term.startswith("tail_") or "tail" in t.term for t in steady)


def test_task_specs_carry_the_loss_form_to_their_samples() -> None:
    from pydantic import ValidationError

    from shared.schemas import TaskSpec
    from shared.tasks import loss_spec_for

    spec = TaskSpec(kind="spin", bases=["a"], loss_form="steady")
    assert loss_spec_for(spec).form == "steady"
    assert loss_spec_for(TaskSpec(kind="spin", bases=["a"])).form == "instant"
    with pytest.raises(ValidationError, match="custom task weighs its own terms"):
        TaskSpec(kind="custom", bases=["a"], loss_terms=[{"term": "final_z"}], loss_form="steady")
