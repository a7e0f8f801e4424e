"""The subgrid term on smooth flow (docs/studies/mass-models.md): a Taylor–Green vortex in a
periodic box at the flight's collision (τ of the default air and lattice), its energy decay
rate over the molecular one, 2ν|k|², with the Smagorinsky constant C = 0.14 and C = 0 (the
default). 16³ for 1000 steps and 32³ for 2000, u₀ = 0.02 and 0.005 lattice (1 and 0.25 m/s
at the defaults), the rate fitted to log energy past the first 100 steps, as the
default-suite test `test_taylor_green_at_the_flight_settings_decays_at_the_molecular_rate`
does at 16³, u₀ = 0.02. The fluid alone, on the native kernels. One JSON object on stdout:

    PYTHONPATH=. nice -n 10 .venv/bin/python docs/data/mass-models/viscosity.py \
        > docs/data/mass-models/viscosity.json
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np

from shared.schemas import SimulationSpec
from shared.sim.backends import make_fluid
from shared.sim.testing import taylor_green
from shared.sim.units import LatticeUnits

LATTICES = ((16, 1000), (32, 2000))
"""(edge in cells, steps)."""
AMPLITUDES = (0.02, 0.005)
CONSTANTS = (0.14, 0.0)
FIT_FROM = 100


def decay(n: int, steps: int, u0: float, smagorinsky: float, tau: float) -> dict[str, Any]:
    nu = (tau - 0.5) / 3.0
    k = 2 * np.pi / n
    fluid = make_fluid(
        n, 1, kernels="native", tau=tau, smagorinsky=smagorinsky, periodic=True, threads=1
    )
    fluid.set_macroscopic(np.ones((1, n, n, n)), taylor_green(np.arange(n), n, u0)[None])
    energy = []
    for _ in range(steps):
        fluid.step()
        r, v = fluid.macroscopic()
        energy.append(float((r * (v**2).sum(-1)).astype(np.float64).sum()))
    t = np.arange(1, steps + 1)
    rate = float(-np.polyfit(t[FIT_FROM:], np.log(energy)[FIT_FROM:], 1)[0])
    molecular = 2 * nu * 2 * k * k
    return {
        "grid": n,
        "steps": steps,
        "u0": u0,
        "smagorinsky": smagorinsky,
        "rate_per_step": rate,
        "molecular_rate_per_step": molecular,
        "ratio": rate / molecular,
    }


def main() -> None:
    spec = SimulationSpec()
    tau = LatticeUnits.from_spec(spec).tau(spec.viscosity)
    runs = [
        decay(n, steps, u0, c, tau) for n, steps in LATTICES for u0 in AMPLITUDES for c in CONSTANTS
    ]
    payload = {
        "command": "PYTHONPATH=. .venv/bin/python docs/data/mass-models/viscosity.py",
        "tau": tau,
        "default_smagorinsky": spec.smagorinsky,
        "fit_from_step": FIT_FROM,
        "runs": runs,
    }
    json.dump(payload, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
