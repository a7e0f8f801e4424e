"""CMA-ES (pycma) behind the ask/tell contract.

CMA-ES searches the unit cube [0, 1]ⁿ (pycma's bound transform keeps its samples there);
a sample becomes weights through :meth:`WeightSpace.normalise`. In the arbitrary mode a
sample whose sum exceeds 2 is evaluated at its projection and told its loss plus a
penalty, spread × (distance / σ)², so that the search does not drift outside the space.
A generation is ``probes + 1`` samples, the batch size of the other optimisers.

pycma's state is a large Python object; it is not serialised. pycma draws all its normal
numbers through the ``randn`` option, which here is a generator seeded from the task, so
the state is the told history alone: a restore replays it (ask, check that the samples
match, tell) into a fresh instance.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any, ClassVar

import numpy as np

from shared.errors import InvalidInput
from shared.optim.batch import BatchOptimizer, Outcome, Point
from shared.optim.codec import derived_seed
from shared.optimizer_spec import CMAESOptions, OptimizerOptions
from shared.schemas import ShapeWeights, WeightMode

_CMA_STREAM = 2
"""Stream index of pycma's normal numbers, apart from the α generator."""
_NEVER_STOP = {
    "tolfun": 0,
    "tolfunhist": 0,
    "tolflatfitness": math.inf,
    "tolx": 0,
    "tolstagnation": 10**9,
}
"""The budget, not pycma's termination tests, ends a run."""


class CMAESOptimizer(BatchOptimizer):
    """CMA-ES over the unit cube, mapped into the weight space."""

    name: ClassVar[str] = "cmaes"
    options_model: ClassVar[type[OptimizerOptions]] = CMAESOptions
    own: CMAESOptions

    def _init_fresh(self) -> None:
        self._history: list[dict[str, Any]] = []
        self._last_mean_loss: float | None = None
        self._es = self._new_es()

    def _new_es(self) -> Any:
        import cma

        normals = np.random.Generator(np.random.PCG64(derived_seed(self.options.seed, _CMA_STREAM)))
        options = {
            "bounds": [0.0, 1.0],
            "popsize": self.options.probes + 1,
            "randn": lambda *shape: normals.standard_normal(shape),
            "seed": math.nan,  # never touch numpy's global generator
            "verbose": -9,
            **_NEVER_STOP,
        }
        start = self.space.start(self.spec.initial_weights)
        return cma.CMAEvolutionStrategy(start.tolist(), float(self.own.sigma), options)

    def _propose(self) -> list[Point]:
        population = self._es.ask()
        return [
            Point(
                self.space.normalise(np.asarray(raw)),
                "probe",
                {"raw": np.asarray(raw).tolist(), "j": j},
            )
            for j, raw in enumerate(population)
        ]

    def _advance(self, outcomes: list[Outcome]) -> None:
        by_point: dict[int, list[float]] = defaultdict(list)
        raws: dict[int, list[float]] = {}
        for out in outcomes:
            j = int(out.candidate.meta["j"])
            raws[j] = out.candidate.meta["raw"]
            if out.loss is not None:
                by_point[j].append(out.loss)
        population = [raws[j] for j in sorted(raws)]
        losses = [float(np.mean(by_point[j])) if by_point[j] else None for j in sorted(raws)]
        record = {"X": population, "f": self._told_values(population, losses)}
        self._tell_record(record)
        self._history.append(record)

    def _told_values(
        self, population: list[list[float]], losses: list[float | None]
    ) -> list[float] | None:
        """What CMA-ES is told: losses plus the bound penalty, failures ranked last."""
        finite = [f for f in losses if f is not None]
        if not finite:
            return None
        spread = max(finite) - min(finite) or max(abs(max(finite)), 1.0)
        values = []
        for raw, loss in zip(population, losses, strict=True):
            if loss is None:
                values.append(max(finite) + 2.0 * spread)
                continue
            penalty = 0.0
            if self.space.mode is WeightMode.arbitrary:
                r = np.clip(np.asarray(raw), 0.0, 1.0)
                dist = float(np.linalg.norm(r - self.space.normalise(r)))
                penalty = spread * (dist / self._es.sigma) ** 2
            values.append(loss + penalty)
        return values

    def _tell_record(self, record: dict[str, Any]) -> None:
        """Tell one generation (a generation without any loss is asked again instead)."""
        if record["f"] is None:
            return
        self._es.tell([np.asarray(x) for x in record["X"]], record["f"])
        self._last_mean_loss = float(np.mean(record["f"]))

    def best(self) -> tuple[ShapeWeights, float | None]:
        """The distribution mean (in the space) and the mean told loss of the last generation."""
        mean = np.asarray(self._es.result.xfavorite, dtype=np.float64)
        return self.space.weights(self.space.normalise(mean)), self._last_mean_loss

    def _impl_state(self) -> dict[str, Any]:
        return {"history": self._history}

    def _load_impl(self, state: dict[str, Any]) -> None:
        self._history = list(state["history"])
        self._last_mean_loss = None
        self._es = self._new_es()
        for record in self._history:
            self._check_replay(self._es.ask(), record["X"])
            self._tell_record(record)
        if not self.finished:
            rows = {int(c.meta["j"]): c.meta["raw"] for c in self._pending}
            self._check_replay(self._es.ask(), [rows[j] for j in sorted(rows)])

    @staticmethod
    def _check_replay(asked: list[np.ndarray], recorded: list[list[float]]) -> None:
        if not np.array_equal(np.asarray(asked), np.asarray(recorded)):
            raise InvalidInput("CMA-ES state does not replay: the stored history is inconsistent")
