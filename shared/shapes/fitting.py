"""Log*: the geodesic coordinates of a target mesh, by optimisation (paper Eq. 3).

    min_p  λ · e(Exp*_p(S), T) / ⟨T, T⟩  +  ½ Σ_ij K(q_i(0), q_j(0)) p_i·p_j

e is the oriented varifold distance (:mod:`shared.shapes.varifold`), normalised by the
target's own squared norm so that λ does not depend on the target's size or sampling. The
momenta p are found by L-BFGS (scipy's L-BFGS-B, in float64) through the shooting: gradients
come from torch autograd over the Ralston steps, and inside each step from the native
adjoint kernel (O(n) memory), or plain autograd on the torch backend. The varifold width
goes from coarse to fine in stages, each warm-started from the last, so that the first
stage sees the target's overall shape and the last its details.

Given a library, the first stage starts from the nearest blend of its seeds
(:func:`nearest_blend`) instead of zero momentum. With ``control_points`` the momentum lives
on a farthest-point sample of the template's vertices and the others ride the geodesic
without any, at O(N·M) a step instead of O(N²) (:func:`shared.shapes.shooting.exp_map_torch_carrying`);
the answer, zero off the sample, is an ordinary (N, 3) momentum. :data:`UNSEEN`, the fit of
``samara shape fit``, goes coarse to fine in the control points too (16 to 512, each
sample part of the next), runs its first stage from zero momentum as well as from the
blend and goes on from the lower, scales L-BFGS-B's first step to the stage's data-term
width (:func:`shared.shapes.fit_lbfgs.minimise`), lets each stage run while its data term
falls, widens a stage's data term to twice the measured distance of the nearest shape so
far, starts each stage from that shape and answers with it, and ends once the shape is
within 0.3 % of the target; its protocol (:mod:`shared.shapes.log_protocol`) holds it to
shapes far from every library blend.

Every part is deterministic (the native kernels fix their summation order, the face
measure's gradient adds in index order, clusters of faces sum in a fixed order, L-BFGS-B
and the stopping rules see the same numbers): the same inputs give the same momentum, bit
for bit.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from shared.errors import InvalidInput
from shared.shapes.fit_lbfgs import LbfgsStage, minimise
from shared.shapes.fit_settings import (
    SMALL_PROBLEM_PAIRS,
    FitResult,
    FitSettings,
    ProgressFn,
    StageReport,
)
from shared.shapes.kernels import (
    KernelBackend,
    resolve_backend,
    stdout_to_stderr,
)
from shared.shapes.mesh import TriangleMesh
from shared.shapes.shooting import exp_map, exp_map_torch, exp_map_torch_carrying
from shared.shapes.varifold import (
    FaceClusters,
    VarifoldKernel,
    compress_measure,
    face_clusters,
    face_measure,
    farthest_point_sample,
    inner,
    varifold_distance,
)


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
    library: Mapping[str, np.ndarray] | None = None,
    progress: ProgressFn | None = None,
) -> FitResult:
    """Log* of ``target`` on ``template``: the momentum whose Exp* matches it best.

    The optimisation starts from ``initial`` (N, 3) if given, else from the nearest blend of
    ``library`` (key -> (N, 3) momenta on this template, see :func:`nearest_blend`) if
    given, else from zero.
    """
    import torch

    if len(settings.widths) != len(settings.iterations):
        raise InvalidInput("fit settings: widths and iterations need one entry per stage")
    if settings.coarse_steps is not None and settings.coarse_steps < 1:
        raise InvalidInput(f"fit settings: coarse_steps must be >= 1, got {settings.coarse_steps}")
    stage_control_points(settings, template.n_vertices)
    if library is not None and not library:
        raise InvalidInput("the library to start Log* from holds no seeds")
    backend = resolve_backend(settings.backend)
    threads = torch.get_num_threads()
    if template.n_faces * max(template.n_faces, target.n_faces) < SMALL_PROBLEM_PAIRS:
        torch.set_num_threads(1)
    # KeOps compiles the gradient's formulas in the backward pass, printing on stdout
    quiet = stdout_to_stderr() if backend.name == "keops" else contextlib.nullcontext()
    try:
        with quiet:
            return _fit(template, target, settings, backend, initial, library, progress)
    finally:
        torch.set_num_threads(threads)


def control_point_indices(template: TriangleMesh, count: int) -> np.ndarray:
    """(M,) sorted vertex indices: a farthest-point sample of ``count`` template vertices,
    from the vertex nearest the centroid; all of them where ``count`` >= N. Deterministic
    and nested (the sample of M is part of every larger one)."""
    return farthest_point_sample(template.vertices, count)


def control_owners(template: TriangleMesh, control: np.ndarray) -> np.ndarray:
    """(N,) for each template vertex, the position in ``control`` of its nearest control point."""
    from scipy.spatial import cKDTree

    points = np.asarray(template.vertices)
    return np.asarray(cKDTree(points[control]).query(points)[1])


def lump_momentum(owners: np.ndarray, count: int, momentum: np.ndarray) -> np.ndarray:
    """(count, 3) float64: each vertex's momentum added onto its control point (``owners``
    from :func:`control_owners`).

    The field Σ_j K(x, q_j) p_j changes by less than the kernel varies across one control
    point's cell, so the lumped momentum starts (nearly) the same geodesic.
    """
    out = np.zeros((count, 3))
    np.add.at(out, owners, np.asarray(momentum, dtype=np.float64))
    return out


@dataclass(frozen=True)
class _Problem:
    """What every stage of one fit shares: the template and the target's measure, torch.

    ``control`` (M,) are the vertices that carry momentum (p is (M, 3)); ``passive`` the rest,
    carried along; ``order`` puts [control; passive] back in vertex order.
    """

    q0: Any
    faces: Any
    target: tuple[Any, Any, Any]
    diagonal: float
    settings: FitSettings
    backend: KernelBackend
    control: Any
    passive: Any
    order: Any
    data: Callable[[float], DataTerm]
    """The data term of a width (fraction of the diagonal), shared by every stage."""

    @property
    def q_control(self) -> Any:
        return self.q0.index_select(0, self.control)

    def shoot(self, p: Any, steps: int) -> Any:
        """All N vertices at t = 1 for momentum ``p`` on the control points; differentiable."""
        import torch

        if len(self.passive) == 0:
            return exp_map_torch(
                self.q0, p, sigma=self.settings.sigma, steps=steps, backend=self.backend
            )
        q1, x1 = exp_map_torch_carrying(
            self.q_control,
            p,
            self.q0.index_select(0, self.passive),
            sigma=self.settings.sigma,
            steps=steps,
            backend=self.backend,
        )
        return torch.cat([q1, x1]).index_select(0, self.order)

    def shoot_numpy(self, p: np.ndarray, steps: int) -> np.ndarray:
        """:meth:`shoot` without gradients, through the numpy integrator: (N, 3)."""
        q0 = self.q0.detach().cpu().numpy()
        control, passive = self.control.cpu().numpy(), self.passive.cpu().numpy()
        shot = exp_map(
            q0[control],
            p,
            sigma=self.settings.sigma,
            steps=steps,
            extra_points=q0[passive] if len(passive) else None,
            backend=self.backend,
        )
        out = np.empty_like(q0)
        out[control] = shot.points
        if shot.extra_points is not None:
            out[passive] = shot.extra_points
        return out

    def data_term(self, p: Any, data: DataTerm, steps: int) -> Any:
        """e(Exp*_p(S), T) / ⟨T, T⟩ shot with ``steps`` Ralston steps; differentiable."""
        measure = face_measure(self.shoot(p, steps), self.faces)
        if data.shape_clusters is not None:
            measure = compress_measure(measure, data.shape_clusters)
        return varifold_distance(measure, data.target, data.kernel, data.t_self) / data.t_self


@dataclass(frozen=True)
class DataTerm:
    """The data term at one width: its kernel, the target's measure (compressed where the
    width allows) and ⟨T, T⟩, and the clusters the shape's faces merge into (or None)."""

    kernel: VarifoldKernel
    target: tuple[Any, Any, Any]
    t_self: Any
    shape_clusters: FaceClusters | None


