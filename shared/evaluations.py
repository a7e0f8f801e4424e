"""The evaluation a study reports to a task's server: every design flown again under the
same fresh α, each design's mean and spread, and the optimised design's paired comparisons
(``services.paired``). The dashboard's task page reads it back."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from shared.contract import Contract, Finite
from shared.schemas import DISPLAY_NAME_PATTERN

Verdict = Literal["better", "worse", "not distinguishable"]
"""A paired comparison's verdict (``services.paired``): better only where its 95 % interval
lies wholly below zero."""


class PairedComparison(Contract):
    """One design against a reference over the launches both flew (``services.paired``)."""

    reference: str = Field(min_length=1, max_length=200, pattern=DISPLAY_NAME_PATTERN)
    """The reference design's label: ``base:NAME`` or ``start``."""
    pairs: int = Field(ge=0)
    mean_difference: Finite | None = None
    relative_change: Finite | None = None
    ci95: tuple[Finite, Finite] | None = Field(None, description="of the relative change")
    p_value: float | None = Field(None, ge=0.0, le=1.0)
    verdict: Verdict


class DesignEvaluation(Contract):
    """One design of an evaluation: its mean loss and spread over its re-flights."""

    label: str = Field(min_length=1, max_length=200, pattern=DISPLAY_NAME_PATTERN)
    weights: dict[str, Finite] = Field(default_factory=dict, max_length=64)
    mean: Finite | None = None
    spread: Finite | None = None
    done: int = Field(ge=0)
    flights: int = Field(ge=0)


class TaskEvaluation(Contract):
    """A task's evaluation as a study reports it to the task's server: every design flown
    again under the same fresh α, and the optimised design's paired comparisons."""

    reflights: int = Field(ge=1, le=10_000)
    designs: list[DesignEvaluation] = Field(max_length=200)
    best_base: str | None = Field(None, max_length=200)
    comparison: PairedComparison | None = None
    """The optimised design against the best base."""
    against_start: PairedComparison | None = None
