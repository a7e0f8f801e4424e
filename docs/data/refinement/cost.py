"""What nested levels cost on the native kernels, one thread (docs/studies/refinement.md
§2.5): the air alone (``samara bench lbm --levels 2`` and ``--levels 3``: every level's
stream–collide and their coupling, against the uniform lattice of the finest spacing), and
real flights of a natural seed (natural5000's seed30, ``paper`` masses) on 2
levels, the smallest block that holds it, against the same flight on the uniform lattice
twice as fine (``samara simulate --refine 2``), and on 3 levels (a short flight, for the
cost of one level-0 step). The cases run in interleaved rounds, so that a change of the
machine's load falls on all of them alike; each figure is the median over the rounds, with
the process's CPU time beside the wall time (one thread: what the run costs whatever else
runs) and the load average at each round. One JSON object:

    SAMARA_CPU_THREADS=1 PYTHONPATH=. .venv/bin/python docs/data/refinement/cost.py \\
        > docs/data/refinement/cost.json

(about 4 minutes on a 2-core machine under a load of 5 to 10). ``ROUNDS`` and the step counts below set its
length; the library is looked for at ``../shared/seeds/natural5000``, as the tests look
for it. ``--baseline DIR`` (a checkout of an earlier commit, e.g. a ``git worktree``) also
times, in the same rounds, that checkout's ``samara bench lbm --levels 2`` and its 2-level
flight (``samara simulate``, the flight's own wall time as its diagnostics give it), run
with this checkout's environment: what a change of the kernels bought, on the same load.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROUNDS = 4
AIR = ({"levels": 2, "steps": 100}, {"levels": 3, "steps": 12})
"""The air alone on 41³ with the default blocks: level-0 steps a run."""
LIBRARY = Path("../shared/seeds/natural5000")
WEIGHTS = "seed30=1"
FLIGHTS = {
    "levels2": {"grid": 41, "levels": 2, "level_cells": 24, "steps": 300, "refine": 1.0},
    "uniform_refine2": {"grid": 41, "levels": 1, "level_cells": None, "steps": 300, "refine": 2.0},
    "levels3": {"grid": 49, "levels": 3, "level_cells": 42, "steps": 20, "refine": 1.0},
}
"""The flights: level-0 steps of 0.1 ms (``--refine 2`` flies twice as many of half that);
the level cells are the fewest the size rule lets the seed fly on (24 on 41³ at 2 levels;
at 3 levels it needs 42, hence the 49³ grid)."""
ONE_SECOND = 10_000
"""Level-0 steps of a 1-s flight."""


def air(levels: int, steps: int) -> dict[str, Any]:
    from services.bench.levels import bench_levels

    return bench_levels(grid=41, levels=levels, steps=steps, repeats=1, threads=1)


def flight(
    case: dict[str, Any], weights: str = WEIGHTS, mass_model: str = "paper"
) -> dict[str, Any]:
    """One flight as ``samara simulate`` flies it, timed around the simulation alone (the
    blocks flown in ``level_cells``, as ``samara simulate`` reports them)."""
    from shared.config import Settings
    from shared.nesting import flown_cells
    from shared.schemas import InitialCondition, SimulationSpec, WeightMode
    from shared.shapes.library import load_library
    from shared.shapes.seed import shoot_seed
    from shared.shapes.weights import parse_weights
    from shared.sim.simulator import RunOptions, simulate
    from shared.tasks.vocabulary import entry_context

    cfg = Settings()
    spec = SimulationSpec.model_validate(
        {
            "grid": case["grid"],
            "levels": case["levels"],
            "level_cells": case["level_cells"],
            "steps": case["steps"],
            "record_every": max(1, min(100, case["steps"] // 10)),
            "mass_model": mass_model,
        },
        context=entry_context(limits=cfg.limits),
    ).refined(case["refine"], cfg.limits)
    seed = shoot_seed(
        load_library(str(LIBRARY), cfg.library_dirs), parse_weights(weights, WeightMode.arbitrary)
    )
    t0, c0 = time.perf_counter(), time.process_time()
    traj = simulate(
        seed.mesh,
        seed.nut,
        InitialCondition(),
        spec,
        options=RunOptions(threads=1, kernels="native"),
    )
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    d = traj.diagnostics
    updates = float(d["mlups"]) * float(d["wall_seconds"]) * 1e6
    return {
        "level_cells": flown_cells(d),
        "steps": int(d["steps"]),
        "wall_s": wall,
        "cpu_s": cpu,
        "flight_wall_seconds": float(d["wall_seconds"]),
        "mlups": float(d["mlups"]),
        "mlups_per_cpu_second": updates / cpu / 1e6,
        "cpu_s_per_level0_step": cpu / case["steps"],
        "final_position": [float(x) for x in traj.final_position],
    }


def baseline(tree: Path) -> dict[str, Any]:
    """The air at 2 levels and the 2-level flight on the checkout at ``tree``, each in a
    process of its own."""
    env = {**os.environ, "PYTHONPATH": str(tree), "SAMARA_CPU_THREADS": "1"}
    run = [sys.executable, "-c", "import sys, cli; sys.argv[0] = 'samara'; cli.main()"]
    a = AIR[0]
    air_args = ["bench", "lbm", "--levels", "2", "--grid", "41", "--steps", str(a["steps"])]
    air_out = subprocess.run(
        [*run, *air_args, "--repeats", "1", "--json"],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    case = FLIGHTS["levels2"]
    with tempfile.TemporaryDirectory() as tmp:
        fly = [*run, "simulate", "--library", str(LIBRARY.resolve()), "--weights", WEIGHTS]
        fly += ["--mass-model", "paper", "--levels", "2", "--level-cells"]
        fly += [str(case["level_cells"]), "--steps", str(case["steps"]), "--json"]
        flight_out = subprocess.run(
            [*fly, "--out", str(Path(tmp) / "t.npz")],
            cwd=tree,
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
    air_json, flight_json = json.loads(air_out.stdout), json.loads(flight_out.stdout)
    return {
        "air_ms_per_step": air_json["ms_per_step"],
        "air_uniform_finest_ms_per_step": air_json["uniform_finest_ms_per_step"],
        "air_time_ratio": air_json["time_ratio"],
        "flight_wall_seconds": flight_json["diagnostics"]["wall_seconds"],
        "final_position": flight_json["final_position"],
    }


def median(runs: list[dict[str, Any]], key: str) -> float:
    return float(statistics.median(r[key] for r in runs))


def main(base: Path | None = None) -> dict[str, Any]:
    air_runs: dict[int, list[dict[str, Any]]] = {a["levels"]: [] for a in AIR}
    flight_runs: dict[str, list[dict[str, Any]]] = {k: [] for k in FLIGHTS}
    base_runs: list[dict[str, Any]] = []
    loads = []
    start = time.perf_counter()
    for r in range(ROUNDS):
        loads.append(list(os.getloadavg()))
        for a in AIR:
            air_runs[a["levels"]].append(air(a["levels"], a["steps"]))
        for name, case in FLIGHTS.items():
            flight_runs[name].append(flight(case))
        if base is not None:
            base_runs.append(baseline(base))
        print(f"round {r + 1}/{ROUNDS}: {time.perf_counter() - start:.0f} s", file=sys.stderr)
    loads.append(list(os.getloadavg()))
    air_out = {}
    for levels, runs in air_runs.items():
        keys = ("ms_per_step", "uniform_finest_ms_per_step", "cpu_ms_per_step")
        keys += ("uniform_finest_cpu_ms_per_step", "mlups_per_cpu_second")
        keys += ("uniform_finest_mlups_per_cpu_second",)
        air_out[f"levels{levels}"] = {
            **{k: runs[0][k] for k in ("grid", "levels", "level_cells", "edges", "steps")},
            "cell_updates_per_step": runs[0]["cell_updates_per_step"],
            "uniform_finest_grid": runs[0]["uniform_finest_grid"],
            "uniform_finest_cell_updates_per_step": runs[0]["uniform_finest_cell_updates_per_step"],
            **{f"median_{k}": median(runs, k) for k in keys},
            "median_time_ratio": median(runs, "time_ratio"),
            "median_cpu_time_ratio": median(runs, "cpu_time_ratio"),
            "time_ratios": [r["time_ratio"] for r in runs],
            "cpu_time_ratios": [r["cpu_time_ratio"] for r in runs],
        }
    flights_out: dict[str, Any] = {}
    for name, runs in flight_runs.items():
        flights_out[name] = {
            **FLIGHTS[name],
            **{f"median_{k}": median(runs, k) for k in ("wall_s", "cpu_s", "mlups")},
            "median_mlups_per_cpu_second": median(runs, "mlups_per_cpu_second"),
            "median_cpu_s_per_level0_step": median(runs, "cpu_s_per_level0_step"),
            "runs": runs,
        }
    nested, uniform = flight_runs["levels2"], flight_runs["uniform_refine2"]
    ratios = [n["cpu_s"] / u["cpu_s"] for n, u in zip(nested, uniform, strict=True)]
    wall_ratios = [n["wall_s"] / u["wall_s"] for n, u in zip(nested, uniform, strict=True)]
    per_step = flights_out["levels3"]["median_cpu_s_per_level0_step"]
    base_out = None
    if base is not None:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=base, capture_output=True, text=True, check=True
        )
        base_out = {
            "commit": commit.stdout.strip(),
            **{f"median_{k}": median(base_runs, k) for k in base_runs[0] if k != "final_position"},
            "median_flight_wall_seconds_here": median(nested, "flight_wall_seconds"),
            "runs": base_runs,
        }
    return {
        "what": "the cost of nested levels on the native kernels, one thread",
        "library": str(LIBRARY),
        "weights": WEIGHTS,
        "mass_model": "paper",
        "rounds": ROUNDS,
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or None},
        "load_average": loads,
        "air": air_out,
        "flights": flights_out,
        "levels2_over_uniform_refine2": {
            "median_cpu_ratio": float(statistics.median(ratios)),
            "median_wall_ratio": float(statistics.median(wall_ratios)),
            "cpu_ratios": ratios,
            "wall_ratios": wall_ratios,
        },
        "levels3_one_second_flight_cpu_minutes": per_step * ONE_SECOND / 60.0,
        "baseline": base_out,
        "seconds": time.perf_counter() - start,
    }


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # before numpy: its BLAS on one thread too
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", type=Path, help="an earlier checkout to time alongside")
    json.dump(main(parser.parse_args().baseline), sys.stdout, indent=1)
    print()
