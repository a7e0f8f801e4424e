"""Exp*: Hamiltonian geodesic shooting of a template by an initial momentum (paper Eq. 2).

From q(0) = template vertices and p(0) = momenta, integrate on t ∈ [0, 1]

    dq_i/dt = Σ_j K(q_i, q_j) p_j,   dp_i/dt = -Σ_j ∇₁K(q_i, q_j) (p_i·p_j)

with Ralston's two-stage Runge-Kutta method (stage at 2/3 dt, weights 1/4 and 3/4), exactly as
the natural library was made (../shared/seeds/README.md). Extra points (the nut at the
template's origin, a finer mesh) ride along the same geodesic: dx/dt = Σ_j K(x, q_j) p_j,
carrying no momentum of their own, so they do not change the shape; a geodesic shot with
``keep_path`` can carry more of them later (:func:`carry`, used to refine a folded mesh).

The integrator is written once, on numpy arrays, for every backend
(:mod:`shared.shapes.kernels`); :func:`exp_map_torch` is the differentiable twin Log* uses.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from shared.errors import InvalidInput
from shared.shapes.kernels import DEFAULT_SIGMA, KernelBackend, resolve_backend

if TYPE_CHECKING:
    import torch

DEFAULT_STEPS = 20
"""Ralston steps from t = 0 to 1 (the release's setting)."""

RALSTON_STAGE = 2.0 / 3.0
"""Where Ralston's second stage sits in the step."""

RALSTON_WEIGHTS = (0.25, 0.75)
"""Weights of the two stages."""


@dataclass(frozen=True)
class GeodesicStep:
    """Where one Ralston step evaluates the field: its start (q, p) and its stage (q2, p2)."""

    q: np.ndarray
    p: np.ndarray
    q2: np.ndarray
    p2: np.ndarray


@dataclass(frozen=True)
class ShotResult:
    """The end of a geodesic: ``points`` (n, 3) = q(1); ``extra_points`` (m, 3) or None."""

    points: np.ndarray
    extra_points: np.ndarray | None = None
    momenta: np.ndarray | None = None
    """p(1), (n, 3): the momentum at the end of the geodesic."""
    path: tuple[GeodesicStep, ...] | None = None
    """The geodesic's steps (with ``keep_path``): more points can ride it later (:func:`carry`)."""
    sigma: float = DEFAULT_SIGMA


def _checked(name: str, a: Any, dtype: np.dtype) -> np.ndarray:
    arr = np.asarray(a)
    if arr.ndim != 2 or arr.shape[1] != 3 or len(arr) == 0:
        raise InvalidInput(f"{name} must have shape (n, 3), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.number):
        raise InvalidInput(f"{name} must be numeric, got {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=dtype)
    if not np.isfinite(arr).all():
        raise InvalidInput(f"{name} contain NaN or infinite values")
    return arr


def exp_map(
    points: np.ndarray,
    momenta: np.ndarray,
    *,
    sigma: float = DEFAULT_SIGMA,
    steps: int = DEFAULT_STEPS,
    extra_points: np.ndarray | None = None,
    backend: str | KernelBackend = "auto",
    dtype: Any = np.float32,
    keep_path: bool = False,
) -> ShotResult:
    """Shoot ``points`` (n, 3) by ``momenta`` (n, 3); float32 unless ``dtype`` says otherwise.

    ``extra_points`` (m, 3) are carried along the same geodesic; ``keep_path`` keeps the
    geodesic's steps so that :func:`carry` can carry more later, to the same bits.
    Deterministic: the same inputs give the same bits (the native kernels fix their
    summation order). Raises InvalidInput for mismatched shapes, NaN or infinite values,
    bad settings.
    """
    dt_ = np.dtype(dtype)
    q = _checked("points", points, dt_)
    p = _checked("momenta", momenta, dt_)
    if p.shape != q.shape:
        raise InvalidInput(f"momenta have {len(p)} vectors but the template has {len(q)} vertices")
    if not (sigma > 0 and np.isfinite(sigma)):
        raise InvalidInput(f"sigma must be a positive number, got {sigma}")
    if steps < 1:
        raise InvalidInput(f"steps must be at least 1, got {steps}")
    x = None if extra_points is None else _checked("extra_points", extra_points, dt_)
    kb = resolve_backend(backend)
    scheme = _ralston(dt_, steps)
    a, w1, w2 = scheme
    path: list[GeodesicStep] = []
    for _ in range(steps):
        v1, f1 = kb.field(q, p, sigma)
        q2, p2 = q + a * v1, p + a * f1
        v2, f2 = kb.field(q2, p2, sigma)
        step = GeodesicStep(q, p, q2, p2)
        if keep_path:
            path.append(step)
        if x is not None:
            x = _carry_step(kb, x, step, sigma, scheme)
        q = q + w1 * v1 + w2 * v2
        p = p + w1 * f1 + w2 * f2
    if not np.isfinite(q).all():
        raise InvalidInput("the geodesic blew up (non-finite positions): momenta too large")
    return ShotResult(
        points=q, extra_points=x, momenta=p, path=tuple(path) if keep_path else None, sigma=sigma
    )


def _ralston(dt_: np.dtype, steps: int) -> tuple[Any, Any, Any]:
    """(stage offset, first weight, second weight) of a step of 1/steps, in ``dt_``."""
    h = dt_.type(1.0 / steps)
    w1, w2 = (dt_.type(w) * h for w in RALSTON_WEIGHTS)
    return dt_.type(RALSTON_STAGE) * h, w1, w2


def _carry_step(
    kb: KernelBackend, x: np.ndarray, step: GeodesicStep, sigma: float, scheme: tuple[Any, ...]
) -> np.ndarray:
    """One Ralston step of passive points x along the geodesic: dx/dt = Σ_j K(x, q_j) p_j."""
    a, w1, w2 = scheme
    u1 = kb.flow(x, step.q, step.p, sigma)
    u2 = kb.flow(x + a * u1, step.q2, step.p2, sigma)
    return x + w1 * u1 + w2 * u2


def carry(
    shot: ShotResult, points: np.ndarray, *, backend: str | KernelBackend = "auto"
) -> np.ndarray:
    """``points`` (m, 3) at t = 1 of ``shot``'s geodesic (kept with ``keep_path``).

    The same bits as passing them as ``extra_points`` to the :func:`exp_map` that made it.
    """
    if shot.path is None:
        raise InvalidInput("this geodesic was shot without keep_path: it cannot carry points")
    kb = resolve_backend(backend)
    x = _checked("points", points, shot.points.dtype)
    scheme = _ralston(shot.points.dtype, len(shot.path))
    for step in shot.path:
        x = _carry_step(kb, x, step, shot.sigma, scheme)
    return x


def exp_map_torch(
    points: torch.Tensor,
    momenta: torch.Tensor,
    *,
    sigma: float = DEFAULT_SIGMA,
    steps: int = DEFAULT_STEPS,
    backend: str | KernelBackend = "auto",
) -> torch.Tensor:
    """q(1) (n, 3) as a differentiable function of ``momenta`` (and ``points``).

    The same Ralston scheme as :func:`exp_map`, on torch tensors, for Log*'s gradient.
    """
    return _integrate_torch(points, momenta, None, sigma, steps, resolve_backend(backend))[0]


def exp_map_torch_carrying(
    points: torch.Tensor,
    momenta: torch.Tensor,
    passive: torch.Tensor,
    *,
    sigma: float = DEFAULT_SIGMA,
    steps: int = DEFAULT_STEPS,
    backend: str | KernelBackend = "auto",
) -> tuple[torch.Tensor, torch.Tensor]:
    """(q(1) (n, 3), x(1) (m, 3)): :func:`exp_map_torch` with ``passive`` points (m, 3) riding
    the geodesic, differentiable in all three.

    Points that carry no momentum stay without it, so a momentum that is zero off ``points``
    shoots a whole template exactly like this: Log* fits such momenta on a few control
    points at O(n·m) cost per step instead of O(N²).
    """
    q, x = _integrate_torch(points, momenta, passive, sigma, steps, resolve_backend(backend))
    assert x is not None
    return q, x


def _integrate_torch(
    q: torch.Tensor,
    p: torch.Tensor,
    x: torch.Tensor | None,
    sigma: float,
    steps: int,
    kb: KernelBackend,
) -> tuple[torch.Tensor, torch.Tensor | None]:
    h = 1.0 / steps
    a = RALSTON_STAGE * h
    w1, w2 = (w * h for w in RALSTON_WEIGHTS)
    for _ in range(steps):
        v1, f1 = kb.field_torch(q, p, sigma)
        q2, p2 = q + a * v1, p + a * f1
        v2, f2 = kb.field_torch(q2, p2, sigma)
        if x is not None:
            u1 = kb.flow_torch(x, q, p, sigma)
            u2 = kb.flow_torch(x + a * u1, q2, p2, sigma)
            x = x + w1 * u1 + w2 * u2
        q = q + w1 * v1 + w2 * v2
        p = p + w1 * f1 + w2 * f2
    return q, x
