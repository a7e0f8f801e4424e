"""The comparison of ``flights.sh``'s flights: for each seed and lattice, over the last 30 %
of the first 0.3 s and of the whole 0.8 s (``shared.sim.motion.tail_motion`` on the
trajectory cut at that time; a flight's first 0.3 s is the 0.3-s flight, the release being
the same), the descent, mean |ω_z|, whether ω_z held its sign, the highest lattice Mach
number and the wall time; and each lattice's figures over uniform 81³'s.

    PYTHONPATH=. .venv/bin/python docs/data/refinement/flights.py DIR > flights.json
"""

from __future__ import annotations

import json
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

from shared.sim.motion import DEFAULT_CRITERIA, tail_motion
from shared.sim.trajectory import Trajectory

SPANS = (0.3, 0.8)
"""Flight lengths (s) over whose last 30 % the figures are read."""


def cut(traj: Trajectory, seconds: float) -> Trajectory:
    """The trajectory up to ``seconds`` (its records at or before it)."""
    keep = traj.t <= seconds + 1e-9
    arrays = ("t", "position", "rotation", "velocity", "angular_velocity")
    return replace(traj, **{name: getattr(traj, name)[keep] for name in arrays})


def figures(traj: Trajectory, seconds: float) -> dict[str, Any]:
    motion = tail_motion(cut(traj, seconds), DEFAULT_CRITERIA)
    return {
        "descent": motion.descent_speed,
        "spin": motion.spin_rate,
        "spin_sign_held": bool(motion.spin_sign_held),
    }


def main(folder: Path) -> dict[str, Any]:
    runs: dict[str, dict[str, Any]] = {}
    for path in sorted(folder.glob("*-*-*.json")):
        if path.stat().st_size == 0:  # a flight still under way
            continue
        seed, model, lattice = path.stem.split("-")
        run = json.loads(path.read_text())
        traj = Trajectory.load_npz(path.with_suffix(".npz"))
        runs.setdefault(f"{seed} {model}", {})[lattice] = {
            "levels": run["levels"],
            "level_cells": run["level_cells"],
            "steps": run["steps"],
            "max_mach": run["diagnostics"]["max_mach"],
            "wall_seconds": run["diagnostics"]["wall_seconds"],
            **{f"{s} s": figures(traj, s) for s in SPANS},
        }
    for lattices in runs.values():
        fine = lattices.get("uniform81")
        for row in lattices.values():
            if fine is None:
                continue
            row["over_uniform81"] = {
                f"{s} s": {k: row[f"{s} s"][k] / fine[f"{s} s"][k] for k in ("descent", "spin")}
                for s in SPANS
            }
    return {"tail_fraction": DEFAULT_CRITERIA.tail_fraction, "flights": runs}


if __name__ == "__main__":
    json.dump(main(Path(sys.argv[1])), sys.stdout, indent=1)
    print()
