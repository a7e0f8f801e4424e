"""Where the nested lattice's excess decay with a stream crossing the interface at the flight
τ comes from, and what keeping the parent's own stress on its covered nodes gives
(docs/studies/refinement.md §2.2, §5):

* the locked vortex of channels.py (16³, τ = 0.50018, steps 100–1000, no reflux unless
  stated), its ghosts all from the uniform fine lattice and/or level 0's covered nodes from
  the uniform coarse lattice (stepped with level 0, copied over after the restriction),
  and the scheme with its ghosts' stress rescaled by 1 ∓ 10⁻³;
* the vortex of checks.py on the plain nested lattice, the scheme and the restriction
  without the stress (``restrict_stress=False``), fitted over steps 100–1000 and 100–2000;
* the decay rate of the stream-crossing vortex in windows of 250 steps up to 3000, with
  either restriction;
* hybrids (``Hybrid``): the parent's own stress on the covered nodes within 1 or 2 of the
  block's faces only, the restricted one deeper in; or the parent's own stress on every
  covered node with the ghosts interpolating the restricted one;
* the held plate of §3.4 (4 × 4 cells, 2 levels) with each restriction;
* the grid-scale part of the stream-crossing vortex's velocity up to step 3000, with each
  restriction;
* the mass of the stream-crossing vortex at the flight τ over 2000 level-0 steps;
* the node-by-node case of backends.py (12³, 2 levels, 20 steps at the flight τ) with the
  parent's own stress: Taichi against native, and native against the scheme.

    PYTHONPATH=. .venv/bin/python docs/data/refinement/parent_stress.py > docs/data/refinement/parent_stress.json
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
from channels import case
from checks import (
    FLIGHT_TAU,
    composite,
    energy_of,
    nested,
    rate,
    start_nested,
    uniform,
    uniform_total,
    vortex_field,
    worst_mass_drift,
)

from shared.sim.backends.native.nested import NestedNativeFluid
from shared.sim.testing import LEVELS_SMALL_PLATE

_RESTRICT, _GHOSTS = NestedNativeFluid._restrict, NestedNativeFluid._ghosts


class Hybrid:
    """Hooks for NestedNativeFluid: the stress restricted, then the parent's own put back
    on the covered nodes within ``depth`` of the faces (None: all of them); ``ghosts_see``:
    the ghost fill interpolates the restricted stress of the covered nodes at t."""

    depth: int | None = None
    ghosts_see = False

    @staticmethod
    def _covered(fluid: Any, level: int, array: np.ndarray) -> tuple[np.ndarray, Any]:
        n, lo, k = (
            fluid.nesting.edges[level],
            fluid.nesting.offsets[level],
            fluid.nesting.cells[level],
        )
        j = np.arange(k) + lo
        x, y, z = np.meshgrid(j, j, j, indexing="ij")
        depth = np.minimum.reduce([np.minimum(a - lo, lo + k - 1 - a) for a in (x, y, z)])
        keep = depth < (k if Hybrid.depth is None else Hybrid.depth)
        c = slice(lo, lo + k)
        return array.reshape(6, -1, n, n, n)[:, :, c, c, c], keep

    @staticmethod
    def restrict(fluid: Any, level: int, p_mix: float, stress: bool) -> None:
        lv = fluid._levels[level]
        block, keep = Hybrid._covered(fluid, level, lv.next[1])
        own = block.copy()
        _RESTRICT(fluid, level, p_mix, True)
        if Hybrid.ghosts_see:
            fluid._restricted = (level, 1 - lv.current, block.copy())
        block[:, :, keep] = own[:, :, keep]

    @staticmethod
    def ghosts(fluid: Any, level: int, theta: float, strain: float, every: bool = False) -> None:
        lv = fluid._levels[level]
        held = getattr(fluid, "_restricted", None)
        if every or held is None or held[:2] != (level, lv.current):
            _GHOSTS(fluid, level, theta, strain, every)
            return
        block, _ = Hybrid._covered(fluid, level, lv.now[1])
        own = block.copy()
        block[...] = held[2]
        _GHOSTS(fluid, level, theta, strain, every)
        block[...] = own


@contextmanager
def hybrid(depth: int | None, ghosts_see: bool) -> Iterator[None]:
    Hybrid.depth, Hybrid.ghosts_see = depth, ghosts_see
    NestedNativeFluid._restrict = Hybrid.restrict  # type: ignore[method-assign]
    NestedNativeFluid._ghosts = Hybrid.ghosts  # type: ignore[method-assign]
    try:
        yield
    finally:
        NestedNativeFluid._restrict = _RESTRICT  # type: ignore[method-assign]
        NestedNativeFluid._ghosts = _GHOSTS  # type: ignore[method-assign]


def decay(
    stream: float,
    steps: int,
    windows: int = 0,
    *,
    u0: float = 0.02,
    shift: float = 0.0,
    **scheme: Any,
) -> dict[str, Any]:
    """The vortex (16³, default block; of amplitude ``u0``, moved by ``shift`` level-0 cells
    along x) on the nested lattice over the uniform fine one, fitted over steps
    100–``steps`` and 100–1000 (and in windows of ``windows`` steps)."""
    n = 16
    drift = np.array([stream, 0.0, 0.0])
    plain, energy = vortex_field(n, u0, drift), energy_of(drift)

    def field(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return plain(coords + shift)

    fluid = nested(n, FLIGHT_TAU, periodic=True, **scheme)
    start_nested(fluid, field)
    fine = uniform(n, FLIGHT_TAU, 2, field)
    e_nested, e_fine = [], []
    for _ in range(steps):
        fluid.step()
        fine.step()
        fine.step()
        e_nested.append(composite(fluid, energy))
        e_fine.append(uniform_total(fine, 2, energy))
    out: dict[str, Any] = {
        "stream": stream,
        "scheme": scheme,
        "steps": steps,
        "nested / uniform fine, 100-1000": rate(e_nested[:1000], 100) / rate(e_fine[:1000], 100),
    }
    if steps > 1000:
        out[f"nested / uniform fine, 100-{steps}"] = rate(e_nested, 100) / rate(e_fine, 100)
    if windows:
        out["windows"] = [
            [a, a + windows, rate(e_nested[a : a + windows], 0) / rate(e_fine[a : a + windows], 0)]
            for a in range(0, steps, windows)
        ]
    return out


def grid_noise(restrict_stress: bool, steps: int = 3000, every: int = 500) -> dict[str, Any]:
    """The stream-crossing vortex (16³) at the flight τ: the largest grid-scale part of v*_y
    (v*_y less the mean of its six neighbours) on each level's nodes off its outer layer,
    every ``every`` steps."""
    field = vortex_field(16, 0.02, np.array([0.05, 0.0, 0.0]))
    fluid = nested(16, FLIGHT_TAU, periodic=True, restrict_stress=restrict_stress)
    start_nested(fluid, field)
    rows = []
    for step in range(1, steps + 1):
        fluid.step()
        if step % every == 0:
            row: list[Any] = [step]
            for level in range(2):
                v = fluid.level_state(level)[1][0, ..., 1]
                around = sum(np.roll(v, s, a) for a in range(3) for s in (1, -1)) / 6
                row.append(float(np.abs(v - around)[1:-1, 1:-1, 1:-1].max()))
            rows.append(row)
    return {"restrict_stress": restrict_stress, "step, level 0, level 1": rows}


def mass(restrict_stress: bool, steps: int = 2000, every: int = 20) -> dict[str, Any]:
    """Largest |ΔM/M| of the stream-crossing vortex (16³) at the flight τ."""
    field = vortex_field(16, 0.02, np.array([0.05, 0.0, 0.0]))
    fluid = nested(16, FLIGHT_TAU, periodic=True, restrict_stress=restrict_stress)
    start_nested(fluid, field)
    worst = worst_mass_drift(fluid, steps, every)
    return {"restrict_stress": restrict_stress, "steps": steps, "worst |dM/M|": worst}


def contract() -> dict[str, Any]:
    """backends.py's node-by-node case (the largest |Δρ|, |Δv*|, |ΔP| over both levels)."""
    from backends import field, field_apart

    own = field("native", 2, restrict_stress=False)
    return {
        "taichi against native, own stress": field_apart(
            field("taichi", 2, restrict_stress=False), own
        ),
        "native, own stress against the scheme": field_apart(own, field("native", 2)),
    }


