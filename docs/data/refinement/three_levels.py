"""Three levels (4× at the seed) flying a natural single wing on the task's 41³ box, native
kernels, one thread (docs/studies/refinement.md §2.5): natural5000's seed90 and seed130
under the ``natural`` masses, ``level_cells: fit`` (the finest block the fewest that hold
the seed, level 1 the fewest that hold level 2's block), 200 level-0 steps from rest as
``samara simulate`` flies them, timed around the simulation. Per flight: the blocks flown,
each level's edge, the cell updates of a level-0 step, the process's CPU seconds (one
thread: what the run costs whatever else runs) and the wall seconds, the CPU seconds a
level-0 step (the setup included), and that extrapolated to a 1-s flight (10,000 steps).
The load average is recorded before and after each flight. One JSON object:

    SAMARA_CPU_THREADS=1 OMP_NUM_THREADS=1 PYTHONPATH=. nice -n 5 .venv/bin/python \\
        docs/data/refinement/three_levels.py > docs/data/refinement/three_levels.json

(about 2 minutes on a 2-core machine under a load of 10 to 12). The flights are
``cost.py``'s (beside this script), whose library is looked for at
``../shared/seeds/natural5000``, as the tests look for it.
"""

from __future__ import annotations

import importlib.util
import json
import os
import platform
from pathlib import Path
from typing import Any

SEEDS = ("seed90", "seed130")
GRID, LEVELS, STEPS = 41, 3, 200
ONE_SECOND = 10_000
"""Level-0 steps (0.1 ms) of a 1-s flight."""
BUDGET_MINUTES = 15.0
"""The CPU time a 1-s flight is measured against."""


def cpu_family() -> str:
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.machine()
    fields = dict(
        line.split(":", 1) for line in info.splitlines() if ":" in line and line.count(":") == 1
    )
    family = {k.strip(): v.strip() for k, v in fields.items()}
    isa = "AVX-512" if "avx512f" in family.get("flags", "") else "AVX2"
    return f"{family.get('vendor_id', '?')}, family {family.get('cpu family', '?')}, {isa}"


def flight(key: str) -> dict[str, Any]:
    """One seed's flight as ``samara simulate`` flies it (``cost.py``'s timing)."""
    from shared.nesting import nest

    load_before = os.getloadavg()
    case = {"grid": GRID, "levels": LEVELS, "level_cells": "fit", "steps": STEPS, "refine": 1.0}
    timed = _cost().flight(case, weights=f"{key}=1", mass_model="natural")
    nesting = nest(GRID, LEVELS, timed["level_cells"])
    per_step = timed["cpu_s_per_level0_step"]
    return {
        "seed": key,
        "level_cells": timed["level_cells"],
        "edges": list(nesting.edges),
        "updates_per_level0_step": nesting.updates_per_step,
        "steps": timed["steps"],
        "cpu_s": timed["cpu_s"],
        "wall_s": timed["wall_s"],
        "mlups_per_cpu_second": nesting.updates_per_step * STEPS / timed["cpu_s"] / 1e6,
        "cpu_s_per_level0_step": per_step,
        "one_second_flight_cpu_minutes": per_step * ONE_SECOND / 60.0,
        "over_15_minutes": per_step * ONE_SECOND / 60.0 / BUDGET_MINUTES,
        "final_position": timed["final_position"],
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
    }


def _cost() -> Any:
    """``cost.py`` beside this script, for its flight."""
    spec = importlib.util.spec_from_file_location("cost", Path(__file__).with_name("cost.py"))
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main() -> None:
    flights = [flight(key) for key in SEEDS]
    print(
        json.dumps(
            {
                "what": "3 levels on 41³, level_cells fit, natural masses, 200 level-0 steps, "
                "native kernels, one thread",
                "machine": cpu_family(),
                "cores": os.cpu_count(),
                "grid": GRID,
                "levels": LEVELS,
                "one_second_steps": ONE_SECOND,
                "flights": flights,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
