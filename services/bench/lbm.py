"""``samara bench lbm``: the full coupled step (lattice + cut cells + rigid body), timed."""

from __future__ import annotations

import os
import statistics
import time

import numpy as np

from shared.schemas import Arch, InitialCondition, SimulationSpec
from shared.shapes.mesh import TriangleMesh
from shared.sim.backends import Kernels
from shared.sim.lattice import StorageLayout


def bench_mesh() -> tuple[TriangleMesh, np.ndarray, str]:
    """The seed the benchmark flies, the procedural single wing: (mesh, nut, name)."""
    from shared.shapes.procedural import procedural_targets

    return procedural_targets()["single_wing"], np.zeros(3), "procedural single_wing"


def bench_lbm(
    grid: int = 41,
    steps: int = 500,
    batch: int = 1,
    repeats: int = 3,
    arch: Arch = "cpu",
    threads: int | None = None,
    mesh: TriangleMesh | None = None,
    kernels: Kernels = "auto",
) -> dict[str, object]:
    """Median timing of ``repeats`` runs of ``steps`` coupled steps of ``batch`` seeds.

    MLUPS counts the cells of every simulation of the batch times the steps it really ran
    (a flight that diverges stops counting at the step it was stopped), per second of wall
    time; ``mlups_cpu`` divides by process CPU time per thread instead, an estimate of the
    quiet machine's figure when other processes compete for the cores. ``steps_run`` (one
    per flight) and ``diverged`` (flight, step, reason) describe the last run; the runs are
    deterministic, so every repeat stops alike.
    """
    from shared.errors import SimulationDiverged
    from shared.sim.backends import select_backend
    from shared.sim.simulator import (
        DEFAULT_STORAGE,
        FlightItem,
        RunOptions,
        simulate_batch,
    )

    backend = select_backend(kernels, arch, threads)
    used = backend.arch
    options = RunOptions(threads=threads, kernels=backend)
    if mesh is None:
        mesh, nut, name = bench_mesh()
    else:
        nut, name = np.zeros(3), "given mesh"
    items = [
        FlightItem(mesh, nut, InitialCondition(euler=(0.0, 0.01 * b, 0.0))) for b in range(batch)
    ]
    warm = SimulationSpec(grid=grid, steps=5, record_every=5, arch=arch)
    simulate_batch(items, warm, options=options)  # compile the kernels outside the timing
    spec = SimulationSpec(grid=grid, steps=steps, record_every=max(1, steps // 10), arch=arch)
    walls, cpus, updates, loop_steps = [], [], [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        results = simulate_batch(items, spec, options=options)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
        steps_run = [
            r.step if isinstance(r, SimulationDiverged) else int(r.diagnostics["steps"])
            for r in results
        ]
        updates.append(grid**3 * sum(steps_run))
        loop_steps.append(max(steps_run))
    n_threads = threads or os.cpu_count() or 1
    diverged = [
        {"flight": b, "step": r.step, "reason": r.reason, "message": str(r)}
        for b, r in enumerate(results)
        if isinstance(r, SimulationDiverged)
    ]
    return {
        "mlups": statistics.median(u / w / 1e6 for u, w in zip(updates, walls, strict=True)),
        "mlups_cpu": statistics.median(
            u / (c / n_threads) / 1e6 for u, c in zip(updates, cpus, strict=True)
        )
        if used == "cpu"
        else None,
        "ms_per_step": statistics.median(
            w / max(k, 1) * 1e3 for w, k in zip(walls, loop_steps, strict=True)
        ),
        "grid": grid,
        "batch": batch,
        "steps": steps,
        "steps_run": steps_run,
        "diverged": diverged,
        "repeats": repeats,
        "bytes_per_cell": StorageLayout(DEFAULT_STORAGE).bytes_per_cell,
        "storage": DEFAULT_STORAGE,
        "arch": used,
        "kernels": backend.name,
        "threads": n_threads,
        "mesh": name,
        "faces": int(mesh.n_faces),
        "load_average": list(os.getloadavg()),
        "wall_seconds": walls,
    }
