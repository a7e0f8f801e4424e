"""ZeroGrads adapted to expectations (paper Sec. 7, Eq. 4–10).

Each iteration, around the current weights s_i:

1. probes r_j = s_i + σ_i ε_j (ε_j ~ N(0, I), or ±ε pairs when antithetic), projected onto
   the weight space, each with its own α_j ~ p(α) (several when ``alpha_draws`` > 1), plus
   the centre s_i itself;
2. the surrogate h(·, φ) is fitted to the losses by Eq. 10 — plain least squares on the
   latest samples — or, with ``replay``, by Eq. 9 on the samples of the last
   ``replay_window`` iterations, each weighted by κ_i(r_j − s_i) / q_j(r_j): the current
   kernel over the density the sample was drawn from (its own iteration's Gaussian, or the
   mixture of the window's Gaussians), self-normalised;
3. ``weight_steps`` Adam steps move s along −∇_s h, projecting after each step;
4. σ shrinks by ``sigma_decay`` (not below ``sigma_min``).

Diverged samples are redrawn (a fresh probe and α, ``max_redraws`` rounds) and otherwise
dropped. The density of a probe is that of its draw before projection: exact inside the
space, an approximation for the probes that the projection moved. Losses are standardised
with the mean and spread of the first iteration's, so that the default learning rates suit
losses of any unit; the centre's evaluations join the fit (they are samples of the same
local objective, at the kernel's mode).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from shared.optim.adam import Adam
from shared.optim.batch import BatchOptimizer, Candidate, Outcome, Point
from shared.optim.codec import decode_array, derived_seed, encode_array
from shared.optim.surrogate import MLP
from shared.optimizer_spec import OptimizerOptions, ZeroGradsOptions
from shared.schemas import ShapeWeights

_MLP_INIT_STREAM = 1
"""Stream index of the surrogate's initial parameters, apart from the asking generator."""


def _log_gaussian(r: np.ndarray, centre: np.ndarray, sigma: float) -> float:
    """log N(r; centre, σ² I) up to the constant −(n/2) log 2π, which cancels in ratios."""
    d = r - centre
    return float(-0.5 * (d @ d) / sigma**2 - len(r) * np.log(sigma))


def importance_weights(
    records: list[dict[str, Any]], centre: np.ndarray, sigma: float, weighting: str = "own"
) -> np.ndarray:
    """Eq. 9's κ_i(r_j − s_i) / q_j(r_j) for replayed samples, normalised to mean 1: (m,).

    ``records`` hold each sample's raw draw ``r``, the centre ``c`` and spread ``sigma`` of
    the Gaussian it was drawn from; κ_i is N(centre, sigma² I). ``weighting`` "own" divides
    by the sample's own Gaussian, "mixture" by the mean of all the records' Gaussians (the
    balance heuristic of multiple importance sampling: bounded weights).
    """
    components = {(tuple(rec["c"]), float(rec["sigma"])) for rec in records}
    log_w = np.empty(len(records))
    for j, rec in enumerate(records):
        r = np.asarray(rec["r"], dtype=np.float64)
        if weighting == "mixture":
            logs = [_log_gaussian(r, np.asarray(c), s) for c, s in components]
            log_q = float(np.logaddexp.reduce(logs) - np.log(len(logs)))
        else:
            log_q = _log_gaussian(r, np.asarray(rec["c"]), float(rec["sigma"]))
        log_w[j] = _log_gaussian(r, centre, sigma) - log_q
    w = np.exp(log_w - log_w.max())
    return w * (len(w) / w.sum())


