"""The seed on the finest of nested levels (docs/studies/refinement.md §3), on the native
kernels: held plates' drag (off the centre of mass, for the torque's arm) at 2 levels and
at 3, a held sphere's drag at 2 levels, and a free flight of the built-in library's single wing at 2 levels, each against
the uniform lattice of the finest spacing and the uniform level-0 lattice. One JSON
object with a section each:

    PYTHONPATH=. .venv/bin/python docs/data/refinement/seed.py > docs/data/refinement/seed.json

The cases are ``LEVELS_PLATE``, ``LEVELS_SMALL_PLATE``, ``LEVELS_TINY_PLATE``,
``LEVELS_SPHERE`` and ``LEVELS_FLIGHT`` of :mod:`shared.sim.testing`, those of ``tests/sim/test_levels_seed.py``.
Lattice units: 0.02 = 1 m/s at the defaults; τ = 0.50018 is the flight's (air at dx 5 mm,
dt 0.1 ms). Timings depend on the machine and its load (recorded).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from typing import Any

import numpy as np

from shared.schemas import InitialCondition
from shared.sim.masses import mass_model
from shared.sim.simulator import RunOptions, simulate
from shared.sim.testing import (
    LEVELS_FLIGHT,
    LEVELS_PLATE,
    LEVELS_SMALL_PLATE,
    LEVELS_SPHERE,
    LEVELS_TINY_PLATE,
    HeldBody,
)

FLIGHT_TAU = 0.50018


def plate_drag(plate: HeldBody, levels: int = 2) -> dict[str, Any]:
    """Cd of a held ``plate`` (or sphere) nested on ``levels`` levels, on the uniform
    lattice of the finest spacing (``uniform_fine``), on 2 levels and the uniform lattice of
    their finer spacing where ``levels`` is 3, and on the uniform level-0 lattice; beside
    each, the drag's arm about the centre of mass (the torque about y over the drag) and
    the largest side force (``lateral``) and of those and the torques (``others``) over
    the drag."""
    finest = 2 ** (levels - 1)
    runs: dict[str, dict[str, Any]] = {
        "nested": {"levels": levels, "level_cells": plate.level_cells},
        "uniform_fine": {"factor": finest},
    }
    if levels == 3:
        runs["nested_2_levels"] = {"levels": 2, "level_cells": plate.level_cells}
        runs["uniform_2x"] = {"factor": 2}
    runs["uniform_coarse"] = {}
    out: dict[str, Any] = {"case": dataclasses.asdict(plate), "levels": levels}
    for name, kw in runs.items():
        start = time.perf_counter()
        cd, late = plate.drag(FLIGHT_TAU, **kw)
        out[name] = {
            "cd": cd,
            "load": late.tolist(),
            "arm_cells": float(-late[4] / late[2]),
            "lateral_over_drag": float(np.abs(late[:2]).max() / late[2]),
            "others_over_drag": float(np.abs(late[[0, 1, 3, 4, 5]]).max() / late[2]),
            "seconds": time.perf_counter() - start,
        }
    out["nested_over_fine"] = out["nested"]["cd"] / out["uniform_fine"]["cd"]
    out["coarse_over_fine"] = out["uniform_coarse"]["cd"] / out["uniform_fine"]["cd"]
    return out


def free_flight() -> dict[str, Any]:
    mesh, nut = LEVELS_FLIGHT.seed()
    initial = InitialCondition(euler=LEVELS_FLIGHT.euler)
    out: dict[str, Any] = {"case": dataclasses.asdict(LEVELS_FLIGHT)}
    for name, spec in LEVELS_FLIGHT.specs().items():
        start = time.perf_counter()
        traj = simulate(mesh, nut, initial, spec, options=RunOptions(kernels="native"))
        out[name] = {
            "t_s": traj.t.tolist(),
            "z_m": traj.position[:, 2].tolist(),
            "vz_m_s": traj.velocity[:, 2].tolist(),
            "final_position_m": traj.position[-1].tolist(),
            "final_omega_rad_s": traj.angular_velocity[-1].tolist(),
            "max_mach": traj.diagnostics["max_mach"],
            "inertia_diag_kg_m2": np.diag(mass_model(mesh, nut, spec).inertia).tolist(),
            "seconds": time.perf_counter() - start,
        }
    t = out["uniform_fine"]["t_s"][-1]
    out["free_fall_drop_m"] = 0.5 * 9.8 * t**2
    fine = -out["uniform_fine"]["z_m"][-1]
    out["nested_drop_over_fine"] = -out["nested"]["z_m"][-1] / fine
    out["coarse_drop_over_fine"] = -out["uniform_coarse"]["z_m"][-1] / fine
    out["free_fall_over_fine"] = out["free_fall_drop_m"] / fine
    omega = {k: np.asarray(out[k]["final_omega_rad_s"]) for k in ("nested", "uniform_coarse")}
    fine_omega = np.asarray(out["uniform_fine"]["final_omega_rad_s"])
    for k, w in omega.items():
        out[f"{k}_omega_error_over_fine"] = float(
            np.linalg.norm(w - fine_omega) / np.linalg.norm(fine_omega)
        )
    return out


def main() -> None:
    result = {
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg()[0],
        "plate": plate_drag(LEVELS_PLATE),
        "small_plate": plate_drag(LEVELS_SMALL_PLATE),
        "tiny_plate_3_levels": plate_drag(LEVELS_TINY_PLATE, levels=3),
        "sphere": plate_drag(LEVELS_SPHERE),
        "flight": free_flight(),
    }
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
