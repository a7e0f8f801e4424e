"""Optuna's TPE behind the ask/tell contract.

TPE searches the unit cube [0, 1]ⁿ (one float parameter per base, named by its seed key); a
point becomes weights through :meth:`WeightSpace.normalise`. Failed samples are told as
failed trials, which TPE leaves out of its model.

Optuna's study is not serialised. Each iteration builds a fresh in-memory study from the
told trials and a TPE sampler seeded from (task seed, iteration), so an optimiser restored
from its history asks exactly what the original would have.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from shared.optim.batch import BatchOptimizer, Outcome, Point
from shared.optim.codec import derived_seed
from shared.optimizer_spec import OptimizerOptions, TPEOptions


class TPEOptimizer(BatchOptimizer):
    """Tree-structured Parzen estimator (Optuna defaults), ``probes + 1`` trials an iteration."""

    name: ClassVar[str] = "tpe"
    options_model: ClassVar[type[OptimizerOptions]] = TPEOptions

    def _init_fresh(self) -> None:
        self._trials: list[dict[str, Any]] = []

    def _propose(self) -> list[Point]:
        import optuna
        from optuna.distributions import BaseDistribution, FloatDistribution
        from optuna.trial import TrialState, create_trial

        optuna.logging.set_verbosity(optuna.logging.WARNING)  # a told trial logs at INFO
        distributions: dict[str, BaseDistribution] = {
            key: FloatDistribution(0.0, 1.0) for key in self.space.bases
        }
        sampler = optuna.samplers.TPESampler(seed=derived_seed(self.options.seed, self._iteration))
        study = optuna.create_study(direction="minimize", sampler=sampler)
        study.add_trials(
            [
                create_trial(
                    params=dict(zip(self.space.bases, t["raw"], strict=True)),
                    distributions=distributions,
                    value=t["f"],
                    state=TrialState.COMPLETE if t["f"] is not None else TrialState.FAIL,
                )
                for t in self._trials
            ]
        )
        points = []
        for j in range(self.options.probes + 1):
            trial = study.ask(distributions)
            raw = [float(trial.params[key]) for key in self.space.bases]
            points.append(
                Point(self.space.normalise(np.asarray(raw)), "probe", {"raw": raw, "j": j})
            )
        return points

    def _advance(self, outcomes: list[Outcome]) -> None:
        losses: dict[int, list[float]] = {}
        raws: dict[int, list[float]] = {}
        for out in outcomes:
            j = int(out.candidate.meta["j"])
            raws[j] = out.candidate.meta["raw"]
            losses.setdefault(j, [])
            if out.loss is not None:
                losses[j].append(out.loss)
        for j in sorted(raws):
            f = float(np.mean(losses[j])) if losses[j] else None
            self._trials.append({"raw": raws[j], "f": f})

    def _impl_state(self) -> dict[str, Any]:
        return {"trials": self._trials}

    def _load_impl(self, state: dict[str, Any]) -> None:
        self._trials = list(state["trials"])