class ZeroGradsOptimizer(BatchOptimizer):
    """ZeroGrads-expectation; see the module docstring."""

    name: ClassVar[str] = "zerograds"
    options_model: ClassVar[type[OptimizerOptions]] = ZeroGradsOptions
    own: ZeroGradsOptions

    @property
    def max_redraws(self) -> int:
        return self.own.max_redraws

    def _init_fresh(self) -> None:
        o = self.own
        self._centre = self.space.start(self.spec.initial_weights)
        self._sigma = float(o.sigma)
        init_rng = np.random.Generator(
            np.random.PCG64(derived_seed(self.options.seed, _MLP_INIT_STREAM))
        )
        self._mlp = MLP.init(self.space.dim, o.surrogate_hidden, init_rng)
        self._mlp_adam = Adam.for_params(self._mlp.params, o.surrogate_lr)
        self._weight_adam = Adam.for_params([self._centre], o.weight_lr)
        self._scale: tuple[float, float] | None = None
        self._history: list[dict[str, Any]] = []
        self._centre_loss: float | None = None
        self._fit_loss: float | None = None

    # -- asking ------------------------------------------------------------------------

    def _probe(self, eps: np.ndarray) -> Point:
        raw = self._centre + self._sigma * eps
        meta = {"r": raw.tolist(), "c": self._centre.tolist(), "sigma": self._sigma}
        return Point(self.space.project(raw), "probe", meta)

    def _propose(self) -> list[Point]:
        centre_meta = {"r": self._centre.tolist(), "c": self._centre.tolist(), "sigma": self._sigma}
        points = [Point(self._centre.copy(), "center", centre_meta)]
        eps = np.zeros(self.space.dim)
        for j in range(self.options.probes):
            if self.own.antithetic and j % 2 == 1:
                eps = -eps
            else:
                eps = self._rng.standard_normal(self.space.dim)
            points.append(self._probe(eps))
        return points

    def _redraw(self, candidate: Candidate, refused: bool) -> Point | None:
        if candidate.sample.role == "center":  # the same point under a fresh launch
            return None if refused else Point(candidate.x.copy(), "center", candidate.meta)
        return self._probe(self._rng.standard_normal(self.space.dim))

    # -- learning ----------------------------------------------------------------------

    def _advance(self, outcomes: list[Outcome]) -> None:
        o = self.own
        done = [out for out in outcomes if out.loss is not None]
        centre_losses = [out.loss for out in done if out.candidate.sample.role == "center"]
        if centre_losses:
            self._centre_loss = float(np.mean(np.array(centre_losses, dtype=np.float64)))
        records = [
            {
                "x": out.candidate.x.tolist(),
                "r": out.candidate.meta["r"],
                "c": out.candidate.meta["c"],
                "sigma": out.candidate.meta["sigma"],
                "f": out.loss,
                "it": self._iteration,
            }
            for out in done
        ]
        keep_from = self._iteration - o.replay_window + 1 if o.replay else self._iteration
        self._history = [rec for rec in self._history + records if rec["it"] >= keep_from]
        if self._history:
            self._fit_and_step()
        self._sigma = max(self._sigma * o.sigma_decay, o.sigma_min)

    def _fit_and_step(self) -> None:
        o = self.own
        f = np.array([rec["f"] for rec in self._history], dtype=np.float64)
        if self._scale is None:
            spread = float(np.std(f))
            self._scale = (
                float(np.mean(f)),
                spread if spread > 0 else max(abs(float(np.mean(f))), 1.0),
            )
        mean, scale = self._scale
        x = np.array([rec["x"] for rec in self._history], dtype=np.float64)
        weight = (
            importance_weights(self._history, self._centre, self._sigma, o.replay_weighting)
            if o.replay
            else np.ones(len(f))
        )
        self._fit_loss = self._mlp.fit(
            self._mlp_adam, x, (f - mean) / scale, weight, o.surrogate_steps
        )
        for _ in range(o.weight_steps):
            grad = self._mlp.input_gradient(self._centre)
            self._weight_adam.step([self._centre], [grad])
            self._centre = self.space.project(self._centre)

    # -- reporting ---------------------------------------------------------------------

    @property
    def centre(self) -> np.ndarray:
        """The current weights s_i, (n,) float64."""
        return self._centre.copy()

    @property
    def sigma(self) -> float:
        """The current probe spread σ_i."""
        return self._sigma

    def best(self) -> tuple[ShapeWeights, float | None]:
        """The current centre and the mean loss of its latest evaluations."""
        return self.space.weights(self._centre), self._centre_loss

    def diagnostics(self) -> dict[str, float]:
        """Scalars for logs and dashboards: σ, the surrogate's last fit error, replay size."""
        out = {"sigma": self._sigma, "replayed_samples": float(len(self._history))}
        if self._fit_loss is not None:
            out["surrogate_fit_mse"] = self._fit_loss
        return out

    # -- state -------------------------------------------------------------------------

    def _impl_state(self) -> dict[str, Any]:
        return {
            "centre": encode_array(self._centre),
            "sigma": self._sigma,
            "mlp": self._mlp.state_dict(),
            "mlp_adam": self._mlp_adam.state_dict(),
            "weight_adam": self._weight_adam.state_dict(),
            "scale": None if self._scale is None else list(self._scale),
            "history": self._history,
            "centre_loss": self._centre_loss,
            "fit_loss": self._fit_loss,
        }

    def _load_impl(self, state: dict[str, Any]) -> None:
        self._centre = decode_array(state["centre"])
        self._sigma = float(state["sigma"])
        self._mlp = MLP.from_state(state["mlp"])
        self._mlp_adam = Adam.from_state(state["mlp_adam"])
        self._weight_adam = Adam.from_state(state["weight_adam"])
        scale = state["scale"]
        self._scale = None if scale is None else (float(scale[0]), float(scale[1]))
        self._history = list(state["history"])
        self._centre_loss = state["centre_loss"]
        self._fit_loss = state["fit_loss"]
