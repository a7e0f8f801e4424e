"""The vocabulary of loss terms: named scalars of a simulated flight.

Every loss of samara — the paper's four tasks and any custom one — is a weighted sum of
these terms (a coefficient times a named quantity). Users pick names from this fixed
vocabulary; no user code is ever evaluated. The start of every trajectory is the origin,
z points up, units are SI.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from shared.errors import InvalidInput, UnknownKey
from shared.schemas import LossTerm
from shared.sim.trajectory import TAIL_FRACTION, Trajectory


@dataclass(frozen=True)
class Term:
    """One named quantity of a flight."""

    name: str
    unit: str
    doc: str
    value: Callable[[Trajectory], float]


def _time_mean(t: np.ndarray, values: np.ndarray) -> float:
    """Trapezoidal time average of ``values`` (n,) over ``t`` (n,); the value itself if n = 1."""
    duration = float(t[-1] - t[0])
    if len(values) < 2 or duration <= 0:
        return float(values[-1])
    return float(np.trapezoid(values, t) / duration)


def _mean_descent_speed(tr: Trajectory) -> float:
    duration = float(tr.t[-1] - tr.t[0])
    if duration <= 0:
        return 0.0
    return float((tr.position[0, 2] - tr.position[-1, 2]) / duration)


def _final_tilt(tr: Trajectory) -> float:
    # The body z axis in world coordinates is the third column of the rotation.
    cos_tilt = float(np.clip(tr.rotation[-1, 2, 2], -1.0, 1.0))
    return float(np.arccos(cos_tilt))


def _axis_distance_second_half(tr: Trajectory) -> float:
    # the position halfway through the flight, interpolated between the recorded samples
    half = 0.5 * float(tr.t[0] + tr.t[-1])
    x, y = (float(np.interp(half, tr.t, tr.position[:, k])) for k in (0, 1))
    return float(np.hypot(tr.position[-1, 0], tr.position[-1, 1]) - np.hypot(x, y))


def _tail_mean(tr: Trajectory, values: np.ndarray) -> float:
    """Mean of ``values`` (n,) over the samples of the flight's tail (:meth:`Trajectory.tail`)."""
    return float(values[tr.tail()].mean())


def _tail_descent_speed(tr: Trajectory) -> float:
    # height lost over the tail's duration: the time average of −v_z there, read off the
    # positions (exact for any sampling), not off the velocities at the samples
    tail = tr.tail()
    t, z = tr.t[tail], tr.position[tail, 2]
    duration = float(t[-1] - t[0])
    if duration <= 0:
        return float(-tr.velocity[-1, 2])
    return float((z[0] - z[-1]) / duration)


HALFWAY_WINDOW = (0.5 - TAIL_FRACTION, 0.5)
"""Share of the flight, from its start, that the steady boomerang loss averages over before
halfway: as long as the tail, and centred half a flight before it, as the paper's two
instants (halfway and the end) are half a flight apart."""


def _axis_distance_tail_change(tr: Trajectory) -> float:
    d = np.hypot(tr.position[:, 0], tr.position[:, 1])
    t0, duration = float(tr.t[0]), float(tr.t[-1] - tr.t[0])
    lo, hi = (t0 + f * duration for f in HALFWAY_WINDOW)
    before = (tr.t >= lo) & (tr.t <= hi)
    if not before.any():  # too few samples: the one nearest the window's middle
        before = np.arange(len(tr.t)) == int(np.argmin(np.abs(tr.t - 0.5 * (lo + hi))))
    return _tail_mean(tr, d) - float(d[before].mean())


def _path_length(tr: Trajectory) -> float:
    return float(np.linalg.norm(np.diff(tr.position, axis=0), axis=1).sum())