def main() -> None:
    out: dict[str, Any] = {"tau": FLIGHT_TAU, "load before": os.getloadavg()[0]}
    locked = []
    for stream in (0.05, 0.0):
        for take, coarse in (("rvp", True), ("", True), ("rvp", False), ("", False)):
            locked.append(case(stream, take, parent_from_coarse=coarse, reflux=False))
    own = {"reflux": False, "restrict_stress": False}
    for stream in (0.05, 0.0):
        for take, coarse in (("rvp", True), ("rvp", False), ("", False)):
            locked.append(case(stream, take, parent_from_coarse=coarse, **own))
    locked.append(case(0.05, "rvp", parent_from_coarse=True))
    # the scheme (reflux on) with the ghosts' stress rescaled by 1 ∓ 10⁻³
    locked += [case(0.05, "", factor) for factor in (0.999, 1.001)]
    out["locked"] = locked
    out["decay"] = [
        decay(stream, 2000, **scheme)
        for stream in (0.05, 0.0)
        for scheme in ({}, {"restrict_stress": False}, {"restrict_stress": False, "reflux": False})
    ]
    out["windows"] = [decay(0.05, 3000, 250, restrict_stress=r) for r in (True, False)]
    plate = LEVELS_SMALL_PLATE
    fine, _ = plate.drag(FLIGHT_TAU, factor=2)
    out["held plate"] = {"uniform fine": fine}
    for label, kw in (("nested", {}), ("nested, own stress", {"restrict_stress": False})):
        cd, _ = plate.drag(FLIGHT_TAU, levels=2, level_cells=plate.level_cells, **kw)
        out["held plate"][label] = cd
        out["held plate"][label + " / uniform fine"] = cd / fine
    out["hybrids"] = []
    for depth, see in ((1, False), (2, False), (None, True)):
        with hybrid(depth, see):
            cd, _ = plate.drag(FLIGHT_TAU, levels=2, level_cells=plate.level_cells)
            row: dict[str, Any] = {"own stress within": depth, "ghosts see the restricted": see}
            for stream in (0.05, 0.0):
                row[f"stream {stream}"] = decay(stream, 1000)["nested / uniform fine, 100-1000"]
            row["held plate / uniform fine"] = cd / fine
        out["hybrids"].append(row)
    out["grid noise"] = [grid_noise(True), grid_noise(False)]
    out["mass"] = [mass(True), mass(False)]
    out["contract"] = contract()
    out["load after"] = os.getloadavg()[0]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
