"""Random search: uniform points of the weight space, the lowest single loss wins."""

from __future__ import annotations

from typing import Any, ClassVar

from shared.optim.batch import BatchOptimizer, Outcome, Point
from shared.optimizer_spec import OptimizerOptions, RandomSearchOptions


class RandomSearch(BatchOptimizer):
    """``probes + 1`` uniform points per iteration (the same batch size as ZeroGrads)."""

    name: ClassVar[str] = "random"
    options_model: ClassVar[type[OptimizerOptions]] = RandomSearchOptions

    def _init_fresh(self) -> None:
        pass

    def _propose(self) -> list[Point]:
        xs = self.space.sample_uniform(self._rng, self.options.probes + 1)
        return [Point(x, "probe") for x in xs]

    def _advance(self, outcomes: list[Outcome]) -> None:
        pass  # the base class keeps the best observation

    def _impl_state(self) -> dict[str, Any]:
        return {}

    def _load_impl(self, state: dict[str, Any]) -> None:
        pass
