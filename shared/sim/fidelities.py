"""Named fidelities: the lattice a flight is run on, relative to its spec's own.

An optimiser flies every sample on the task's lattice (``optimise``); a design worth
keeping is flown again on a finer one (``validate``) to see whether what the optimiser
found survives better physics (docs/fidelity.md §5). A fidelity changes only the lattice:
the box, the seed's size, the mass model, the flight's duration and its sampling times stay
(:meth:`shared.schemas.SimulationSpec.refined`). The ``nested`` fidelities refine only the
air about the seed: finer levels inside the task's box (docs/studies/refinement.md), each
block fitted to the seed it flies.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from shared.registry import lookup
from shared.schemas import SimulationSpec


@dataclass(frozen=True)
class Fidelity:
    """A lattice ``refine`` times finer in space and time than the spec's, with ``levels``
    nested levels (1: uniform) fitted to the seed."""

    name: str
    refine: float
    description: str
    levels: int = 1

    def apply(self, spec: SimulationSpec, limits: Any = None) -> SimulationSpec:
        """``spec`` at this fidelity (InvalidInput where the factor gives no whole grid, or
        where the spec already nests levels and this fidelity would nest others)."""
        fine = spec.refined(self.refine, limits)
        if self.levels == 1:
            return fine
        if spec.levels != 1:
            from shared.errors import InvalidInput

            raise InvalidInput(
                f"the {self.name!r} fidelity nests {self.levels} levels in a uniform lattice; "
                f"this spec has {spec.levels} already"
            )
        nested = {**fine.model_dump(), "levels": self.levels, "level_cells": "fit"}
        return SimulationSpec.model_validate(nested)


FIDELITIES: dict[str, Fidelity] = {
    "optimise": Fidelity("optimise", 1.0, "the task's own lattice (41³ by default)"),
    "validate": Fidelity(
        "validate",
        1.5,
        "1.5× finer in space and time (61³, 4.5 cells a template unit, dx 3.33 mm, "
        "dt 66.7 µs by default): about 5× the cost of a sample",
    ),
    "nested2": Fidelity(
        "nested2",
        1.0,
        "the task's box with one finer level about the seed (2× at the seed, the block "
        "fitted to it): a 0.8-s flight of seed30 as uniform 81³ flies it, at about half its CPU "
        "time (docs/studies/refinement.md §2.5, §3.5)",
        levels=2,
    ),
    "nested3": Fidelity(
        "nested3",
        1.0,
        "the task's box with two finer levels about the seed (4× at the seed; the finest "
        "fitted to it, level 1 to the finest): about 25 CPU minutes for 1 s of a natural "
        "single wing on 41³ on one core (docs/studies/refinement.md §2.5)",
        levels=3,
    ),
}
"""The named fidelities. ``validate`` is 1.5× rather than 2×: at 1.5× the chord gets half as
many cells again, at a fifth of 2×'s cost (factor⁴: 5× a sample against 16×)."""

VALIDATION = "validate"
"""The fidelity a study's chosen designs are flown again at."""


def get_fidelity(name: str) -> Fidelity:
    """The fidelity, or UnknownKey naming the known ones."""
    return lookup(FIDELITIES, name, "fidelity", "known fidelities")