_TERMS: tuple[Term, ...] = (
    Term(
        "final_x", "m", "x of the centre of mass at the end", lambda tr: float(tr.position[-1, 0])
    ),
    Term(
        "final_y", "m", "y of the centre of mass at the end", lambda tr: float(tr.position[-1, 1])
    ),
    Term(
        "final_z",
        "m",
        "z (height) of the centre of mass at the end",
        lambda tr: float(tr.position[-1, 2]),
    ),
    Term("abs_final_x", "m", "|x| at the end", lambda tr: abs(float(tr.position[-1, 0]))),
    Term(
        "abs_final_y",
        "m",
        "|y| at the end (sideways drift)",
        lambda tr: abs(float(tr.position[-1, 1])),
    ),
    Term(
        "axis_distance",
        "m",
        "horizontal distance of the end from the start's vertical axis",
        lambda tr: float(np.hypot(tr.position[-1, 0], tr.position[-1, 1])),
    ),
    Term(
        "axis_distance_second_half",
        "m",
        "distance from the start's vertical axis at the end minus that halfway through",
        _axis_distance_second_half,
    ),
    Term(
        "start_distance",
        "m",
        "straight-line distance of the end from the start",
        lambda tr: float(np.linalg.norm(tr.position[-1] - tr.position[0])),
    ),
    Term("path_length", "m", "length of the centre of mass's path", _path_length),
    Term(
        "max_height",
        "m",
        "highest z reached above the start",
        lambda tr: float(np.max(tr.position[:, 2]) - tr.position[0, 2]),
    ),
    Term(
        "mean_descent_speed",
        "m/s",
        "height lost per second over the whole flight",
        _mean_descent_speed,
    ),
    Term("final_speed", "m/s", "|v| at the end", lambda tr: float(np.linalg.norm(tr.velocity[-1]))),
    Term("final_omega_x", "rad/s", "ω_x at the end", lambda tr: float(tr.angular_velocity[-1, 0])),
    Term("final_omega_y", "rad/s", "ω_y at the end", lambda tr: float(tr.angular_velocity[-1, 1])),
    Term("final_omega_z", "rad/s", "ω_z at the end", lambda tr: float(tr.angular_velocity[-1, 2])),
    Term(
        "abs_final_omega_z",
        "rad/s",
        "|ω_z| at the end (spin about the vertical)",
        lambda tr: abs(float(tr.angular_velocity[-1, 2])),
    ),
    Term(
        "final_omega_norm",
        "rad/s",
        "|ω| at the end",
        lambda tr: float(np.linalg.norm(tr.angular_velocity[-1])),
    ),
    Term(
        "mean_abs_omega_z",
        "rad/s",
        "time average of |ω_z| over the flight",
        lambda tr: _time_mean(tr.t, np.abs(tr.angular_velocity[:, 2])),
    ),
    Term(
        "tail_abs_omega_z",
        "rad/s",
        f"mean |ω_z| over the last {TAIL_FRACTION:.0%} of the flight (a steady spin, not one "
        "instant of a wobble)",
        lambda tr: float(np.abs(tr.angular_velocity[tr.tail(), 2]).mean()),
    ),
    Term(
        "tail_descent_speed",
        "m/s",
        f"height lost per second over the last {TAIL_FRACTION:.0%} of the flight (a steady "
        "descent, past the release)",
        _tail_descent_speed,
    ),
    Term(
        "tail_x",
        "m",
        f"mean x of the centre of mass over the last {TAIL_FRACTION:.0%} of the flight",
        lambda tr: _tail_mean(tr, tr.position[:, 0]),
    ),
    Term(
        "tail_z",
        "m",
        f"mean z of the centre of mass over the last {TAIL_FRACTION:.0%} of the flight",
        lambda tr: _tail_mean(tr, tr.position[:, 2]),
    ),
    Term(
        "tail_abs_y",
        "m",
        f"mean |y| over the last {TAIL_FRACTION:.0%} of the flight (sideways drift)",
        lambda tr: _tail_mean(tr, np.abs(tr.position[:, 1])),
    ),
    Term(
        "axis_distance_tail_change",
        "m",
        f"mean distance from the start's vertical axis over the last {TAIL_FRACTION:.0%} of "
        f"the flight minus its mean over {HALFWAY_WINDOW[0]:.0%}–{HALFWAY_WINDOW[1]:.0%} of it",
        _axis_distance_tail_change,
    ),
    Term(
        "final_tilt",
        "rad",
        "angle between the body's z axis and the vertical at the end",
        _final_tilt,
    ),
)

TERMS: dict[str, Term] = {term.name: term for term in _TERMS}
"""Every term a loss may use, by name."""


def term_names() -> list[str]:
    """The vocabulary, in a stable order."""
    return [term.name for term in _TERMS]


def check_terms(terms: Iterable[LossTerm]) -> None:
    """Refuse a term list with a name outside the vocabulary (:class:`UnknownKey`)."""
    unknown = sorted({t.term for t in terms} - TERMS.keys())
    if unknown:
        raise UnknownKey(
            f"unknown loss term(s): {', '.join(unknown)}; known terms: {', '.join(term_names())}"
        )


def _check_trajectory(trajectory: Trajectory) -> None:
    n = len(trajectory.t)
    if n == 0:
        raise InvalidInput("the trajectory is empty")
    for name in ("position", "velocity", "angular_velocity"):
        if getattr(trajectory, name).shape != (n, 3):
            raise InvalidInput(f"trajectory.{name} must have shape ({n}, 3)")
    if trajectory.rotation.shape != (n, 3, 3):
        raise InvalidInput(f"trajectory.rotation must have shape ({n}, 3, 3)")


def weighted_sum(trajectory: Trajectory, terms: Sequence[LossTerm]) -> float:
    """Σ coefficient × term value over ``terms`` (may be NaN if the flight is)."""
    if not terms:
        raise InvalidInput("a loss needs at least one term")
    check_terms(terms)
    _check_trajectory(trajectory)
    return float(sum(t.coefficient * TERMS[t.term].value(trajectory) for t in terms))


def evaluate_terms(trajectory: Trajectory) -> dict[str, float]:
    """Every term of the vocabulary for one flight: the metrics a sample reports."""
    _check_trajectory(trajectory)
    return {term.name: term.value(trajectory) for term in _TERMS}
