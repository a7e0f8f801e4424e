"""Collect the divergence sweep: the ``summary.json`` and trajectories that `samara study
fidelity --out DIR/MASS_MODEL ...` wrote for each mass model, into one JSON on stdout.

    .venv/bin/python docs/data/divergence/collect.py DIR shell paper natural > sweep.json

A row per flight flown: seed, mass model, outcome (``flew`` the whole flight, ``diverged``
with the reason and step, or ``infeasible``), steps run, the highest lattice Mach number,
descent (m/s) and mean |ω_z| (rad/s) over the tail, the motion pattern and whether it
autorotates (``shared.sim.motion``).
"""

import json
import math
import sys
from pathlib import Path

from shared.sim.trajectory import Trajectory

root, models = Path(sys.argv[1]), sys.argv[2:]
rows, specs = [], {}
for model in models:
    summary = root / model / "summary.json"
    if not summary.exists():
        continue
    data = json.loads(summary.read_text())
    keys = ("grid", "levels", "level_cells", "dx", "dt", "steps", "wall", "positivity")
    specs[model] = {k: data["spec"][k] for k in keys}
    for seed in data["seeds"]:
        row = {"seed": seed["key"], "mass_model": model}
        npz = root / model / f"{seed['key']}.npz"
        if seed["diverged"] is None and npz.exists():
            diag = Trajectory.load_npz(npz).diagnostics
            row |= {
                "outcome": "flew",
                "steps": int(diag["steps"]),
                "max_mach": diag["max_mach"],
                "descent": seed["descent_speed"],
                "spin": seed["spin_rate"],
                "pattern": seed["pattern"],
                "autorotates": seed["autorotates"],
            }
        else:
            row |= {
                "outcome": seed["pattern"],
                "message": seed["diverged"],
                "descent": None if math.isnan(seed["descent_speed"]) else seed["descent_speed"],
            }
        rows.append(row)
json.dump({"specs": specs, "flights": rows}, sys.stdout, indent=2)
print()
