"""The launch tip Mach numbers behind examples/boomerang.yaml's time step: the start (0.25 on
every base) and each base alone, shot as a task's sample is (``shoot_seed``), under the
task's one launch (upright, (5, 0, 2.5) m/s, 4.03e-5 kg·m²/s about +y) with the task's mass
model, at dt = 1e-4 s (the default) and at the task's 5e-5 s. Each figure is the lattice
Mach number of the launch speed plus the tip speed |ω| r, r the seed's radius about its
centre of mass: what ``shared.sim.checks.check_launch`` holds to the Mach limit. Nothing is
flown. One JSON object on stdout:

    PYTHONPATH=. .venv/bin/python docs/data/boomerang/tip_mach.py > docs/data/boomerang/tip_mach.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from shared.config import Settings
from shared.schemas import ShapeWeights, SimulationSpec
from shared.shapes.library import load_library
from shared.shapes.seed import shoot_seed
from shared.sim.masses import mass_model
from shared.sim.rigid import BodyState, euler_matrix
from shared.sim.units import LatticeUnits
from shared.tasks.files import load_task_file

TASK = Path(__file__).resolve().parents[3] / "examples" / "boomerang.yaml"


def tip_mach(mesh, nut, spec: SimulationSpec, euler, velocity, momentum) -> float:
    """Lattice Mach number of the launch speed plus the tip speed, as check_launch has it."""
    model = mass_model(mesh, nut, spec)
    state = BodyState(np.zeros(3), velocity, euler_matrix(euler), momentum)
    omega = state.angular_velocity(model)
    tip = float(np.linalg.norm(omega)) * model.radius
    return LatticeUnits.from_spec(spec).mach(float(np.linalg.norm(velocity)) + tip)


def main() -> None:
    task = load_task_file(TASK)
    library = load_library(task.library, Settings().library_dirs)
    euler = np.array(task.alpha.euler.low, float)
    velocity = np.array(task.alpha.velocity.low, float)
    momentum = np.array(task.alpha.angular_momentum.low, float)
    specs = {"1e-4": task.simulation.model_copy(update={"dt": 1e-4}), "5e-5": task.simulation}
    designs = {"start": dict(task.initial_weights or {})}
    designs.update({base: {base: 1.0} for base in task.bases})
    rows = []
    for name, weights in designs.items():
        shape = ShapeWeights(weights=weights, mode=task.mode, sum_max=task.weight_sum_max)
        seed = shoot_seed(library, shape)
        row = {"design": name, "weights": weights}
        for label, spec in specs.items():
            row[f"mach_dt_{label}"] = tip_mach(seed.mesh, seed.nut, spec, euler, velocity, momentum)
        rows.append(row)
        print(f"{name}: {row}", file=sys.stderr, flush=True)
    json.dump(
        {
            "task": str(TASK.relative_to(TASK.parents[1])),
            "mass_model": task.simulation.mass_model,
            "mach_limit": task.simulation.mach_limit,
            "dx": task.simulation.dx,
            "launch": {
                "euler": euler.tolist(),
                "velocity": velocity.tolist(),
                "angular_momentum": momentum.tolist(),
            },
            "designs": rows,
        },
        sys.stdout,
        indent=2,
    )
    print()


if __name__ == "__main__":
    main()
