"""A uniform stream at the flight τ in a periodic 16³ box, noise 1e-4 on ρ and v: does the
noise grow? One JSON object a line: code label, stream speed, direction, step, largest
|v − U|, largest |ρ − 1|. Run with PYTHONPATH at the checkout whose kernels to test:

    PYTHONPATH=. .venv/bin/python docs/data/divergence/stream_noise.py new > stream_new.jsonl
"""

import json
import sys

import numpy as np

from shared.schemas import SimulationSpec
from shared.sim.backends import make_fluid
from shared.sim.units import LatticeUnits

label = sys.argv[1]
spec = SimulationSpec()
tau = LatticeUnits.from_spec(spec).tau(spec.viscosity)
n, steps = 16, 3000
for speed, direction, limited in (
    (0.0, (1, 0, 0), False),
    (0.05, (1, 0, 0), False),
    (0.1, (1, 0, 0), False),
    (0.15, (1, 0, 0), False),
    (0.2, (1, 0, 0), False),
    (0.15, (1, 1, 1), False),
    (0.1, (1, 0, 0), True),
):
    unit = np.asarray(direction, float) / np.linalg.norm(direction)
    stream = speed * unit
    rng = np.random.default_rng(0)
    fluid = make_fluid(
        n, 1, kernels="native", tau=tau, periodic=True, positivity=limited, threads=1
    )
    fluid.set_macroscopic(
        1.0 + 1e-4 * rng.standard_normal((1, n, n, n)),
        stream + 1e-4 * rng.standard_normal((1, n, n, n, 3)),
    )
    for step in range(1, steps + 1):
        fluid.step()
        if step % 300 == 0:
            rho, v = fluid.macroscopic()
            dv = float(np.abs(v - stream).max())
            row = {
                "code": label,
                "speed": speed,
                "direction": list(direction),
                "positivity": limited,
                "step": step,
                "max_dv": dv if np.isfinite(dv) else None,
                "max_drho": float(np.abs(rho - 1).max()) if np.isfinite(rho).all() else None,
            }
            print(json.dumps(row), flush=True)
            if not np.isfinite(dv) or dv > 0.3:
                break
