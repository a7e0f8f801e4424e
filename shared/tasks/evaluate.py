"""One sample, end to end: library → Exp* → flight → loss, metrics and a short trajectory.

This is what a worker runs for every job. A flight that blows up is a result (status
``diverged`` with the reason), as is a design that cannot be flown as asked (status
``failed`` with the :class:`~shared.errors.InfeasibleDesign` message and the metric
``INFEASIBLE_METRIC``: too big for the lattice, a self-intersecting shell) and a sample that
cannot be built from its payload (status ``failed``: an unknown seed, a malformed library, a
launch the simulator refuses); none raises. Anything else (a bug, memory) propagates, so
that the job system retries it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, MutableMapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from shared.errors import InfeasibleDesign, InvalidInput, SamaraError, SimulationDiverged
from shared.schemas import (
    INFEASIBLE_METRIC,
    SHAPE_INFEASIBLE_METRIC,
    DesignPoint,
    SampleResult,
    SampleSpec,
    TrajectorySummary,
)
from shared.sim.trajectory import Trajectory
from shared.tasks.catalog import get_task

if TYPE_CHECKING:
    from shared.sim.simulator import RunOptions

SUMMARY_POINTS = 200
"""Most samples of the down-sampled trajectory a result carries (the last one included)."""

LibrarySource = MutableMapping[str, Any] | Callable[[str], Any]
"""Where libraries come from: a cache by reference (filled on a miss) or a loader."""


def summarise(trajectory: Trajectory, max_points: int = SUMMARY_POINTS) -> TrajectorySummary:
    """Evenly spaced samples of the flight, always with its first and last."""
    n = len(trajectory.t)
    index = np.unique(np.linspace(0, n - 1, min(n, max_points)).round().astype(int))
    return TrajectorySummary(
        t=[float(v) for v in trajectory.t[index]],
        position=[(float(a), float(b), float(c)) for a, b, c in trajectory.position[index]],
        angular_velocity=[
            (float(a), float(b), float(c)) for a, b, c in trajectory.angular_velocity[index]
        ],
    )


def _library(ref: str, libraries: LibrarySource | None, search_dirs: Iterable[Path]) -> Any:
    from shared.shapes.library import load_library

    if callable(libraries):
        return libraries(ref)
    if libraries is not None and ref in libraries:
        return libraries[ref]
    # Job payloads come from the network: library names only, never paths.
    library = load_library(ref, list(search_dirs), allow_paths=False)
    if libraries is not None:
        libraries[ref] = library
    return library


def design_shape(design: DesignPoint, base: Callable[[], Any]) -> tuple[Any, np.ndarray]:
    """The mesh and nut (3,) of a baseline design space's point (``base()`` shoots the
    sample's weights: the shape an FFD cage deforms)."""
    from shared.spaces import PropellerParams, ffd_deform, propeller

    p = design.params
    try:
        if design.space == "propeller":
            params = PropellerParams(
                blades=int(p["blades"]),
                angle_of_attack=float(p["angle_of_attack"]),
                major=float(p["major"]),
                minor=float(p["minor"]),
            )
            return propeller(params), np.zeros(3)
        seed = base()
        points = np.vstack([seed.mesh.vertices, seed.nut])
        moved = ffd_deform(
            points,
            np.asarray(p["cage_low"], dtype=np.float64),
            float(p["cage_size"]),
            np.asarray(p["displacements"], dtype=np.float64),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInput(f"design {design.space}: bad parameters ({exc!r})") from None
    return seed.mesh.with_vertices(moved[:-1]), moved[-1]


def _finite_metrics(values: dict[str, float]) -> dict[str, float]:
    return {k: float(v) for k, v in values.items() if math.isfinite(float(v))}


def evaluate_sample(
    spec: SampleSpec,
    *,
    libraries: LibrarySource | None = None,
    shape_cache: Any = None,
    search_dirs: Iterable[Path] = (),
    options: RunOptions | None = None,
) -> SampleResult:
    """Shoot, simulate and score one sample (see the module docstring).

    ``libraries`` keeps loaded libraries warm across calls (a dict, filled on a miss) or
    supplies them (a callable ``ref -> SeedLibrary``); ``search_dirs`` is where a library
    name is looked for (``Settings.library_dirs``). ``shape_cache`` is handed to
    :func:`shared.shapes.seed.shoot_seed`. ``options`` says how the flight runs (threads,
    kernels; the worker's). Timings are in seconds per stage.
    """
    from shared.shapes.seed import shoot_seed
    from shared.sim.simulator import simulate

    task = get_task(spec.loss.kind)
    timings: dict[str, float] = {}
    started = time.perf_counter()

    def lap(stage: str, since: float) -> float:
        now = time.perf_counter()
        timings[stage] = now - since
        return now

    def outcome(status: Any, **fields: Any) -> SampleResult:
        timings["total"] = time.perf_counter() - started
        return SampleResult(sample_id=spec.sample_id, status=status, timings=timings, **fields)

    try:
        task.terms(spec.loss.terms, spec.loss.form)
        library = _library(spec.library, libraries, search_dirs)
        mark = lap("library", started)
        if spec.design is None:
            seed = shoot_seed(library, spec.weights, cache=shape_cache)
            mesh, nut = seed.mesh, seed.nut
        else:
            mesh, nut = design_shape(
                spec.design, lambda: shoot_seed(library, spec.weights, cache=shape_cache)
            )
        mark = lap("shoot", mark)
        trajectory = simulate(mesh, nut, spec.alpha, spec.simulation, options=options)
        mark = lap("simulate", mark)
    except SimulationDiverged as exc:
        return outcome("diverged", error=str(exc), metrics={"diverged_step": float(exc.step)})
    except InfeasibleDesign as exc:
        refused = {INFEASIBLE_METRIC: 1.0} | (
            {SHAPE_INFEASIBLE_METRIC: 1.0} if exc.of_the_shape else {}
        )
        return outcome("failed", error=f"{type(exc).__name__}: {exc}", metrics=refused)
    except SamaraError as exc:
        return outcome("failed", error=f"{type(exc).__name__}: {exc}")
    loss = task.loss(trajectory, spec.loss.terms, spec.loss.form)
    metrics = _finite_metrics({**trajectory.diagnostics, **task.metrics(trajectory)})
    summary = summarise(trajectory)
    lap("loss", mark)
    if not math.isfinite(loss):
        return outcome("diverged", error="simulation diverged: non-finite loss", metrics=metrics)
    return outcome("done", loss=loss, metrics=metrics, trajectory=summary)
