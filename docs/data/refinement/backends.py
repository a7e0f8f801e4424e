"""Nested levels on both simulator backends (docs/studies/refinement.md §4): the composite
mass of a vortex carried through a periodic box across the interface, with and without the
reflux, and a short free flight of the built-in single wing at 2 levels on each backend,
against what the two backends' kernels differ by on one level (the uniform lattice of the
finer spacing), the rounding the storage itself puts into the flight, and the scheme's own
difference from that uniform lattice. One JSON object:

    SAMARA_CPU_THREADS=1 PYTHONPATH=. .venv/bin/python docs/data/refinement/backends.py \
        > docs/data/refinement/backends.json

The cases are those of ``tests/sim/test_levels_backends.py``. Taichi runs on the CPU;
timings (the first Taichi call of a process compiles its kernels, or loads them from the
offline cache) depend on the machine and its load (recorded).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from typing import Any

import numpy as np

from shared.schemas import InitialCondition
from shared.sim.backends import make_fluid, select_backend
from shared.sim.simulator import RunOptions, simulate
from shared.sim.testing import LEVELS_FLIGHT, taylor_green

STREAM = np.array([0.05, 0.0, 0.0])
MASS_STEPS = 200
FLIGHT = dataclasses.replace(LEVELS_FLIGHT, steps=40)
"""4 ms of the flight of §3.4, recorded every 10 level-0 steps."""


def mass_drift(kernels: str, levels: int, reflux: bool) -> dict[str, Any]:
    """The worst |M/M₀ − 1| of the composite mass over ``MASS_STEPS`` level-0 steps."""
    n = 12 if levels == 2 else 16
    fluid = make_fluid(n, 1, kernels=kernels, tau=0.56, levels=levels, periodic=True, reflux=reflux)
    for level in range(levels):
        u = taylor_green(np.asarray(fluid.nesting.coordinates(level)), n, 0.02, STREAM)
        fluid.set_level_state(level, np.ones((1, *u.shape[:-1])), u[None])

    def mass() -> float:
        states = [fluid.level_state(level) for level in range(levels)]
        return float(fluid.plan.composite([r for r, _, _ in states])[0])

    start, before, worst = time.perf_counter(), mass(), 0.0
    for step in range(1, MASS_STEPS + 1):
        fluid.step()
        if step % 20 == 0:
            worst = max(worst, abs(mass() / before - 1.0))
    return {"grid": n, "steps": MASS_STEPS, "worst": worst, "seconds": time.perf_counter() - start}


def flight(kernels: str, name: str = "nested", storage: str = "mixed16") -> dict[str, Any]:
    mesh, nut = FLIGHT.seed()
    spec = FLIGHT.specs()[name]
    start = time.perf_counter()
    t = simulate(
        mesh,
        nut,
        InitialCondition(euler=FLIGHT.euler),
        spec,
        options=RunOptions(kernels=kernels, storage=storage),  # type: ignore[arg-type]
    )
    return {
        "t": t.t.tolist(),
        "position": t.position.tolist(),
        "angular_velocity": t.angular_velocity.tolist(),
        "seconds": time.perf_counter() - start,
    }


def apart(a: dict[str, Any], b: dict[str, Any]) -> dict[str, float]:
    """How far two flights end apart: the position over the drop, the spin over the spin."""
    pa, pb = np.asarray(a["position"])[-1], np.asarray(b["position"])[-1]
    wa, wb = np.asarray(a["angular_velocity"])[-1], np.asarray(b["angular_velocity"])[-1]
    return {
        "position_over_drop": float(np.linalg.norm(pa - pb) / abs(pb[2])),
        "spin_over_spin": float(np.linalg.norm(wa - wb) / np.linalg.norm(wb)),
    }


def main() -> None:
    select_backend("taichi", "cpu", int(os.environ.get("SAMARA_CPU_THREADS", "1")))
    out: dict[str, Any] = {"load": os.getloadavg()[0], "mass": {}, "flight": {}}
    for kernels in ("native", "taichi"):
        for levels in (2, 3):
            for reflux in (True, False):
                key = f"{kernels}, {levels} levels" + ("" if reflux else ", no reflux")
                out["mass"][key] = mass_drift(kernels, levels, reflux)
    runs = {
        "native": flight("native"),
        "taichi": flight("taichi"),
        "native, float32": flight("native", storage="float32"),
        "native, uniform fine": flight("native", "uniform_fine"),
        "taichi, uniform fine": flight("taichi", "uniform_fine"),
    }
    out["flight"] = {
        "case": dataclasses.asdict(FLIGHT),
        "runs": runs,
        "taichi vs native": apart(runs["taichi"], runs["native"]),
        "taichi vs native, one level": apart(
            runs["taichi, uniform fine"], runs["native, uniform fine"]
        ),
        "float32 vs mixed16 storage (native)": apart(runs["native, float32"], runs["native"]),
        "nested vs uniform fine (native)": apart(runs["native"], runs["native, uniform fine"]),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