def cluster_count(width: float, faces: int, factor: float) -> int | None:
    """Clusters the faces of a measure merge into at a data-term width (fraction of the
    diagonal), or None to keep every face: ``factor`` / width², so that a cluster spans a
    small fraction of the kernel even where the shape is stretched most."""
    count = int(np.ceil(factor / width**2))
    return None if count >= faces // 2 else count


def data_term_at(
    width: float,
    template: TriangleMesh,
    target: TriangleMesh,
    target_measure: tuple[Any, Any, Any],
    diagonal: float,
    settings: FitSettings,
) -> DataTerm:
    """The :class:`DataTerm` of a width (fraction of the target's diagonal)."""
    import torch

    kernel = VarifoldKernel(space=width * diagonal, normal=settings.normal_sigma)
    count = None
    if settings.cluster_factor > 0:
        count = cluster_count(width, min(template.n_faces, target.n_faces), settings.cluster_factor)
    shape_clusters = None
    if count is not None:
        shape_clusters = face_clusters(template.face_centers(), count)
        target_measure = compress_measure(
            target_measure, face_clusters(target.face_centers(), count)
        )
    with torch.no_grad():
        t_self = inner(target_measure, target_measure, kernel)
    return DataTerm(kernel, target_measure, t_self, shape_clusters)


