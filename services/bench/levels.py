"""``samara bench lbm --levels N``: the air alone on nested lattice levels, timed against the
uniform lattice of the finest spacing (docs/studies/refinement.md). There is no seed: the
step is the fluid's (every level's stream–collide and the coupling between them), what
the levels cost before any cut cell."""

from __future__ import annotations

import os
import statistics
import time
from typing import Any

from shared.nesting import LevelCells, center_of, nest
from shared.schemas import SimulationSpec
from shared.sim.backends import Kernels


def _seconds_per_step(
    fluid: Any, steps: int, substeps: int, repeats: int
) -> tuple[list[float], list[float]]:
    """Wall and process CPU seconds per step of each of ``repeats`` runs."""
    for _ in range(2 * substeps):  # first touches of the arrays, outside the timing
        fluid.step()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps * substeps):
            fluid.step()
        wall.append((time.perf_counter() - t0) / steps)
        cpu.append((time.process_time() - c0) / steps)
    return wall, cpu


def bench_levels(
    grid: int = 41,
    levels: int = 2,
    level_cells: LevelCells = None,
    steps: int = 50,
    repeats: int = 3,
    threads: int | None = None,
    kernels: Kernels = "native",
) -> dict[str, object]:
    """Median seconds per level-0 step of the nested air, MLUPS over every level's own cell
    updates, and the same for the uniform lattice of the finest spacing over the whole box
    (stepping 2ᴸ⁻¹ times per level-0 step): ``time_ratio`` is nested over uniform. The
    process's CPU time per step beside each (``cpu_*``; with one thread, what a step costs
    whatever else the machine runs) and ``cpu_time_ratio``."""
    import numpy as np

    from shared.sim.backends import make_fluid
    from shared.sim.fluid import PARAMS_WIDTH
    from shared.sim.units import LatticeUnits

    spec = SimulationSpec(grid=grid, levels=levels, level_cells=level_cells)
    nesting = nest(grid, levels, level_cells)
    tau = LatticeUnits.from_spec(spec).tau(spec.viscosity)
    factor = 2 ** (levels - 1)
    params = np.zeros((1, PARAMS_WIDTH), np.float32)
    params[0, 3] = 0.05  # a far field of 2.5 m/s, as a falling seed's
    params[0, 9:12] = center_of(grid)
    nested = make_fluid(
        grid, 1, kernels=kernels, threads=threads, tau=tau, levels=levels, level_cells=level_cells
    )
    nested.set_params(params)
    nested.fill_uniform()
    uniform = make_fluid(
        grid * factor, 1, kernels=kernels, threads=threads, tau=0.5 + factor * (tau - 0.5)
    )
    fine_params = params.copy()
    fine_params[0, 9:12] = center_of(grid * factor)
    uniform.set_params(fine_params)
    uniform.fill_uniform()
    t_nested, c_nested = _seconds_per_step(nested, steps, 1, repeats)
    t_uniform, c_uniform = _seconds_per_step(uniform, max(1, steps // factor), factor, repeats)
    updates = nesting.updates_per_step
    uniform_updates = nesting.finest_uniform_updates
    nested_s, uniform_s = statistics.median(t_nested), statistics.median(t_uniform)
    nested_c, uniform_c = statistics.median(c_nested), statistics.median(c_uniform)
    return {
        "what": "the air alone (no seed): every level's stream-collide and their coupling",
        "grid": grid,
        "levels": levels,
        "level_cells": list(nesting.cells),
        "edges": list(nesting.edges),
        "kernels": nested.backend,
        "threads": threads or os.cpu_count() or 1,
        "cell_updates_per_step": updates,
        "ms_per_step": nested_s * 1e3,
        "mlups": updates / nested_s / 1e6,
        "uniform_finest_grid": grid * factor,
        "uniform_finest_cell_updates_per_step": uniform_updates,
        "uniform_finest_ms_per_step": uniform_s * 1e3,
        "uniform_finest_mlups": uniform_updates / uniform_s / 1e6,
        "time_ratio": nested_s / uniform_s,
        "cpu_ms_per_step": nested_c * 1e3,
        "mlups_per_cpu_second": updates / nested_c / 1e6,
        "uniform_finest_cpu_ms_per_step": uniform_c * 1e3,
        "uniform_finest_mlups_per_cpu_second": uniform_updates / uniform_c / 1e6,
        "cpu_time_ratio": nested_c / uniform_c,
        "steps": steps,
        "repeats": repeats,
        "load_average": list(os.getloadavg()),
    }
