"""The Exp* benchmark behind ``samara bench shoot``: medians of timed shootings of seed70
of the natural templates (the built-in library's first seed without them).

For each library, one seed is shot once untimed (this absorbs the one-off costs: building
or loading the native kernels, the OpenMP thread pool, first-touch of memory; the report
says so and times the build separately), then ``repeats`` times timed; the median is the
figure. A float64 shooting of the same seed gives the float32 run's largest deviation.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from shared.shapes.kernels import resolve_backend
from shared.shapes.library import SeedLibrary
from shared.shapes.shooting import exp_map


@dataclass(frozen=True)
class ShootCase:
    """One benchmark case: ``library``, the ``seed`` shot, timed ``repeats`` times."""

    library: SeedLibrary
    seed: str
    repeats: int


def _first_call_seconds(backend: str) -> tuple[str, float]:
    start = time.perf_counter()
    kb = resolve_backend(backend)
    return kb.name, time.perf_counter() - start


def run_case(case: ShootCase, backend: str) -> dict[str, Any]:
    """Time one case; returns a JSON-ready dict."""
    lib = case.library
    q, p = lib.template.vertices, lib.momentum(case.seed)
    nut = np.zeros((1, 3))
    exp_map(q, p, extra_points=nut, backend=backend)  # warm-up, not timed
    times = []
    for _ in range(case.repeats):
        start = time.perf_counter()
        shot = exp_map(q, p, extra_points=nut, backend=backend)
        times.append(time.perf_counter() - start)
    start = time.perf_counter()
    ref = exp_map(q, p, extra_points=nut, backend=backend, dtype=np.float64)
    f64_seconds = time.perf_counter() - start
    deviation = float(np.abs(shot.points.astype(np.float64) - ref.points).max())
    return {
        "library": lib.name,
        "vertices": lib.template.n_vertices,
        "seed": case.seed,
        "repeats": case.repeats,
        "median_seconds": statistics.median(times),
        "min_seconds": min(times),
        "max_seconds": max(times),
        "times": times,
        "max_abs_deviation_float64": deviation,
        "float64_seconds": f64_seconds,
        "extent": float(np.ptp(ref.points, axis=0).max()),
    }


def shoot_benchmark(cases: list[ShootCase], backend: str = "auto") -> dict[str, Any]:
    """Run every case; the report names the backend, the machine and what was excluded."""
    name, first_seconds = _first_call_seconds(backend)
    results = [run_case(c, backend) for c in cases]
    try:
        load = list(os.getloadavg())
    except OSError:
        load = []
    return {
        "benchmark": "shoot",
        "backend": name,
        "steps": 20,
        "sigma": 0.6,
        "dtype": "float32",
        "cpu": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "load_average": load,
        "first_call_seconds": first_seconds,
        "excluded": (
            "one untimed warm-up shooting per case; first_call_seconds is the backend's "
            "one-off set-up (native: compile with gcc on a cold cache, else load the cached "
            ".so; keops: formula compilation)"
        ),
        "cases": results,
    }


def shoot_cases_benchmark(library_dirs: list[Path], repeats: int, backend: str) -> dict[str, Any]:
    """The benchmark's JSON payload; ``repeats`` timed runs of each 5000-vertex case."""
    from shared.errors import LibraryError
    from shared.shapes.library import load_library

    cases = []
    for name, runs in (("natural5000", repeats), ("natural19768", max(1, repeats // 2 + 1))):
        try:
            lib = load_library(name, library_dirs)
        except LibraryError:
            continue
        seed = "seed70" if "seed70" in lib.momenta else lib.keys[0]
        cases.append(ShootCase(lib, seed, runs))
    if not cases:
        lib = load_library("builtin")
        cases.append(ShootCase(lib, lib.keys[0], repeats))
    return shoot_benchmark(cases, backend)