def nearest_blend(
    problem: _Problem,
    target: TriangleMesh,
    library: Mapping[str, np.ndarray],
    history: list[float],
    total: int,
    progress: ProgressFn | None,
) -> dict[str, float]:
    """Weights (each in [0, 1], the arbitrary mode's box) of the library blend nearest the
    target: the ``blend_candidates`` seeds whose shots lie nearest it (mean nearest-vertex
    distance both ways), then their weights fitted by L-BFGS on the varifold term at
    ``blend_width``, starting from the nearest seed alone.

    A blend of natural seeds already has their long wings and thin sheets, which a fit
    from zero momentum spends most of its iterations growing.
    """
    import torch
    from scipy.spatial import cKDTree

    settings = problem.settings
    goal, goal_points = cKDTree(target.vertices), np.asarray(target.vertices)
    scores = []
    for key in sorted(library):
        try:
            shot = problem.shoot_numpy(library[key], settings.blend_steps)
        except InvalidInput:  # blew up at this step count: not a candidate
            continue
        there = float(np.mean(goal.query(shot)[0]))
        back = float(np.mean(cKDTree(shot).query(goal_points)[0]))
        scores.append((there + back, key))
    if not scores:
        raise InvalidInput("no seed of the library can be shot to start Log* from")
    chosen = [key for _, key in sorted(scores)[: max(1, settings.blend_candidates)]]
    dtype = problem.q0.dtype
    basis = torch.as_tensor(np.stack([library[k] for k in chosen]), dtype=dtype)
    weights = torch.zeros(len(chosen), dtype=dtype, requires_grad=True)
    data = problem.data(settings.blend_width)

    def objective() -> tuple[Any, Any]:
        p = torch.einsum("k,kij->ij", weights, basis)
        e = problem.data_term(p, data, settings.blend_steps)
        return settings.data_weight * e, e

    x0 = np.zeros(len(chosen))
    x0[0] = 1.0
    stage = LbfgsStage(weights, objective, history, total, progress, settings.history)
    w = minimise(stage, x0, settings.blend_iterations, bounds=[(0.0, 1.0)] * len(chosen))
    return {key: float(v) for key, v in zip(chosen, w, strict=True)}


def step_reach(
    control: np.ndarray, backend: KernelBackend, sigma: float, distance: float
) -> Callable[[np.ndarray], float]:
    """reach(g): the length of a momentum step on the ``control`` points (M, 3) along the
    unit direction of g (the gradient, flat) whose velocity field moves none of them by
    more than ``distance``; 1 where g is zero or not finite."""
    q = np.asarray(control, dtype=np.float64)

    def reach(gradient: np.ndarray) -> float:
        norm = float(np.linalg.norm(gradient))
        if norm == 0 or not np.isfinite(norm):
            return 1.0
        v, _ = backend.field(q, np.reshape(gradient, q.shape) / norm, sigma)
        speed = float(np.linalg.norm(v, axis=1).max())
        return distance / speed if speed > 0 else 1.0

    return reach


def stage_control_points(settings: FitSettings, n_vertices: int) -> list[int]:
    """Control points of each stage (every vertex where the settings say None)."""
    counts = settings.control_points
    if not isinstance(counts, tuple):
        counts = (counts,) * len(settings.widths)
    if len(counts) != len(settings.widths):
        raise InvalidInput("fit settings: control_points needs one entry per stage")
    for count in counts:
        if count is not None and count < 1:
            raise InvalidInput(f"fit settings: control_points must be >= 1, got {count}")
    return [min(n_vertices, c or n_vertices) for c in counts]


