"""Collect the convergence study over nested levels: the folders that ``run.sh`` beside this
script flies (``ROOT/L<levels>/<mass model>``, each `samara study fidelity`'s), into one JSON
on stdout:

    .venv/bin/python docs/data/convergence/collect.py ROOT [ROOT ...] \
        > docs/data/convergence/convergence.json

Each ROOT is one box (41³, or a larger one for the seeds whose reach the finer levels'
blocks on 41³ cannot hold); a seed and mass model take the ROOT where they flew at the most
levels (the first given on a tie), so that their levels share one box. For each seed and
mass model, a row per level: the outcome, the tail's descent (m/s), mean |ω_z| (rad/s), the
sign of ω_z where it held over the tail, the mean coning angle (°, the axis from the nut to
the farthest tip above the horizontal), the motion pattern and whether it autorotates
(``shared.sim.motion``), the blocks flown, the highest lattice Mach number and the flight's
wall seconds; where all three levels flew, the Richardson estimate of the converged descent
and spin (``shared.sim.convergence``, spacing ratio 2). Per mass model and level, how many of
the single wings flew the whole flight and how many of them autorotate, and the median wall
seconds of a flight (one thread, at whatever load the machine had). The seeds' shapes come
from the library the folders name, found as the tests find it (``../shared/seeds``).
"""

from __future__ import annotations

import functools
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

SEEDS = ("seed30", "seed70", "seed80", "seed90", "seed100", "seed110", "seed120", "seed130")
"""The samara and the seven single-winged species' first specimens."""
SINGLE_WINGS = SEEDS[1:]
MODELS = ("paper", "natural")
LIBRARY_ROOT = Path(__file__).resolve().parents[3] / ".." / "shared" / "seeds"


def _finite(x: Any) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else float(x)


@functools.cache
def _library(name: str) -> Any:
    from shared.config import Settings
    from shared.shapes.library import load_library

    return load_library(str(LIBRARY_ROOT / name), Settings().library_dirs)


def _shape(library: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """A natural seed's vertices and nut as released (template units)."""
    from shared.schemas import WeightMode
    from shared.shapes.seed import shoot_seed
    from shared.shapes.weights import parse_weights

    seed = shoot_seed(_library(library), parse_weights(f"{key}=1", WeightMode.arbitrary))
    return np.asarray(seed.mesh.vertices), np.asarray(seed.nut)


def _flight(folder: Path, row: dict[str, Any], library: str) -> dict[str, Any]:
    from services.peer import coning_angles
    from shared.sim.trajectory import Trajectory

    npz = folder / f"{row['key']}.npz"
    if row["diverged"] is not None or not npz.exists():
        return {"outcome": row["pattern"], "message": row["diverged"]}
    traj = Trajectory.load_npz(npz)
    t = np.asarray(traj.t)
    tail = t >= 0.7 * t[-1] - 1e-9
    vertices, nut = _shape(library, row["key"])
    coning = coning_angles(np.asarray(traj.rotation), vertices, nut)[tail]
    diag = traj.diagnostics
    return {
        "outcome": "flew",
        "descent": _finite(row["descent_speed"]),
        "spin": _finite(row["spin_rate"]),
        "spin_sign": int(np.sign(np.mean(np.asarray(traj.angular_velocity)[tail, 2])))
        if row["spin_sign_held"]
        else 0,
        "coning_deg": float(np.mean(coning)),
        "pattern": row["pattern"],
        "autorotates": bool(row["autorotates"]),
        "level_cells": row.get("level_cells"),
        "steps": int(diag["steps"]),
        "max_mach": float(diag["max_mach"]),
        "wall_s": float(diag["wall_seconds"]),
    }


def _extrapolated(levels: dict[str, dict[str, Any]], name: str) -> dict[str, Any] | None:
    from shared.sim.convergence import richardson

    rows = [levels.get(str(n)) for n in (1, 2, 3)]
    if any(r is None or r["outcome"] != "flew" or r[name] is None for r in rows):
        return None
    got = richardson(*(float(r[name]) for r in rows if r is not None))
    return {"verdict": got.verdict, "order": got.order, "limit": got.limit}


def _median_wall(rows: list[dict[str, Any]], model: str, level: int) -> float | None:
    """The median wall seconds of the model's flights that flew the whole flight at a
    level (every seed of the study)."""
    walls = [
        r["levels"][str(level)]["wall_s"]
        for r in rows
        if r["mass_model"] == model and r["levels"].get(str(level), {}).get("outcome") == "flew"
    ]
    return float(np.median(walls)) if walls else None


def _root(root: Path) -> tuple[dict[str, Any], dict[tuple[str, str], dict[str, Any]]]:
    """One box's specs (by ``<levels>/<model>``) and flights (by seed and model, then
    levels)."""
    specs: dict[str, Any] = {}
    flights: dict[tuple[str, str], dict[str, Any]] = {}
    for folder in sorted(root.glob("L*")):
        level = int(folder.name[1:])
        for model in MODELS:
            summary = folder / model / "summary.json"
            if not summary.exists():
                continue
            data = json.loads(summary.read_text())
            keys = ("grid", "levels", "level_cells", "dx", "dt", "steps", "wall", "positivity")
            specs[f"{level}/{model}"] = {k: data["spec"].get(k) for k in keys}
            library = data.get("library", "natural5000")
            for row in data["seeds"]:
                if row["key"] in SEEDS:
                    got = _flight(folder / model, row, library)
                    flights.setdefault((row["key"], model), {})[str(level)] = got
    return specs, flights


def main(args: list[str]) -> None:
    boxes = [(Path(a), *_root(Path(a))) for a in args]
    # each box by its grid: the folders' paths are the machine's, not the study's
    specs = {
        str(next(iter(box_specs.values()))["grid"]): box_specs
        for _, box_specs, _ in boxes
        if box_specs
    }
    flights: dict[tuple[str, str], dict[str, Any]] = {}
    grids: dict[tuple[str, str], int | None] = {}
    for _, box_specs, box_flights in boxes:
        grid = next(iter(box_specs.values()))["grid"] if box_specs else None
        for pair, flown in box_flights.items():
            flew = sum(f["outcome"] == "flew" for f in flown.values())
            best = flights.get(pair)
            if best is None or flew > sum(f["outcome"] == "flew" for f in best.values()):
                flights[pair], grids[pair] = flown, grid
    rows: list[dict[str, Any]] = []
    for key in SEEDS:
        for model in MODELS:
            levels = flights.get((key, model), {})
            if not levels:
                continue
            rows.append(
                {
                    "seed": key,
                    "mass_model": model,
                    "grid": grids[(key, model)],
                    "levels": levels,
                    "richardson": {
                        name: _extrapolated(levels, name) for name in ("descent", "spin")
                    },
                }
            )
    counts = {
        model: {
            str(level): {
                "flown": sum(
                    r["mass_model"] == model
                    and r["seed"] in SINGLE_WINGS
                    and r["levels"].get(str(level), {}).get("outcome") == "flew"
                    for r in rows
                ),
                "autorotate": sum(
                    r["mass_model"] == model
                    and r["seed"] in SINGLE_WINGS
                    and bool(r["levels"].get(str(level), {}).get("autorotates"))
                    for r in rows
                ),
                "median_wall_s": _median_wall(rows, model, level),
            }
            for level in sorted({int(n) for r in rows for n in r["levels"]})
        }
        for model in MODELS
    }
    json.dump(
        {"specs": specs, "single_wings": list(SINGLE_WINGS), "flights": rows, "counts": counts},
        sys.stdout,
        indent=2,
    )
    print()


if __name__ == "__main__":
    main(sys.argv[1:])
