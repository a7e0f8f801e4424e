"""One L-BFGS-B run of Log* (:mod:`shared.shapes.fitting`): scipy's float64 vector in,
torch's loss and gradient out, the stopping rule on the data term, and the scale of the
first step."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from shared.shapes.fit_settings import ProgressFn


class LbfgsStage:
    """One L-BFGS-B run: scipy's float64 vector in, torch's loss and gradient out.

    ``objective()`` returns (loss, data term); with ``tolerance`` > 0 the run stops (by
    StopIteration from the callback, which scipy honours) once the data term fell by less
    than that fraction over the last ``window`` iterations. ``reach(g)``, where given, is
    the length of a momentum step along the unit direction -g that moves the shape by the
    distance a first step may go (see :func:`minimise`).
    """

    def __init__(
        self,
        p: Any,
        objective: Callable[[], tuple[Any, Any]],
        history: list[float],
        total: int,
        progress: ProgressFn | None,
        memory: int,
        tolerance: float = 0.0,
        window: int = 5,
        reach: Callable[[np.ndarray], float] | None = None,
    ) -> None:
        self.p, self.objective, self.history = p, objective, history
        self.total, self.progress, self.memory = total, progress, memory
        self.tolerance, self.window, self.reach = tolerance, window, reach
        self.last = float("nan")
        self.last_data = float("nan")
        self.data: list[float] = []
        self.converged = False

    def value_and_grad(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        import torch

        with torch.no_grad():
            self.p.copy_(torch.from_numpy(x.reshape(self.p.shape)))
        self.p.grad = None
        loss, data = self.objective()
        loss.backward()
        self.last, self.last_data = float(loss.detach()), float(data.detach())
        return self.last, self.p.grad.detach().cpu().numpy().astype(np.float64).ravel()

    def on_iteration(self, x: np.ndarray) -> None:
        self.history.append(self.last)
        self.data.append(self.last_data)
        if self.progress is not None:
            self.progress(len(self.history), self.total, self.last)
        if self.tolerance > 0 and len(self.data) > self.window:
            before = self.data[-1 - self.window]
            if before - self.data[-1] < self.tolerance * abs(before):
                self.converged = True
                raise StopIteration


def minimise(stage: LbfgsStage, x0: np.ndarray, iterations: int, bounds: Any = None) -> np.ndarray:
    """L-BFGS-B from ``x0`` for at most ``iterations`` iterations; the point it ends on.

    With the stage's tolerance, scipy's own tests (which stop on one small step) are off,
    and a run L-BFGS-B gives up early (its line search failed) starts again from where it
    got to, with a fresh memory, while the data term still falls.

    L-BFGS-B's first step (and its first after a restart) is a steepest-descent step of
    unit length in its variables, whatever the problem's scale. A momentum step of unit
    length flings the shape far beyond the data term's width, and the line search gives
    up there with the fit unmoved. With the stage's ``reach``, L-BFGS-B works on the
    momentum over the length of a step that moves the shape by the distance the data term
    still resolves, taken afresh at every (re)start; past its first step the quasi-Newton
    model sets the steps, which a uniform scale leaves as they were.
    """
    from scipy.optimize import minimize

    options: dict[str, Any] = {
        "maxiter": iterations,
        "maxcor": stage.memory,
        "maxfun": 3 * iterations,
    }
    if stage.tolerance > 0:
        options.update(ftol=0.0, gtol=0.0)
    x = np.asarray(x0)
    left = iterations
    while True:
        done = len(stage.data)
        scale = 1.0
        if stage.reach is not None:
            _, gradient = stage.value_and_grad(x)
            scale = stage.reach(gradient)

        def fun(y: np.ndarray, scale: float = scale) -> tuple[float, np.ndarray]:
            value, gradient = stage.value_and_grad(y * scale)
            return value, gradient * scale

        def callback(y: np.ndarray, scale: float = scale) -> None:
            stage.on_iteration(y * scale)

        answer = minimize(
            fun,
            x / scale,
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            callback=callback,
            options={**options, "maxiter": left, "maxfun": 3 * left},
        )
        x = np.asarray(answer.x) * scale
        ran = len(stage.data) - done
        left -= ran
        if stage.tolerance <= 0 or stage.converged or left <= 0 or ran == 0:
            return x
