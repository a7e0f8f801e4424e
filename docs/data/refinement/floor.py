"""The mass of one uniform lattice, no levels: how far float32 arithmetic alone moves it.
The vortex of checks.py (u₀ = 0.02, carried by a stream of 0.05 or still) in a periodic
box at τ = 0.56, and a uniform stream: largest |ΔM/M| over 2000 steps (sampled every 20).
Run with PYTHONPATH at the checkout whose kernels to measure, labelled:

    PYTHONPATH=. .venv/bin/python docs/data/refinement/floor.py new > docs/data/refinement/floor_new.json
"""

import json
import sys

import numpy as np

from shared.sim.backends import make_fluid


def drift(n: int, u0: float, stream: float, storage: str, steps: int = 2000) -> float:
    fluid = make_fluid(n, 1, kernels="native", tau=0.56, periodic=True, storage=storage)
    k = 2 * np.pi / n
    x, y, _ = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    u = np.zeros((1, n, n, n, 3))
    u[0, ..., 0] = u0 * np.cos(k * x) * np.sin(k * y) + stream
    u[0, ..., 1] = -u0 * np.sin(k * x) * np.cos(k * y)
    fluid.set_macroscopic(np.ones((1, n, n, n)), u)
    m0, worst = float(fluid.macroscopic()[0].astype(np.float64).sum()), 0.0
    for step in range(1, steps + 1):
        fluid.step()
        if step % 20 == 0:
            m = float(fluid.macroscopic()[0].astype(np.float64).sum())
            worst = max(worst, abs(m / m0 - 1))
    return worst


rows = []
for n, u0, stream in ((16, 0.02, 0.05), (16, 0.02, 0.0), (16, 0.005, 0.0), (8, 0.0, 0.05)):
    for storage in ("mixed16", "float32"):
        rows.append(
            {
                "kernels": sys.argv[1],
                "grid": n,
                "u0": u0,
                "stream": stream,
                "storage": storage,
                "largest |dM/M|": drift(n, u0, stream, storage),
            }
        )
print(json.dumps(rows, indent=1))
