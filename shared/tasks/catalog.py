"""The design tasks of the paper (Sec. 9; docs/architecture.md §6) and the custom task.

A :class:`DesignTask` knows its default simulation length, its distribution p(α) of initial
conditions and its loss. Every loss is a weighted sum of terms of
:mod:`shared.tasks.terms`; the paper's tasks fix theirs, the custom task takes them from
the task spec.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from shared.errors import InvalidInput
from shared.registry import lookup
from shared.schemas import AlphaDistribution, LossForm, LossTerm, SimulationSpec, TaskKind
from shared.sim.trajectory import Trajectory
from shared.sim.units import LatticeUnits
from shared.tasks.sampling import fixed_box, symmetric_box
from shared.tasks.terms import check_terms, evaluate_terms, weighted_sum

SHORT_FLIGHT_STEPS = 10_000
"""Lattice steps of the descent and spin tasks (1 s at dt = 1e-4 s)."""
LONG_FLIGHT_STEPS = 40_000
"""Lattice steps of the distance task (4 s)."""
RELEASE_EULER_HALF_WIDTH = 0.005
"""rad: each Euler angle of a release from rest is uniform in ±this (Sec. 9.1, 9.2)."""
THROW_EULER_HALF_WIDTH = 0.6
"""rad: each Euler angle of the distance throw is uniform in ±this (Sec. 9.3)."""
THROW_VELOCITY = (10.0, 0.0, 0.0)
"""m/s: the distance task's launch along +x (Sec. 9.3)."""
BOOMERANG_STEPS = 8_000
"""Lattice steps of the boomerang task (0.8 s), as the public code flies it (the paper's
text says 10,000)."""
BOOMERANG_EULER = (math.pi / 2, 0.0, 0.0)
"""rad: the boomerang's launch pose, Rx(π/2): the template's y axis (a wing's span) turns
vertical and its plane becomes the x–z plane, so the spin about +y is about the plane's
normal, the axis of largest inertia (the public code's launch)."""
BOOMERANG_VELOCITY = (5.0, 0.0, 2.5)
"""m/s: the boomerang task's launch, the public code's (0.1, 0, 0.05) lattice units at the
default units (the paper's text says (5, 0, 10))."""
BOOMERANG_ANGULAR_MOMENTUM_LATTICE = 1e3
"""The boomerang's angular momentum about +y, in lattice units (Sec. 9.4)."""


def _release_alpha(_: SimulationSpec) -> AlphaDistribution:
    return AlphaDistribution(euler=symmetric_box(RELEASE_EULER_HALF_WIDTH))


def _throw_alpha(_: SimulationSpec) -> AlphaDistribution:
    return AlphaDistribution(
        euler=symmetric_box(THROW_EULER_HALF_WIDTH), velocity=fixed_box(THROW_VELOCITY)
    )


def _boomerang_alpha(simulation: SimulationSpec) -> AlphaDistribution:
    spin = BOOMERANG_ANGULAR_MOMENTUM_LATTICE * LatticeUnits.from_spec(simulation).angular_momentum
    return AlphaDistribution(
        euler=fixed_box(BOOMERANG_EULER),
        velocity=fixed_box(BOOMERANG_VELOCITY),
        angular_momentum=fixed_box((0.0, spin, 0.0)),
    )


