"""Log*: the geodesic coordinates of a target mesh, by optimisation (paper Eq. 3).

    min_p  λ · e(Exp*_p(S), T) / ⟨T, T⟩  +  ½ Σ_ij K(q_i(0), q_j(0)) p_i·p_j

e is the oriented varifold distance (:mod:`shared.shapes.varifold`), normalised by the
target's own squared norm so that λ does not depend on the target's size or sampling. The
momenta p are found by L-BFGS (scipy's L-BFGS-B, in float64) through the shooting: gradients
come from torch autograd over the Ralston steps, and inside each step from the native
adjoint kernel (O(n) memory), or plain autograd on the torch backend. The varifold width
goes from coarse to fine in stages, each warm-started from the last, so that the first
stage sees the target's overall shape and the last its details.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from shared.errors import InvalidInput
from shared.shapes.kernels import (
    DEFAULT_SIGMA,
    KernelBackend,
    resolve_backend,
    stdout_to_stderr,
)
from shared.shapes.mesh import TriangleMesh
from shared.shapes.shooting import DEFAULT_STEPS, exp_map_torch
from shared.shapes.varifold import VarifoldKernel, face_measure, inner, varifold_distance

SMALL_PROBLEM_PAIRS = 4_000_000
"""Face pairs below which a fit runs torch on one thread: its ops are then too small to
share, and waking a second thread costs more than the op (much more on a loaded machine)."""

ProgressFn = Callable[[int, int, float], None]
"""progress(iteration, total iterations, objective) after each L-BFGS iteration."""


@dataclass(frozen=True)
class FitSettings:
    """Settings of Log*; widths are fractions of the target's bounding-box diagonal."""

    data_weight: float = 1e4
    """λ: weight of the normalised varifold term against the kinetic energy."""
    widths: tuple[float, ...] = (0.5, 0.2, 0.08, 0.03)
    """σ_x of the varifold kernel per stage, as fractions of the target's diagonal."""
    normal_sigma: float = 0.5
    """σ_n of the orientation kernel."""
    iterations: tuple[int, ...] = (20, 20, 30, 50)
    """L-BFGS iterations per stage."""
    history: int = 20
    """L-BFGS memory."""
    sigma: float = DEFAULT_SIGMA
    steps: int = DEFAULT_STEPS
    coarse_steps: int | None = None
    """Ralston steps of every stage but the last (None: ``steps``). A coarse stage only
    warm-starts the next one, so a shorter integration serves it at a fraction of the cost;
    the last stage, and so the answer, always shoots with ``steps``."""
    backend: str | KernelBackend = "auto"
    dtype: str = "float32"
    """Precision of the optimisation (the momenta are returned as float32 either way)."""


@dataclass(frozen=True)
class FitResult:
    """Log*'s answer: ``momentum`` (N, 3) float32 and what it cost and achieved."""

    momentum: np.ndarray
    shape: TriangleMesh
    seconds: float
    iterations: int
    data_term: float
    """Final normalised varifold distance e / ⟨T, T⟩ at the finest width."""
    kinetic_energy: float
    mean_distance: float
    """Symmetric mean vertex-to-surface distance between the shape and the target."""
    history: list[float] = field(default_factory=list)
    relative_distance: float = float("nan")
    """``mean_distance`` over the target's bounding-box diagonal."""


def mean_surface_distance(a: TriangleMesh, b: TriangleMesh) -> float:
    """½ (mean over a's vertices of the distance to b's surface + the same from b to a)."""
    import trimesh

    ta = trimesh.Trimesh(a.vertices, a.faces, process=False)
    tb = trimesh.Trimesh(b.vertices, b.faces, process=False)
    _, d_ab, _ = trimesh.proximity.closest_point(tb, a.vertices)
    _, d_ba, _ = trimesh.proximity.closest_point(ta, b.vertices)
    return float(0.5 * (np.mean(d_ab) + np.mean(d_ba)))


def _diagonal(mesh: TriangleMesh) -> float:
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    return float(np.linalg.norm(hi - lo))


def fit_momentum(
    template: TriangleMesh,
    target: TriangleMesh,
    settings: FitSettings = FitSettings(),
    *,
    initial: np.ndarray | None = None,
    progress: ProgressFn | None = None,
) -> FitResult:
    """Log* of ``target`` on ``template``: the momentum whose Exp* matches it best."""
    import torch

    if len(settings.widths) != len(settings.iterations):
        raise InvalidInput("fit settings: widths and iterations need one entry per stage")
    if settings.coarse_steps is not None and settings.coarse_steps < 1:
        raise InvalidInput(f"fit settings: coarse_steps must be >= 1, got {settings.coarse_steps}")
    backend = resolve_backend(settings.backend)
    threads = torch.get_num_threads()
    if template.n_faces * max(template.n_faces, target.n_faces) < SMALL_PROBLEM_PAIRS:
        torch.set_num_threads(1)
    # KeOps compiles the gradient's formulas in the backward pass, printing on stdout
    quiet = stdout_to_stderr() if backend.name == "keops" else contextlib.nullcontext()
    try:
        with quiet:
            return _fit(template, target, settings, backend, initial, progress)
    finally:
        torch.set_num_threads(threads)


