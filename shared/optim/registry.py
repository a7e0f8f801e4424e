"""Optimisers by name: build one for a task spec, or restore one from its state."""

from __future__ import annotations

from typing import Any

from shared.errors import ConfigurationError, InvalidInput
from shared.optim.batch import BatchOptimizer
from shared.optim.cmaes import CMAESOptimizer
from shared.optim.random_search import RandomSearch
from shared.optim.tpe import TPEOptimizer
from shared.optim.zerograds import ZeroGradsOptimizer
from shared.optimizer_spec import OPTIONS_MODELS
from shared.registry import lookup
from shared.schemas import TaskSpec

OPTIMIZERS: dict[str, type[BatchOptimizer]] = {
    cls.name: cls for cls in (ZeroGradsOptimizer, RandomSearch, CMAESOptimizer, TPEOptimizer)
}
"""Every optimiser kind, by its OptimizerSpec name: the implementations of the kinds the
contract names (:data:`shared.optimizer_spec.OPTIONS_MODELS`), each reading its model."""

if {k: c.options_model for k, c in OPTIMIZERS.items()} != OPTIONS_MODELS:
    raise ConfigurationError(
        "the optimisers and the kinds of OptimizerSpec disagree: "
        f"{sorted(OPTIMIZERS)} against {sorted(OPTIONS_MODELS)}"
    )


VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "zerograds": ("zerograds", {}),
    "zerograds_replay": ("zerograds", {"replay": True}),
    "random": ("random", {}),
    "cmaes": ("cmaes", {}),
    "tpe": ("tpe", {}),
}
"""Optimisers compared side by side: name -> (optimiser kind, options beyond its defaults)."""


def variant(name: str) -> tuple[str, dict[str, Any]]:
    """(kind, options) of a compared optimiser, or :class:`UnknownKey` naming the known ones."""
    return lookup(VARIANTS, name, "optimiser variant")


def optimizer_class(kind: str) -> type[BatchOptimizer]:
    """The class of an optimiser kind, or :class:`UnknownKey` naming the known kinds."""
    return lookup(OPTIMIZERS, kind, "optimiser")


def make_optimizer(spec: TaskSpec) -> BatchOptimizer:
    """A fresh optimiser for the task, at iteration 0 with its first batch pending."""
    return optimizer_class(spec.optimizer.kind)(spec)


def restore_optimizer(spec: TaskSpec, state: dict[str, Any]) -> BatchOptimizer:
    """The optimiser that ``state`` (from ``state_dict()``) was taken of, for this spec."""
    kind = state.get("kind") if isinstance(state, dict) else None
    if kind != spec.optimizer.kind:
        raise InvalidInput(
            f"optimiser state is of kind {kind!r}, the task asks for {spec.optimizer.kind!r}"
        )
    return optimizer_class(spec.optimizer.kind).from_state(spec, state)