@dataclass(frozen=True)
class DesignTask:
    """One kind of design task: simulation length, p(α) and loss."""

    kind: TaskKind
    description: str
    steps: int
    """Default lattice steps of one flight."""
    alpha_in_units: Callable[[SimulationSpec], AlphaDistribution]
    """p(α) under a simulation's units (the boomerang's spin is given in lattice units)."""
    fixed_terms: tuple[LossTerm, ...] = field(default=())
    """The loss of a paper task as the paper defines it (its ``instant`` form); empty for
    ``custom``, whose terms come from the spec."""
    steady_terms: tuple[LossTerm, ...] = field(default=())
    """The same loss averaged over the flight's tail (its ``steady`` form), where the
    paper's reads an instant; empty for ``custom``."""

    @property
    def default_simulation(self) -> SimulationSpec:
        """docs/architecture.md §5 defaults with this task's flight length."""
        return SimulationSpec.model_validate({"steps": self.steps})

    @property
    def default_alpha(self) -> AlphaDistribution:
        """p(α) at the default simulation's units."""
        return self.alpha_in_units(self.default_simulation)

    def alpha_for(self, simulation: SimulationSpec) -> AlphaDistribution:
        """p(α) for a flight simulated with ``simulation``'s units."""
        return self.alpha_in_units(simulation)

    def terms(
        self, terms: Sequence[LossTerm] = (), form: LossForm = "instant"
    ) -> tuple[LossTerm, ...]:
        """The loss terms in force: the fixed ones of ``form``, or the given ones for
        ``custom`` (whose only form is its terms: ``instant``)."""
        if self.fixed_terms:
            if terms:
                raise InvalidInput(
                    f"loss terms are only accepted by the custom task, not {self.kind!r}"
                )
            return self.steady_terms if form == "steady" else self.fixed_terms
        if form != "instant":
            raise InvalidInput("a custom task has no steady form: it weighs its own terms")
        if not terms:
            raise InvalidInput("a custom task needs at least one loss term")
        check_terms(terms)
        return tuple(terms)

    def loss(
        self, trajectory: Trajectory, terms: Sequence[LossTerm] = (), form: LossForm = "instant"
    ) -> float:
        """The loss of one flight (lower is better); NaN if the flight holds NaN."""
        return weighted_sum(trajectory, self.terms(terms, form))

    def metrics(self, trajectory: Trajectory) -> dict[str, float]:
        """Every term of the vocabulary, for reports and dashboards."""
        return evaluate_terms(trajectory)


def _terms(*pairs: tuple[str, float]) -> tuple[LossTerm, ...]:
    return tuple(LossTerm(term=name, coefficient=c) for name, c in pairs)


TASKS: dict[str, DesignTask] = {
    "descent": DesignTask(
        "descent",
        "fall as little as possible: −z of the centre of mass at the end (Sec. 9.1)",
        SHORT_FLIGHT_STEPS,
        _release_alpha,
        _terms(("final_z", -1.0)),
        _terms(("tail_descent_speed", 1.0)),
    ),
    "spin": DesignTask(
        "spin",
        "spin fast about the vertical: −|ω_z| at the end (Sec. 9.2)",
        SHORT_FLIGHT_STEPS,
        _release_alpha,
        _terms(("abs_final_omega_z", -1.0)),
        _terms(("tail_abs_omega_z", -1.0)),
    ),
    "distance": DesignTask(
        "distance",
        "fly far and high with little drift: −x − z + |y| at the end (Sec. 9.3)",
        LONG_FLIGHT_STEPS,
        _throw_alpha,
        _terms(("final_x", -1.0), ("final_z", -1.0), ("abs_final_y", 1.0)),
        _terms(("tail_x", -1.0), ("tail_z", -1.0), ("tail_abs_y", 1.0)),
    ),
    "boomerang": DesignTask(
        "boomerang",
        "come back: thrown upright and spinning, the change of the distance from the "
        "start's vertical axis over the second half of the flight (Sec. 9.4)",
        BOOMERANG_STEPS,
        _boomerang_alpha,
        _terms(("axis_distance_second_half", 1.0)),
        _terms(("axis_distance_tail_change", 1.0)),
    ),
    "custom": DesignTask(
        "custom",
        "a weighted sum of terms from the vocabulary, released from rest",
        SHORT_FLIGHT_STEPS,
        _release_alpha,
    ),
}
"""Every task kind, by name."""


def get_task(kind: str) -> DesignTask:
    """The task of this kind, or :class:`UnknownKey` naming the known kinds."""
    return lookup(TASKS, kind, "task kind", "known kinds")