class _Stage:
    """One L-BFGS-B run: scipy's float64 vector in, torch's loss and gradient out."""

    def __init__(
        self,
        p: Any,
        objective: Callable[[], tuple[Any, Any]],
        history: list[float],
        total: int,
        progress: ProgressFn | None,
    ) -> None:
        self.p, self.objective, self.history = p, objective, history
        self.total, self.progress = total, progress
        self.last = float("nan")

    def value_and_grad(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        import torch

        with torch.no_grad():
            self.p.copy_(torch.from_numpy(x.reshape(self.p.shape)))
        self.p.grad = None
        loss, _ = self.objective()
        loss.backward()
        self.last = float(loss.detach())
        return self.last, self.p.grad.detach().cpu().numpy().astype(np.float64).ravel()

    def on_iteration(self, x: np.ndarray) -> None:
        self.history.append(self.last)
        if self.progress is not None:
            self.progress(len(self.history), self.total, self.last)


def _fit(
    template: TriangleMesh,
    target: TriangleMesh,
    settings: FitSettings,
    backend: KernelBackend,
    initial: np.ndarray | None,
    progress: ProgressFn | None,
) -> FitResult:
    import torch
    from scipy.optimize import minimize

    if backend.name == "keops" and getattr(backend, "device", "cpu") != "cpu":
        device = torch.device(getattr(backend, "device", "cpu"))
    else:
        device = torch.device("cpu")
    start = time.perf_counter()
    real = getattr(torch, settings.dtype)
    q0 = torch.as_tensor(np.asarray(template.vertices), dtype=real, device=device)
    faces = torch.as_tensor(template.faces, device=device)
    t_measure = face_measure(
        torch.as_tensor(np.asarray(target.vertices), dtype=real, device=device),
        torch.as_tensor(target.faces, device=device),
    )
    diag = _diagonal(target)
    p0 = np.zeros_like(template.vertices, dtype=np.float32) if initial is None else initial
    if np.shape(p0) != (template.n_vertices, 3):
        raise InvalidInput(f"initial momentum must have shape ({template.n_vertices}, 3)")
    p = torch.tensor(np.asarray(p0), dtype=real, device=device, requires_grad=True)
    total_iterations = sum(settings.iterations)
    history: list[float] = []
    data_value = float("nan")
    last = len(settings.widths) - 1
    for index, (width, iterations) in enumerate(
        zip(settings.widths, settings.iterations, strict=True)
    ):
        kernel = VarifoldKernel(space=width * diag, normal=settings.normal_sigma)
        coarse = settings.coarse_steps if index < last else None
        steps = settings.steps if coarse is None else coarse
        with torch.no_grad():
            t_self = inner(t_measure, t_measure, kernel)

        def objective(
            kernel: VarifoldKernel = kernel, t_self: torch.Tensor = t_self, steps: int = steps
        ) -> tuple:
            q1 = exp_map_torch(q0, p, sigma=settings.sigma, steps=steps, backend=backend)
            e = varifold_distance(face_measure(q1, faces), t_measure, kernel, t_self) / t_self
            v0, _ = backend.field_torch(q0, p, settings.sigma)
            kinetic = 0.5 * (p * v0).sum()
            return settings.data_weight * e + kinetic, e

        stage = _Stage(p, objective, history, total_iterations, progress)
        answer = minimize(
            stage.value_and_grad,
            p.detach().cpu().numpy().astype(np.float64).ravel(),
            jac=True,
            method="L-BFGS-B",
            callback=stage.on_iteration,
            options={"maxiter": iterations, "maxcor": settings.history, "maxfun": 3 * iterations},
        )
        with torch.no_grad():
            p.copy_(torch.from_numpy(answer.x.reshape(p.shape)))
            data_value = float(objective()[1])
    done = len(history)
    momentum = p.detach().cpu().numpy().astype(np.float32)
    with torch.no_grad():
        v0, _ = backend.field_torch(q0, p, settings.sigma)
        kinetic = float(0.5 * (p * v0).sum())
        q1 = exp_map_torch(q0, p, sigma=settings.sigma, steps=settings.steps, backend=backend)
    shape = template.with_vertices(q1.cpu().numpy().astype(np.float64))
    seconds = time.perf_counter() - start
    distance = mean_surface_distance(shape, target)
    return FitResult(
        momentum=momentum,
        shape=shape,
        seconds=seconds,
        iterations=done,
        data_term=data_value,
        kinetic_energy=kinetic,
        mean_distance=distance,
        history=history,
        relative_distance=distance / diag,
    )
