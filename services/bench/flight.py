"""One flight of a task at its own settings, timed (``samara bench flight``): what a study's
budget costs, flight by flight.

The flight is a sample as a study flies it (:func:`shared.tasks.evaluate.evaluate_sample`:
Exp* of the design, the simulation, the loss) of one design of the task (its start, or a base
alone) under one of the evaluation's fresh α. The library is loaded before the clock starts,
as a worker keeps it loaded. The CPU time is the process's own (user + system) over the
flight, on ``threads`` threads; the machine's load averages before and after are reported
with it, since other work on the cores stretches the wall time and, less, the CPU time.
"""

from __future__ import annotations

import os
import resource
import time
from typing import Any

from shared.errors import InvalidInput
from shared.schemas import SampleSpec, ShapeWeights, TaskSpec, WeightMode


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def flight_weights(spec: TaskSpec, design: str) -> ShapeWeights:
    """The weights of ``design``: ``start`` (the task's start) or one of its bases alone."""
    from services.paper.evaluation import start_weights

    if design == "start":
        return start_weights(spec)
    if design not in spec.bases:
        raise InvalidInput(
            f"--design must be start or one of the task's bases ({', '.join(spec.bases)}), "
            f"not {design!r}"
        )
    return ShapeWeights(weights={design: 1.0}, mode=WeightMode.barycentric)


def bench_flight(
    spec: TaskSpec,
    design: str,
    launch: int,
    search_dirs: list[Any],
    threads: int | None,
    kernels: str,
) -> dict[str, Any]:
    """Fly ``design`` of ``spec`` under the ``launch``-th fresh α of the evaluation (its
    seeded stream, :func:`services.paper.evaluation.reflight_alphas`; the one launch where
    p(α) is one) and time it; a JSON-ready report."""
    from services.paper.evaluation import reflight_alphas
    from shared.shapes.library import load_library
    from shared.sim.simulator import RunOptions
    from shared.tasks import loss_spec_for, simulation_for
    from shared.tasks.evaluate import evaluate_sample

    if launch < 0:
        raise InvalidInput(f"--launch must be at least 0, not {launch}")
    alphas = reflight_alphas(spec, launch + 1)
    launch = min(launch, len(alphas) - 1)
    simulation = simulation_for(spec)
    sample = SampleSpec(
        sample_id="bench-flight",
        role="study",
        library=spec.library,
        weights=flight_weights(spec, design),
        alpha=alphas[launch],
        simulation=simulation,
        loss=loss_spec_for(spec),
    )
    libraries = {spec.library: load_library(spec.library, search_dirs)}
    load_before = os.getloadavg()
    cpu, wall = _cpu_seconds(), time.perf_counter()
    result = evaluate_sample(
        sample, libraries=libraries, options=RunOptions(threads=threads, kernels=kernels)
    )
    cpu, wall = _cpu_seconds() - cpu, time.perf_counter() - wall
    return {
        "task": spec.name,
        "design": design,
        "weights": sample.weights.coefficients(),
        "launch": launch,
        "alpha": sample.alpha.model_dump(mode="json"),
        "lattice": {
            "grid": simulation.grid,
            "dx": simulation.dx,
            "dt": simulation.dt,
            "steps": simulation.steps,
            "cells_per_unit": simulation.cells_per_unit,
        },
        "threads": threads,
        "status": result.status,
        "loss": result.loss,
        "error": result.error,
        "wall_seconds": wall,
        "cpu_seconds": cpu,
        "stages": result.timings,
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "cores": os.cpu_count(),
    }
