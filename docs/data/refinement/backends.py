"""Nested levels on both simulator backends (docs/studies/refinement.md §4): the composite
mass of a vortex carried through a periodic box across the interface, with and without the
reflux; every level's nodes after a few steps at the flight's τ on both backends, against
what each of the scheme's choices changes there; and a short free flight of the built-in
single wing at 2 levels on each backend, against what the two backends' kernels differ by
on one level (the uniform lattice of the finer spacing), the rounding the storage itself
puts into the flight, the scheme's own difference from that uniform lattice, and what the
Taichi flight becomes with one of the scheme's choices taken back. One JSON object:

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
from shared.sim.backends.taichi import TaichiBackend
from shared.sim.simulator import RunOptions, simulate
from shared.sim.testing import LEVELS_FLIGHT, taylor_green

STREAM = np.array([0.05, 0.0, 0.0])
MASS_STEPS = 200
FLIGHT = dataclasses.replace(LEVELS_FLIGHT, steps=40)
"""4 ms of the flight of §3.4, recorded every 10 level-0 steps."""


class SchemeChanged(TaichiBackend):
    """The Taichi kernels with some of the scheme's choices taken back (``NestedFluid``'s
    options): what a coupling that departs from the scheme does to the flight."""

    def __init__(self, **scheme: Any) -> None:
        super().__init__(threads=int(os.environ.get("SAMARA_CPU_THREADS", "1")))
        self.scheme = scheme

    def make_fluid(self, n: int, batch: int = 1, **kw: Any) -> Any:
        return super().make_fluid(n, batch, **kw, **self.scheme)


def mass_drift(kernels: str, levels: int, reflux: bool) -> dict[str, Any]:
    """The worst |M/M₀ − 1| of the composite mass over ``MASS_STEPS`` level-0 steps."""
    fluid = vortex(kernels, levels, 0.56, reflux=reflux)

    def mass() -> float:
        states = [fluid.level_state(level) for level in range(levels)]
        return float(fluid.plan.composite([r for r, _, _ in states])[0])

    start, before, worst = time.perf_counter(), mass(), 0.0
    for step in range(1, MASS_STEPS + 1):
        fluid.step()
        if step % 20 == 0:
            worst = max(worst, abs(mass() / before - 1.0))
    return {
        "grid": fluid.n,
        "steps": MASS_STEPS,
        "worst": worst,
        "seconds": time.perf_counter() - start,
    }


FLIGHT_TAU = 0.50018
"""τ of the flights' air (dx 5 mm, dt 0.1 ms): nearly inviscid, the coupling's stress
matters most."""

FIELD_STEPS = 20

SCHEME_CHOICES: dict[str, dict[str, Any]] = {
    "no ghost strain": {"ghost_strain": False},
    "restriction 2": {"restriction": 2},
    "last stress only": {"stress_mean": False},
    "no reflux": {"reflux": False},
}
"""Each of the scheme's choices taken back (``NestedFluid``'s options)."""


def vortex(kernels: str, levels: int, tau: float, **kw: Any) -> Any:
    """A vortex carried by ``STREAM`` through a periodic box (12³, 16³ at 3 levels) with
    ``levels`` levels inside."""
    n = 12 if levels == 2 else 16
    fluid = make_fluid(n, 1, kernels=kernels, tau=tau, levels=levels, periodic=True, **kw)
    for level in range(levels):
        u = taylor_green(np.asarray(fluid.nesting.coordinates(level)), n, 0.02, STREAM)
        fluid.set_level_state(level, np.ones((1, *u.shape[:-1])), u[None])
    return fluid


def field(kernels: str, levels: int, **kw: Any) -> list[Any]:
    """Every level's (ρ, v*, P) after ``FIELD_STEPS`` level-0 steps at the flight's τ."""
    fluid = vortex(kernels, levels, FLIGHT_TAU, **kw)
    for _ in range(FIELD_STEPS):
        fluid.step()
    return [fluid.level_state(level) for level in range(levels)]


def field_apart(a: list[Any], b: list[Any]) -> dict[str, float]:
    """The largest difference over every level's nodes of ρ, v* and P."""
    return {
        name: max(float(np.abs(np.float64(x[i]) - y[i]).max()) for x, y in zip(a, b, strict=True))
        for i, name in enumerate(("rho", "velocity", "stress"))
    }


def fields() -> dict[str, Any]:
    out: dict[str, Any] = {"tau": FLIGHT_TAU, "steps": FIELD_STEPS}
    for levels in (2, 3):
        native = field("native", levels)
        cases = {"taichi vs native": field_apart(field("taichi", levels), native)}
        for name, kw in SCHEME_CHOICES.items():
            cases[f"native, {name} vs native"] = field_apart(field("native", levels, **kw), native)
        out[f"{levels} levels"] = cases
    return out


def flight(kernels: Any, name: str = "nested", storage: str = "mixed16") -> dict[str, Any]:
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
    out["fields"] = fields()
    runs = {
        "native": flight("native"),
        "taichi": flight("taichi"),
        "native, float32": flight("native", storage="float32"),
        "native, uniform fine": flight("native", "uniform_fine"),
        "taichi, uniform fine": flight("taichi", "uniform_fine"),
        "taichi, no ghost strain": flight(SchemeChanged(ghost_strain=False)),
        "taichi, restriction 2": flight(SchemeChanged(restriction=2)),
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
        "taichi without the ghosts' strain correction vs native": apart(
            runs["taichi, no ghost strain"], runs["native"]
        ),
        "taichi with the children's mean for restriction vs native": apart(
            runs["taichi, restriction 2"], runs["native"]
        ),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
