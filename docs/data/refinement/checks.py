"""The checks of nested lattice levels (docs/studies/refinement.md), the fluid alone, on the
native kernels: mass, the decay of a vortex against the uniform lattices, a uniform stream
under the frame's force, the reflection of a sound pulse, the cost of a step. One JSON
object with a section each:

    PYTHONPATH=. .venv/bin/python docs/data/refinement/checks.py > docs/data/refinement/checks.json

Velocities are lattice units (0.02 = 1 m/s at the defaults); τ = 0.50018 is the flight's
(air at dx 5 mm, dt 0.1 ms). Timings depend on the machine and its load (recorded).
"""

from __future__ import annotations

import json
import os
import time
from typing import Any

import numpy as np

from shared.sim.backends import make_fluid
from shared.sim.testing import drive_frame, taylor_green

FLIGHT_TAU = 0.50018
STREAM = np.array([0.05, 0.0, 0.0])
CS = 1 / np.sqrt(3.0)


def nested(n: int, tau: float, **kw: Any) -> Any:
    return make_fluid(n, 1, kernels="native", tau=tau, levels=kw.pop("levels", 2), **kw)


def start_nested(fluid: Any, field: Any) -> None:
    for level in range(fluid.levels):
        rho, u = field(np.asarray(fluid.nesting.coordinates(level)))
        fluid.set_level_state(level, rho, u)


def composite(fluid: Any, quantity: Any) -> float:
    states = [fluid.level_state(level) for level in range(fluid.levels)]
    return float(fluid.plan.composite([quantity(r, v) for r, v, _ in states])[0])


def uniform(n: int, tau: float, factor: int, field: Any) -> Any:
    """A uniform periodic lattice over the same box, ``factor`` times finer."""
    fluid = make_fluid(
        n * factor, 1, kernels="native", tau=0.5 + factor * (tau - 0.5), periodic=True
    )
    coords = (np.arange(n * factor) + 0.5) / factor - 0.5
    fluid.set_macroscopic(*field(coords))
    return fluid


