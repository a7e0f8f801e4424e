"""What every samara optimiser shares: batches of points × α draws, redraws, JSON state.

A subclass proposes the points of an iteration (:meth:`BatchOptimizer._propose`), learns
from the iteration's outcomes (:meth:`BatchOptimizer._advance`) and serialises its own
part of the state. This class turns points into :class:`Sample`\\ s with their α draws and
keys, checks what is told, redraws diverged samples when the subclass allows it, keeps the
best observation and writes the common part of the state.
"""

from __future__ import annotations

import hashlib
import json
from abc import abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from shared.errors import Conflict, InvalidInput
from shared.optim.base import Evaluation, Optimizer, Sample
from shared.optim.codec import decode_rng, encode_rng
from shared.optim.space import WeightSpace
from shared.optimizer_spec import LEGACY_OPTIMIZER_DEFAULTS, OptimizerOptions
from shared.schemas import (
    SHAPE_INFEASIBLE_METRIC,
    InitialCondition,
    OptimizerRole,
    ShapeWeights,
    TaskSpec,
)
from shared.tasks.resolve import alpha_for, check_task_spec
from shared.tasks.sampling import nominal_alpha, sample_alpha

STATE_FORMAT = 1
"""Version of the state layout; a state of another version is refused."""

_UNFINGERPRINTED = ("name", "max_failures")
"""TaskSpec fields a state may be restored under when they changed (they steer nothing)."""

_NEWER_THAN_FULL_DIGEST = {"loss_form": "instant"}
"""TaskSpec fields added since states carried the whole-dump digest, with their defaults: a
spec at these values digests as it did before they existed."""


@dataclass
class Point:
    """A point an optimiser wants evaluated, before its α draws."""

    x: np.ndarray
    """(n,) float64, inside the weight space."""
    role: OptimizerRole
    meta: dict[str, Any] = field(default_factory=dict)
    """Plain-JSON facts the optimiser needs back at tell time (e.g. the raw probe draw)."""


@dataclass
class Candidate:
    """An asked sample and what its optimiser remembers about it."""

    sample: Sample
    x: np.ndarray
    meta: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {
            "key": self.sample.key,
            "iteration": self.sample.iteration,
            "role": self.sample.role,
            "x": [float(v) for v in self.x],
            "alpha": self.sample.alpha.model_dump(mode="json"),
            "meta": self.meta,
        }


@dataclass
class Outcome:
    """A told candidate: its loss, or None when it diverged or failed."""

    candidate: Candidate
    loss: float | None


def spec_fingerprint(spec: TaskSpec, *, with_defaults: bool = False) -> str:
    """A digest of everything in a TaskSpec that steers the optimiser.

    Fields at their default value are left out (at any depth), so that a later version that
    adds a field with a default keeps every stored state restorable. The optimiser's own
    options are digested beside its common fields, as when they were one flat model, so a
    state stored then stays valid. ``with_defaults``: the digest of the whole dump, as states
    were fingerprinted before; still accepted on restore.
    """
    data = spec.model_dump(mode="json", exclude_defaults=not with_defaults)
    for name in _UNFINGERPRINTED:
        data.pop(name, None)
    if with_defaults:
        for name, default in _NEWER_THAN_FULL_DIGEST.items():
            if data.get(name) == default:
                del data[name]
    optimizer = data.get("optimizer", {})
    own = optimizer.pop("options", {})
    if with_defaults:  # the flat model named every option, whichever the kind read
        own = {**LEGACY_OPTIMIZER_DEFAULTS, **own}
    optimizer.update(own)
    optimizer.pop("iterations", None)  # a longer budget keeps the state valid
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def _finite_loss(evaluation: Evaluation) -> float | None:
    if evaluation.status != "done" or evaluation.loss is None:
        return None
    loss = float(evaluation.loss)
    return loss if np.isfinite(loss) else None


