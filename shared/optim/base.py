"""The optimiser contract every optimiser of samara implements.

Call order, one iteration at a time::

    opt = make_optimizer(task_spec)          # or Optimizer.from_state(task_spec, state)
    while not opt.finished:
        batch = opt.ask()                    # the iteration's samples (centre and probes)
        ... evaluate each Sample anywhere (inline, RQ workers) ...
        opt.tell([Evaluation(sample, status, loss), ...])   # every sample of the batch once
        state = opt.state_dict()             # JSON-able; persist it with the task

Invariants:
- ``ask`` is only called when the previous batch has been told completely; calling it twice
  in a row returns the same batch (the pending batch is part of the state).
- ``tell`` accepts failed and diverged evaluations (``loss`` None); an optimiser redraws or
  skips them by its own policy, never crashes on them. An :attr:`Evaluation.infeasible` one
  (diverged, or refused as an infeasible design) is a fact about its design.
- ``state_dict`` captures everything, RNG included: ``from_state(spec, opt.state_dict())``
  asks exactly what ``opt`` would have asked next. The state is plain JSON (no pickle).
- Every weight vector an optimiser asks for lies inside its weight mode's bounds.
- Seeded and deterministic: the same spec and the same told losses give the same asks,
  whatever order the evaluations of a batch are told in.
- A batch may be followed by a *redraw* batch of the same iteration: samples that replace
  diverged ones (keys end in ``-r1``, ``-r2``…). ``iteration`` does not move until the
  iteration is complete.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, Literal

from shared.schemas import (
    INFEASIBLE_METRIC,
    InitialCondition,
    OptimizerRole,
    ShapeWeights,
    TaskSpec,
)


@dataclass(frozen=True)
class Sample:
    """One evaluation the optimiser wants: weights, an initial condition, its role."""

    key: str
    """Unique within the task, stable across restarts (e.g. ``"it3-p2"``)."""
    iteration: int
    role: OptimizerRole
    weights: ShapeWeights
    alpha: InitialCondition


@dataclass(frozen=True)
class Evaluation:
    """The outcome of one Sample, as told back to the optimiser."""

    sample: Sample
    status: Literal["done", "diverged", "failed"]
    loss: float | None = None
    metrics: dict[str, float] = field(default_factory=dict)

    @property
    def infeasible(self) -> bool:
        """The design cannot be flown as asked: its flight diverged, or it was refused as an
        :class:`~shared.errors.InfeasibleDesign` (status failed, ``INFEASIBLE_METRIC`` set).
        Such a sample has no loss, like any failed one, but it is not a failure of the
        system: a task's failure budget does not count it."""
        return self.status == "diverged" or bool(self.metrics.get(INFEASIBLE_METRIC))


class Optimizer(ABC):
    """Base of every ask/tell optimiser; see the module docstring for the call order."""

    def __init__(self, spec: TaskSpec) -> None:
        self.spec = spec

    @abstractmethod
    def ask(self) -> list[Sample]:
        """The samples of the current iteration (the same list until it is told)."""

    @abstractmethod
    def tell(self, evaluations: list[Evaluation]) -> None:
        """Take the outcomes of the current batch and advance one iteration."""

    @property
    @abstractmethod
    def iteration(self) -> int:
        """Index of the iteration the next ``ask`` belongs to (0-based)."""

    @property
    @abstractmethod
    def finished(self) -> bool:
        """True once the budget (iterations) is spent."""

    @abstractmethod
    def best(self) -> tuple[ShapeWeights, float | None]:
        """The optimiser's recommended weights and their (estimated) loss.

        The start (and ``None``) before any tell. What "best" means is each optimiser's
        own: the surrogate's current centre for ZeroGrads, the distribution mean for
        CMA-ES, the lowest single evaluation for random search and TPE.
        """

    @abstractmethod
    def state_dict(self) -> dict[str, Any]:
        """Everything needed to resume, as plain JSON-able data."""

    @classmethod
    @abstractmethod
    def from_state(cls, spec: TaskSpec, state: dict[str, Any]) -> Optimizer:
        """Rebuild an optimiser that continues exactly where ``state`` was taken."""
