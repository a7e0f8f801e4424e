"""The weight space of a task: ordered bases, a weight mode, projection and sampling.

Optimisers work on vectors x (n,) float64, one entry per base in the task's order.

- **barycentric**: the probability simplex {x ≥ 0, Σx = 1}. The seed's coefficients are
  x / Σx whatever the scale, so optimisers keep x on the simplex to make it unique.
- **arbitrary**: {0 ≤ x_i ≤ 1, Σx ≤ c} (the paper's "arbitrary combination"; the cap c is 2
  unless the task sets its own).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from shared.errors import InvalidInput
from shared.schemas import ARBITRARY_WEIGHT_SUM_MAX, ShapeWeights, WeightMode


@dataclass(frozen=True)
class SpaceTolerances:
    """Numerical slack of the weight space."""

    membership: float = 1e-9
    """A vector this far outside a bound still counts as inside (the schema's own slack)."""
    bisection_steps: int = 200
    """Halvings of the shift τ of the capped-simplex projection: float64 resolution."""


TOL = SpaceTolerances()


def project_simplex(x: np.ndarray) -> np.ndarray:
    """Euclidean projection of (n,) onto {y ≥ 0, Σy = 1} (sort-based, exact)."""
    u = np.sort(x)[::-1]
    cumulative = np.cumsum(u) - 1.0
    index = np.arange(1, len(x) + 1)
    rho = int(np.nonzero(u - cumulative / index > 0)[0][-1])
    theta = cumulative[rho] / (rho + 1)
    return np.maximum(x - theta, 0.0)


def project_capped(x: np.ndarray, total: float) -> np.ndarray:
    """Euclidean projection of (n,) onto {0 ≤ y ≤ 1, Σy ≤ total}.

    The projection is clip(x − τ, 0, 1) with the smallest τ ≥ 0 that meets the sum; the
    sum is monotone in τ, so bisection finds it.
    """
    y = np.clip(x, 0.0, 1.0)
    if y.sum() <= total:
        return y
    lo, hi = 0.0, float(np.max(x))
    for _ in range(TOL.bisection_steps):
        mid = 0.5 * (lo + hi)
        if np.clip(x - mid, 0.0, 1.0).sum() > total:
            lo = mid
        else:
            hi = mid
    return np.clip(x - hi, 0.0, 1.0)


class WeightSpace:
    """The feasible set of one task's weights."""

    def __init__(
        self, bases: Sequence[str], mode: WeightMode, sum_max: float = ARBITRARY_WEIGHT_SUM_MAX
    ) -> None:
        if not bases:
            raise InvalidInput("a weight space needs at least one base")
        if not sum_max > 0:
            raise InvalidInput(f"the cap of the weight sum must be positive, not {sum_max}")
        self.bases = list(bases)
        self.mode = WeightMode(mode)
        self.sum_max = float(sum_max)
        """Arbitrary mode: the cap c of Σx."""

    @property
    def dim(self) -> int:
        return len(self.bases)

    def project(self, x: np.ndarray) -> np.ndarray:
        """The nearest point of the space to x (n,) float64."""
        x = np.asarray(x, dtype=np.float64)
        if x.shape != (self.dim,) or not np.all(np.isfinite(x)):
            raise InvalidInput(f"weights must be {self.dim} finite numbers")
        if self.mode is WeightMode.barycentric:
            return project_simplex(x)
        return project_capped(x, self.sum_max)

    def contains(self, x: np.ndarray) -> bool:
        """Whether x (n,) lies in the space, up to ``TOL.membership``."""
        x = np.asarray(x, dtype=np.float64)
        eps = TOL.membership
        if x.shape != (self.dim,) or not np.all(np.isfinite(x)) or np.any(x < -eps):
            return False
        if self.mode is WeightMode.barycentric:
            return abs(float(x.sum()) - 1.0) <= eps * self.dim
        return bool(np.all(x <= 1.0 + eps)) and float(x.sum()) <= self.sum_max + eps

    def normalise(self, x: np.ndarray) -> np.ndarray:
        """Map a point of the unit cube [0, 1]ⁿ into the space.

        Barycentric: divide by the sum (the seed's own normalisation; the uniform point
        for x = 0). Arbitrary: project. Used by optimisers that search the cube.
        """
        x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
        if self.mode is WeightMode.barycentric:
            total = float(x.sum())
            return x / total if total > 0 else np.full(self.dim, 1.0 / self.dim)
        return project_capped(x, self.sum_max)

    def sample_uniform(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """``count`` points uniform over the space, (count, n) float64.

        Barycentric: flat Dirichlet. Arbitrary: uniform over the scaled simplex
        {x ≥ 0, Σx ≤ c} with the points that leave the unit cube rejected (most are kept:
        the cube cuts off little of that simplex for n ≥ 3).
        """
        n = self.dim
        if self.mode is WeightMode.barycentric:
            e = rng.standard_exponential((count, n))
            return e / e.sum(axis=1, keepdims=True)
        accepted: list[np.ndarray] = []
        have = 0
        while have < count:
            # n + 1 exponentials: the last one is the slack c − Σx of the simplex.
            e = rng.standard_exponential((2 * count, n + 1))
            x = self.sum_max * e[:, :n] / e.sum(axis=1, keepdims=True)
            keep = x[np.all(x <= 1.0, axis=1)]
            accepted.append(keep)
            have += len(keep)
        return np.concatenate(accepted)[:count]

    def vector(self, weights: Mapping[str, float]) -> np.ndarray:
        """The vector of a weight mapping (missing bases are 0), (n,) float64."""
        unknown = sorted(set(weights) - set(self.bases))
        if unknown:
            raise InvalidInput(f"weights name seeds not in the bases: {', '.join(unknown)}")
        return np.array([float(weights.get(b, 0.0)) for b in self.bases], dtype=np.float64)

    def weights(self, x: np.ndarray) -> ShapeWeights:
        """The ShapeWeights of a vector of the space; refuses one outside it."""
        x = np.asarray(x, dtype=np.float64)
        if not self.contains(x):
            raise InvalidInput(
                f"weights {np.round(x, 6).tolist()} lie outside the {self.mode.value} space"
            )
        clean = np.maximum(x, 0.0)
        return ShapeWeights(
            weights={b: float(v) for b, v in zip(self.bases, clean, strict=True)},
            mode=self.mode,
            sum_max=self.sum_max,
        )

    def start(self, initial: Mapping[str, float] | None) -> np.ndarray:
        """The starting point: the given weights (projected), else the uniform blend."""
        if initial is None:
            if self.mode is WeightMode.barycentric:
                return np.full(self.dim, 1.0 / self.dim)
            return self.project(np.full(self.dim, 1.0 / self.dim))
        x = self.vector(initial)
        if self.mode is WeightMode.barycentric:
            total = float(x.sum())
            if total <= 0:
                raise InvalidInput("initial barycentric weights must not all be zero")
            return x / total
        if not self.contains(x):
            raise InvalidInput(
                "initial weights lie outside the arbitrary space "
                f"(each in [0, 1], sum ≤ {self.sum_max:g})"
            )
        return x