def _fit(
    template: TriangleMesh,
    target: TriangleMesh,
    settings: FitSettings,
    backend: KernelBackend,
    initial: np.ndarray | None,
    library: Mapping[str, np.ndarray] | None,
    progress: ProgressFn | None,
) -> FitResult:
    import torch

    if backend.name == "keops" and getattr(backend, "device", "cpu") != "cpu":
        device = torch.device(getattr(backend, "device", "cpu"))
    else:
        device = torch.device("cpu")
    start, cpu_start = time.perf_counter(), time.process_time()
    real = getattr(torch, settings.dtype)
    n = template.n_vertices
    counts = stage_control_points(settings, n)
    q0 = torch.as_tensor(np.asarray(template.vertices), dtype=real, device=device)
    faces = torch.as_tensor(template.faces, device=device)
    measure = face_measure(
        torch.as_tensor(np.asarray(target.vertices), dtype=real, device=device),
        torch.as_tensor(target.faces, device=device),
    )
    diagonal = _diagonal(target)
    problems: dict[int, _Problem] = {}
    data_terms: dict[float, DataTerm] = {}

    def data_at(width: float) -> DataTerm:
        if width not in data_terms:
            data_terms[width] = data_term_at(width, template, target, measure, diagonal, settings)
        return data_terms[width]

    def problem_of(count: int) -> _Problem:
        if count not in problems:
            control = control_point_indices(template, count)
            passive = np.setdiff1d(np.arange(n), control)
            order = np.argsort(np.concatenate([control, passive]))
            problems[count] = _Problem(
                q0=q0,
                faces=faces,
                target=measure,
                diagonal=diagonal,
                settings=settings,
                backend=backend,
                control=torch.as_tensor(control, device=device),
                passive=torch.as_tensor(passive, device=device),
                order=torch.as_tensor(order, device=device),
                data=data_at,
            )
        return problems[count]

    def on_control(problem: _Problem, momentum: np.ndarray) -> np.ndarray:
        """(M, 3) float64: an (N, 3) momentum lumped onto the problem's control points
        (exact where it is already zero off them)."""
        if np.shape(momentum) != (n, 3):
            raise InvalidInput(f"a momentum on this template must have shape ({n}, 3)")
        control = problem.control.cpu().numpy()
        if len(control) == n:
            return np.asarray(momentum, dtype=np.float64)
        owners = control_owners(template, control)
        return lump_momentum(owners, len(control), momentum)

    def on_template(problem: _Problem, p: np.ndarray) -> np.ndarray:
        full = np.zeros((n, 3))
        full[problem.control.cpu().numpy()] = p
        return full

    use_library = initial is None and library is not None
    total_iterations = sum(settings.iterations) + (settings.blend_iterations if use_library else 0)
    history: list[float] = []
    blend: dict[str, float] = {}
    stages: list[StageReport] = []
    first = problem_of(counts[0]) if counts else problem_of(n)
    if initial is not None:
        full0 = np.asarray(initial, dtype=np.float64)
        on_control(first, full0)  # checks its shape
    elif library is not None:
        clock = time.perf_counter()
        lumped = {key: on_control(first, m).astype(np.float32) for key, m in library.items()}
        blend = nearest_blend(first, target, lumped, history, total_iterations, progress)
        p0 = np.zeros((len(first.control), 3))
        for key, w in blend.items():
            p0 += w * np.asarray(lumped[key], dtype=np.float64)
        full0 = on_template(first, p0)
        stages.append(
            _report(first, "blend", settings.blend_width, len(history), clock, p0, target)
        )
    else:
        full0 = np.zeros((n, 3))
    last = len(settings.widths) - 1

    def run_stage(
        index: int, full: np.ndarray, name: str, nearest: float = 0.0
    ) -> tuple[np.ndarray, float, float, StageReport | None]:
        """One stage from ``full`` (N, 3): its momentum (N, 3), objective, data term and
        report; ``nearest`` is the measured relative distance of ``full``'s shape."""
        width = max(settings.widths[index], settings.reach_factor * nearest)
        iterations, count = settings.iterations[index], counts[index]
        clock = time.perf_counter()
        problem = problem_of(count)
        p = torch.tensor(on_control(problem, full), dtype=real, device=device, requires_grad=True)
        data = problem.data(width)
        coarse = settings.coarse_steps if index < last else None
        steps = settings.steps if coarse is None else coarse

        def objective() -> tuple:
            e = problem.data_term(p, data, steps)
            v0, _ = backend.field_torch(problem.q_control, p, settings.sigma)
            kinetic = 0.5 * (p * v0).sum()
            return settings.data_weight * e + kinetic, e

        reach = None
        if settings.first_step > 0:
            control = problem.q_control.detach().cpu().numpy()
            reach = step_reach(
                control, backend, settings.sigma, settings.first_step * width * diagonal
            )
        stage = LbfgsStage(
            p,
            objective,
            history,
            total_iterations,
            progress,
            settings.history,
            settings.tolerance,
            settings.window,
            reach,
        )
        before = len(history)
        x = minimise(stage, p.detach().cpu().numpy().astype(np.float64).ravel(), iterations)
        with torch.no_grad():
            p.copy_(torch.from_numpy(x.reshape(p.shape)))
            loss, e = objective()
        momentum = p.detach().cpu().numpy()
        report = None
        if settings.goal > 0 or settings.tolerance > 0:
            done = len(history) - before
            report = _report(problem, name, width, done, clock, momentum, target)
        return on_template(problem, momentum.astype(np.float64)), float(loss), float(e), report

    full = full0
    data_value = float("nan")
    # the stage whose shape lies nearest the target by the measured distance, the one the
    # protocol scores: a finer width can lower its varifold term while the surfaces draw
    # apart (it matches the detail it now resolves by moving parts it no longer sees, a
    # width or more away), so the next stage starts from the nearest shape so far, and the
    # answer is the nearest stage's
    best: tuple[float, np.ndarray, float] | None = None
    for index in range(len(settings.widths)):
        start_from, nearest = (full, 0.0) if best is None else (best[1], best[0])
        full, loss, data_value, report = run_stage(index, start_from, f"stage {index + 1}", nearest)
        if index == 0 and blend and np.any(full0):
            # the blend of other shapes may lie in another basin than the target's: the
            # first stage runs from zero momentum too, and the lower objective goes on
            other = run_stage(0, np.zeros((n, 3)), "stage 1")
            if other[1] < loss:
                blend = {}
                if report is not None:
                    stages.append(replace(report, name="stage 1 from the blend"))
                full, loss, data_value, report = other
            elif other[3] is not None:
                stages.append(replace(other[3], name="stage 1 from zero"))
        if report is not None:
            stages.append(report)
            if best is None or report.relative_distance < best[0]:
                best = (report.relative_distance, full, data_value)
            if settings.goal > 0 and report.relative_distance <= settings.goal:
                break
    if best is not None:
        _, full, data_value = best
    done = len(history)
    momentum = full.astype(np.float32)
    with torch.no_grad():
        pt = torch.as_tensor(momentum, dtype=real, device=device)
        v0, _ = backend.field_torch(q0, pt, settings.sigma)
        kinetic = float(0.5 * (pt * v0).sum())
    # the answer is shot as any momentum is, on the whole template
    q1 = exp_map(template.vertices, momentum, sigma=settings.sigma, backend=backend).points
    shape = template.with_vertices(np.asarray(q1, dtype=np.float64))
    distance = mean_surface_distance(shape, target)
    seconds = time.perf_counter() - start
    cpu_seconds = time.process_time() - cpu_start
    return FitResult(
        momentum=momentum,
        shape=shape,
        seconds=seconds,
        iterations=done,
        data_term=data_value,
        kinetic_energy=kinetic,
        mean_distance=distance,
        history=history,
        relative_distance=distance / diagonal,
        blend=blend,
        cpu_seconds=cpu_seconds,
        stages=stages,
    )


def _report(
    problem: _Problem,
    name: str,
    width: float,
    iterations: int,
    clock: float,
    p: np.ndarray,
    target: TriangleMesh,
) -> StageReport:
    """How far a stage got: the shape of its momentum ``p`` (M, 3) against the target."""
    shot = problem.shoot_numpy(np.asarray(p, dtype=np.float32), problem.settings.steps)
    faces = problem.faces.cpu().numpy()
    distance = mean_surface_distance(TriangleMesh(shot.astype(np.float64), faces), target)
    return StageReport(
        name=name,
        width=width,
        control_points=len(problem.control),
        iterations=iterations,
        seconds=time.perf_counter() - clock,
        relative_distance=distance / problem.diagonal,
    )