def vortex_field(n: int, u0: float, stream: np.ndarray) -> Any:
    def field(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = taylor_green(coords, n, u0, stream)
        return np.ones((1, *u.shape[:-1])), u[None]

    return field


def energy_of(stream: np.ndarray) -> Any:
    return lambda r, v: r * ((v - stream) ** 2).sum(-1)


def uniform_total(fluid: Any, factor: int, quantity: Any) -> float:
    r, v = fluid.macroscopic()
    return float(quantity(r, v).astype(np.float64).sum()) / factor**3


def rate(values: list[float], start: int) -> float:
    t = np.arange(len(values))
    return float(-np.polyfit(t[start:], np.log(values[start:]), 1)[0])


# -- mass --------------------------------------------------------------------------------
def worst_mass_drift(fluid: Any, steps: int, every: int) -> float:
    """Largest |ΔM/M| of a nested fluid's composite mass over ``steps`` level-0 steps,
    sampled every ``every``."""
    m0, worst = composite(fluid, lambda r, v: r), 0.0
    for step in range(1, steps + 1):
        fluid.step()
        if step % every == 0:
            worst = max(worst, abs(composite(fluid, lambda r, v: r) / m0 - 1))
    return worst


def mass(n: int, steps: int = 2000, every: int = 20) -> dict[str, Any]:
    """Largest |ΔM/M| over the run (sampled every ``every`` steps) of the vortex (u₀ = 0.02)
    carried by the stream in a periodic box, τ = 0.56, default block (half the grid)."""
    field = vortex_field(n, 0.02, STREAM)
    out: dict[str, Any] = {"grid": n, "steps": steps, "tau": 0.56}
    for label, kw in (("nested", {}), ("nested, no reflux", {"reflux": False})):
        fluid = nested(n, 0.56, periodic=True, **kw)
        start_nested(fluid, field)
        out[label] = worst_mass_drift(fluid, steps, every)
    for label, factor in (("uniform coarse", 1), ("uniform fine", 2)):
        fluid = uniform(n, 0.56, factor, field)
        m0, worst = uniform_total(fluid, factor, lambda r, v: r), 0.0
        for step in range(1, steps + 1):
            for _ in range(factor):
                fluid.step()
            if step % every == 0:
                worst = max(worst, abs(uniform_total(fluid, factor, lambda r, v: r) / m0 - 1))
        out[label] = worst
    return out


# -- decay -------------------------------------------------------------------------------
def decay(nu: float, stream: float, steps: int, start: int, variants: bool) -> dict[str, Any]:
    """Energy decay rates (per level-0 step) of the vortex on 16³ with the default block,
    fitted over [start, steps], against the uniform lattices and 2ν|k|²."""
    n, tau = 16, 0.5 + 3 * nu
    drift = np.array([stream, 0.0, 0.0])
    field, energy = vortex_field(n, 0.02, drift), energy_of(drift)
    k = 2 * np.pi / n
    out: dict[str, Any] = {"tau": tau, "nu": nu, "stream": stream, "steps": steps}
    out["theory"] = 2 * nu * 2 * k * k
    for label, factor in (("uniform coarse", 1), ("uniform fine", 2)):
        fluid = uniform(n, tau, factor, field)
        values = []
        for _ in range(steps):
            for _ in range(factor):
                fluid.step()
            values.append(uniform_total(fluid, factor, energy))
        out[label] = rate(values, start)
    cases: dict[str, dict[str, Any]] = {"nested": {}}
    if variants:
        cases |= {
            "nested, parent's ghost stress": {"ghost_strain": False},
            "nested, children's mean": {"restriction": 2},
            "nested, last stress only": {"stress_mean": False},
            "nested, no reflux": {"reflux": False},
        }
    elif tau < 0.51:
        cases["nested, parent's ghost stress"] = {"ghost_strain": False}
    for label, kw in cases.items():
        fluid = nested(n, tau, periodic=True, **kw)
        start_nested(fluid, field)
        values = []
        for _ in range(steps):
            fluid.step()
            values.append(composite(fluid, energy))
        out[label] = rate(values, start)
        out[label + " / uniform fine"] = out[label] / out["uniform fine"]
    out["uniform coarse / uniform fine"] = out["uniform coarse"] / out["uniform fine"]
    return out


# -- a uniform stream under the frame's force ---------------------------------------------
def frame_stream(levels: int) -> dict[str, Any]:
    """Non-periodic 16³, far field 0.05 at the start, the frame accelerating at a for 200
    steps with the far field following: largest |u − (far + a/2)| on each level over |U|."""
    fluid = nested(16, FLIGHT_TAU, levels=levels, level_cells=8)
    accel = np.array([2.5e-4, -1e-4, 1.5e-4])
    far = drive_frame(fluid, accel, STREAM, 200)
    out: dict[str, Any] = {"levels": levels, "steps": 200, "accel": accel.tolist()}
    for level in range(levels):
        _, v, _ = fluid.level_state(level)
        own = fluid.plan.weights(level) > 0
        u = v[0][own] + 0.5 * accel * 0.5**level
        out[f"level {level}"] = float(np.abs(u - far - 0.5 * accel).max() / np.linalg.norm(STREAM))
    return out


# -- reflection of a sound pulse ----------------------------------------------------------
def reflection(tau: float, sigma: float) -> dict[str, Any]:
    """A plane sound pulse (δρ = 10⁻³, width σ level-0 cells) on the stream, periodic 32³
    with a block of 8³ level-0 cells: the largest difference of the velocity upstream of
    the block (off its shell) from the uniform level-0 lattice's over the 40 steps before
    the pulse comes round again: what the interface sends back."""
    n, k, amp, x0 = 32, 8, 1e-3, 5.0

    def field(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = coords[:, None, None]
        d = sum(amp * np.exp(-0.5 * ((x - x0 + s) / sigma) ** 2) for s in (-n, 0, n))
        m = len(coords)
        rho = np.broadcast_to(1 + d, (m, m, m)).copy()
        u = np.zeros((m, m, m, 3))
        u[..., 0] = STREAM[0] + CS * (rho - 1)
        return rho[None], u[None]

    fluid = nested(n, tau, periodic=True, level_cells=k)
    start_nested(fluid, field)
    ref = uniform(n, tau, 1, field)
    lo, worst = fluid.nesting.offsets[0], 0.0
    for _ in range(40):
        fluid.step()
        ref.step()
        _, vn, _ = fluid.level_state(0)
        _, vr = ref.macroscopic()
        worst = max(worst, float(np.abs(vn[0, : lo - 1] - vr[0, : lo - 1]).max()))
    return {
        "tau": tau,
        "sigma": sigma,
        "of the pulse": worst / (CS * amp),
        "of the stream": worst / float(STREAM[0]),
    }


# -- cost --------------------------------------------------------------------------------
def cost(n: int = 41, steps: int = 20) -> dict[str, Any]:
    """Seconds per level-0 step of the air alone (mixed16, all cores), default block."""

    def seconds(fluid: Any, substeps: int) -> float:
        for _ in range(2):
            fluid.step()
        t0 = time.perf_counter()
        for _ in range(steps * substeps):
            fluid.step()
        return (time.perf_counter() - t0) / steps

    two = nested(n, FLIGHT_TAU)
    out: dict[str, Any] = {"grid": n, "load before": os.getloadavg()[0]}
    out["nested 2 levels"] = seconds(two, 1)
    out["cell updates a step, nested"] = two.nesting.updates_per_step
    out["uniform coarse"] = seconds(make_fluid(n, 1, kernels="native", tau=FLIGHT_TAU), 1)
    fine_n = 2 * n
    out["uniform fine (2 steps)"] = seconds(
        make_fluid(fine_n, 1, kernels="native", tau=0.5 + 2 * (FLIGHT_TAU - 0.5)), 2
    )
    out["cell updates a step, uniform fine"] = 2 * fine_n**3
    out["load after"] = os.getloadavg()[0]
    return out


def main() -> None:
    result: dict[str, Any] = {"cpus": os.cpu_count()}
    result["mass"] = [mass(12), mass(16)]
    result["decay"] = [
        decay(0.02, 0.05, 300, 20, True),
        decay(0.02, 0.0, 300, 20, False),
        decay(0.01, 0.0, 300, 20, False),
        decay(0.005, 0.0, 300, 20, False),
        decay((FLIGHT_TAU - 0.5) / 3, 0.0, 1000, 100, True),
        decay((FLIGHT_TAU - 0.5) / 3, 0.05, 1000, 100, False),
    ]
    result["frame stream"] = [frame_stream(2), frame_stream(3)]
    result["reflection"] = [
        reflection(tau, sigma) for tau in (0.56, FLIGHT_TAU) for sigma in (1.5, 2.0, 3.0)
    ]
    result["cost"] = cost()
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