class BatchOptimizer(Optimizer):
    """Base of the ask/tell optimisers: see the module docstring."""

    name: ClassVar[str]
    """The OptimizerSpec kind this class implements."""
    options_model: ClassVar[type[OptimizerOptions]] = OptimizerOptions
    """The model of this kind's own options (``OptimizerSpec.options``)."""
    own: OptimizerOptions
    """This task's own options, of ``options_model``."""

    def __init__(self, spec: TaskSpec, _state: dict[str, Any] | None = None) -> None:
        super().__init__(spec)
        check_task_spec(spec)
        self.options = spec.optimizer
        if not isinstance(spec.optimizer.options, self.options_model):
            raise InvalidInput(f"the options of a {self.name!r} optimiser are not its own")
        self.own = spec.optimizer.options
        self.space = WeightSpace(spec.bases, spec.mode, spec.weight_sum_max)
        self.alpha_distribution = alpha_for(spec)
        self._fixed_alpha = (
            nominal_alpha(self.alpha_distribution) if self.options.deterministic else None
        )
        if _state is None:
            self._rng = np.random.Generator(np.random.PCG64(self.options.seed))
            self._iteration = 0
            self._redraw_round = 0
            self._told = 0
            self._outcomes: list[Outcome] = []
            self._best: tuple[np.ndarray, float] | None = None
            self._init_fresh()
            self._pending = self._make_batch(self._propose()) if not self.finished else []
        else:
            self._load_common(_state)
            self._load_impl(_state["impl"])

    # -- hooks -------------------------------------------------------------------------

    @abstractmethod
    def _init_fresh(self) -> None:
        """Set up the optimiser's own state for iteration 0."""

    @abstractmethod
    def _propose(self) -> list[Point]:
        """The points of the current iteration (may use ``self._rng``)."""

    @abstractmethod
    def _advance(self, outcomes: list[Outcome]) -> None:
        """Learn from the complete iteration (failed samples have ``loss`` None)."""

    @abstractmethod
    def _impl_state(self) -> dict[str, Any]:
        """The optimiser's own part of the state, plain JSON."""

    @abstractmethod
    def _load_impl(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`_impl_state`."""

    def _redraw(self, candidate: Candidate, refused: bool) -> Point | None:
        """A replacement for a candidate that gave no loss (only called within
        ``max_redraws``); ``refused``: its design was refused for its shape, whatever the
        launch (``SHAPE_INFEASIBLE_METRIC``), so the same point would be refused again."""
        return None

    @property
    def max_redraws(self) -> int:
        """Rounds of replacing diverged samples by fresh ones within their iteration."""
        return 0

    # -- the contract ------------------------------------------------------------------

    @property
    def iteration(self) -> int:
        return self._iteration

    @property
    def finished(self) -> bool:
        return self._iteration >= self.options.iterations

    @property
    def evaluations_told(self) -> int:
        return self._told

    def ask(self) -> list[Sample]:
        return [c.sample for c in self._pending]

    def tell(self, evaluations: list[Evaluation]) -> None:
        if self.finished:
            raise Conflict("the optimiser has finished; nothing is pending")
        order = {c.sample.key: i for i, c in enumerate(self._pending)}
        told_keys = [e.sample.key for e in evaluations]
        missing = sorted(set(order) - set(told_keys))
        unexpected = sorted(set(told_keys) - set(order))
        if missing or unexpected or len(told_keys) != len(order):
            raise Conflict(
                "tell needs every pending sample exactly once"
                + (f"; missing: {', '.join(missing)}" if missing else "")
                + (f"; not pending: {', '.join(unexpected)}" if unexpected else "")
            )
        # Told order is the workers' finishing order: process in asked order to stay seeded.
        replacements: list[Point] = []
        replaced: list[Candidate] = []
        for evaluation in sorted(evaluations, key=lambda e: order[e.sample.key]):
            candidate = self._pending[order[evaluation.sample.key]]
            loss = _finite_loss(evaluation)
            self._told += 1
            if loss is None and self._redraw_round < self.max_redraws:
                refused = bool(evaluation.metrics.get(SHAPE_INFEASIBLE_METRIC))
                point = self._redraw(candidate, refused)
                if point is not None:
                    replacements.append(point)
                    replaced.append(candidate)
                    continue
            self._outcomes.append(Outcome(candidate, loss))
            if loss is not None and (self._best is None or loss < self._best[1]):
                self._best = (candidate.x.copy(), loss)
        if replacements:
            self._redraw_round += 1
            keys = [f"{c.sample.key.split('-r')[0]}-r{self._redraw_round}" for c in replaced]
            self._pending = self._make_batch(replacements, keys=keys, draws=1)
            return
        self._advance(self._outcomes)
        self._iteration += 1
        self._outcomes = []
        self._redraw_round = 0
        self._pending = self._make_batch(self._propose()) if not self.finished else []

    def best(self) -> tuple[ShapeWeights, float | None]:
        if self._best is None:
            return self.space.weights(self.space.start(self.spec.initial_weights)), None
        return self.space.weights(self._best[0]), self._best[1]

    # -- batches -----------------------------------------------------------------------

    def _alpha(self) -> InitialCondition:
        if self._fixed_alpha is not None:
            return self._fixed_alpha
        return sample_alpha(self.alpha_distribution, self._rng)

    def _make_batch(
        self, points: list[Point], keys: list[str] | None = None, draws: int | None = None
    ) -> list[Candidate]:
        """Candidates for ``points``: each with ``draws`` α draws (default: the spec's)."""
        draws = self.options.alpha_draws if draws is None else draws
        if keys is None:
            keys, probe = [], 0
            for point in points:
                if point.role == "center":
                    keys.append(f"it{self._iteration}-c")
                else:
                    keys.append(f"it{self._iteration}-p{probe}")
                    probe += 1
        batch: list[Candidate] = []
        for point, key in zip(points, keys, strict=True):
            weights = self.space.weights(point.x)
            for draw in range(draws):
                sample = Sample(
                    key=f"{key}a{draw}" if draws > 1 else key,
                    iteration=self._iteration,
                    role=point.role,
                    weights=weights,
                    alpha=self._alpha(),
                )
                batch.append(Candidate(sample, point.x.copy(), point.meta))
        return batch

    def _candidate_from_json(self, obj: dict[str, Any]) -> Candidate:
        x = np.array(obj["x"], dtype=np.float64)
        sample = Sample(
            key=str(obj["key"]),
            iteration=int(obj["iteration"]),
            role=obj["role"],
            weights=self.space.weights(x),
            alpha=InitialCondition.model_validate(obj["alpha"]),
        )
        return Candidate(sample, x, dict(obj["meta"]))

    # -- state -------------------------------------------------------------------------

    def state_dict(self) -> dict[str, Any]:
        return {
            "format": STATE_FORMAT,
            "kind": self.name,
            "fingerprint": spec_fingerprint(self.spec),
            "iteration": self._iteration,
            "redraw_round": self._redraw_round,
            "told": self._told,
            "rng": encode_rng(self._rng),
            "pending": [c.to_json() for c in self._pending],
            "outcomes": [[o.candidate.to_json(), o.loss] for o in self._outcomes],
            "best": None
            if self._best is None
            else {"x": [float(v) for v in self._best[0]], "loss": self._best[1]},
            "impl": self._impl_state(),
        }

    def _load_common(self, state: dict[str, Any]) -> None:
        try:
            self._iteration = int(state["iteration"])
            self._redraw_round = int(state["redraw_round"])
            self._told = int(state["told"])
            self._rng = decode_rng(state["rng"])
            self._pending = [self._candidate_from_json(c) for c in state["pending"]]
            self._outcomes = [
                Outcome(self._candidate_from_json(c), None if loss is None else float(loss))
                for c, loss in state["outcomes"]
            ]
            best = state["best"]
            self._best = (
                None
                if best is None
                else (np.array(best["x"], dtype=np.float64), float(best["loss"]))
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InvalidInput(f"malformed optimiser state: {exc!r}") from None

    @classmethod
    def from_state(cls, spec: TaskSpec, state: dict[str, Any]) -> BatchOptimizer:
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            raise InvalidInput(f"optimiser state is not of format {STATE_FORMAT}")
        if state.get("kind") != cls.name:
            raise InvalidInput(
                f"optimiser state is of kind {state.get('kind')!r}, not {cls.name!r}"
            )
        if state.get("fingerprint") not in (
            spec_fingerprint(spec),
            spec_fingerprint(spec, with_defaults=True),
        ):
            raise InvalidInput("optimiser state was made for a different task spec")
        return cls(spec, _state=state)
