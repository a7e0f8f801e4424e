"""Named fidelities: the lattice a flight is run on, relative to its spec's own.

An optimiser flies every sample on the task's lattice (``optimise``); a design worth
keeping is flown again on a finer one (``validate``) to see whether what the optimiser
found survives better physics (docs/fidelity.md §5). A fidelity changes only the lattice:
the box, the seed's size, the mass model, the flight's duration and its sampling times stay
(:meth:`shared.schemas.SimulationSpec.refined`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from shared.registry import lookup
from shared.schemas import SimulationSpec


@dataclass(frozen=True)
class Fidelity:
    """A lattice ``refine`` times finer in space and time than the spec's."""

    name: str
    refine: float
    description: str

    def apply(self, spec: SimulationSpec, limits: Any = None) -> SimulationSpec:
        """``spec`` at this fidelity (InvalidInput where the factor gives no whole grid)."""
        return spec.refined(self.refine, limits)


FIDELITIES: dict[str, Fidelity] = {
    "optimise": Fidelity("optimise", 1.0, "the task's own lattice (41³ by default)"),
    "validate": Fidelity(
        "validate",
        1.5,
        "1.5× finer in space and time (61³, 4.5 cells a template unit, dx 3.33 mm, "
        "dt 66.7 µs by default): about 5× the cost of a sample",
    ),
}
"""The named fidelities. ``validate`` is 1.5× rather than 2×: at 1.5× the chord gets half as
many cells again, at a fifth of 2×'s cost (factor⁴: 5× a sample against 16×)."""

VALIDATION = "validate"
"""The fidelity a study's chosen designs are flown again at."""


def get_fidelity(name: str) -> Fidelity:
    """The fidelity, or UnknownKey naming the known ones."""
    return lookup(FIDELITIES, name, "fidelity", "known fidelities")
