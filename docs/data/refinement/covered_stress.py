"""Stresses for level 0's covered nodes other than the restricted one, and where the late
growth of the stream-crossing vortex's decay comes from (docs/studies/refinement.md §2.2,
§5). Each treatment is a hook over the native restriction (``covered``); the vortex of
checks.py (16³, τ = 0.50018, the reflux on) over the uniform fine lattice, fitted over
steps 100–1000 and 100–3000 and in windows of 250 steps (``decay``), with the stream of 0.05
and without:

* ``scheme``: the restricted stress (the default), ``own``: the stress of level 0's own
  collision (``restrict_stress=False``);
* ``ce``: the Chapman–Enskog stress of the restricted velocity, P = 2 c_s² (1 − τ) ρ S with S
  by centred differences on level 0;
* ``departure``: the own stress plus that of the strain of the restriction's change of the
  velocity, P_own + 2 c_s² (1 − τ) ρ S(v*_restricted − v*_own) (as the face ghosts' strain
  correction of §1.3 does for the finer level);
* ``reequilibrate``: the own collision redone about the restricted ρ and v*, P_own − (1 −
  1/τ) (Π_eq(ρ, v*) − Π_eq(ρ_own, v*_own)), Π_eq = ρ (c_s² δ + v* v*);
* ``blend``: the mean of the restricted and the own stress;
* ``time`` (steps 100–1000): the restricted stress from the finer level's states at t, t + ½
  and t + 1 with weights that cancel its flip, (−¼, ½, ¾) (centred on t + 1) and (¼, ½, ¼)
  (on t + ½), in place of the scheme's (0, ½, ½);
* ``scaled`` (steps 100–1000): the restricted stress times 0.98, 1.01, 1.02;

then the vortex at rest moved along x by 1–4 level-0 cells against the block (the scheme,
the own stress, ``reequilibrate``), the scheme with streams of 0.025 and 0.1, and the
vortex of u₀ = 0.005 with the stream; the held plate of §3.4 (4 × 4 cells, 2 levels) with
``departure`` and ``reequilibrate``; the 3D part of the stream-crossing vortex (v*_z,
largest on level 0's covered and other nodes, and its grid-scale part, v*_z less the mean
of its six neighbours) every 500 steps; and the uniform fine lattice (32³) with the same
vortex plus a random velocity of 5·10⁻⁴ on every node, against the plain one.

    PYTHONPATH=. .venv/bin/python docs/data/refinement/covered_stress.py > docs/data/refinement/covered_stress.json
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import checks
import numpy as np
from checks import FLIGHT_TAU, nested, start_nested, vortex_field
from parent_stress import decay as moved

from shared.sim.backends.native.nested import NestedNativeFluid
from shared.sim.testing import LEVELS_SMALL_PLATE

_RESTRICT, _STREAM = NestedNativeFluid._restrict, NestedNativeFluid._stream
STEPS = 3000


def strain(v: np.ndarray) -> np.ndarray:
    """(6, B, n, n, n) S (xx, yy, zz, xy, xz, yz) of v (3, B, n, n, n) by centred differences."""
    g = [
        [(np.roll(v[b], -1, 1 + a) - np.roll(v[b], 1, 1 + a)) / 2 for b in range(3)]
        for a in range(3)
    ]
    off = [(g[a][b] + g[b][a]) / 2 for a, b in ((0, 1), (0, 2), (1, 2))]
    return np.stack([g[0][0], g[1][1], g[2][2], *off])


def second(rho: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(6, B, n, n, n) the equilibrium's second moment ρ (c_s² δ + v v)."""
    pairs = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
    return np.stack([rho * (v[a] * v[b] + (a == b) / 3.0) for a, b in pairs])


class Covered:
    """The treatment the hook applies (module docstring)."""

    name = "scheme"
    before: np.ndarray = np.zeros(0)
    weights = (-0.25, 0.5, 0.75)
    factor = 1.0


def restrict(fluid: Any, level: int, p_mix: float, stress: bool) -> None:
    """The restriction, then the covered nodes' stress by :attr:`Covered.name`."""
    name = Covered.name
    if name == "time":
        # the stress from the finer level's three states t, t + ½, t + 1 with the weights
        # Covered.weights (a, b, c): a P(t) + b P(t + ½) + c P(t + 1)
        a, b, c3 = Covered.weights
        child = fluid._levels[level + 1].next[1]
        half = child.copy()
        mixed = (a * Covered.before.astype(np.float32) + b * half.astype(np.float32)) / (1 - c3)
        child[...] = mixed.astype(child.dtype)
        _RESTRICT(fluid, level, 1.0 - c3, True)
        child[...] = half
        return
    if name == "own":
        _RESTRICT(fluid, level, p_mix, False)
        return
    n, lo, k = fluid.nesting.edges[level], fluid.nesting.offsets[level], fluid.nesting.cells[level]
    m32, m16 = fluid._levels[level].next
    q, p = m32.reshape(4, -1, n, n, n), m16.reshape(6, -1, n, n, n)
    own_v, own_p = q[1:4].copy(), p.astype(np.float32) / fluid.p_scale
    own_rho = q[0].copy()
    _RESTRICT(fluid, level, p_mix, name not in ("departure", "reequilibrate"))
    per_strain = 2.0 / 3.0 * (1.0 - fluid.plan.taus[level])
    if name == "ce":
        new = per_strain * q[0] * strain(q[1:4])
    elif name == "departure":
        new = own_p + per_strain * q[0] * strain(q[1:4] - own_v)
    elif name == "reequilibrate":
        new = own_p - (1.0 - 1.0 / fluid.plan.taus[level]) * (
            second(q[0], q[1:4]) - second(own_rho, own_v)
        )
    elif name == "scaled":
        new = Covered.factor * p.astype(np.float32) / fluid.p_scale
    elif name == "blend":
        new = 0.5 * (p.astype(np.float32) / fluid.p_scale + own_p)
    else:
        return
    c = slice(lo, lo + k)
    p[:, :, c, c, c] = (new[:, :, c, c, c] * fluid.p_scale).astype(p.dtype)


def stream(fluid: Any, level: int, cuts: Any) -> None:
    """The stream, the finer level's state before its first half step kept (``time``)."""
    if level == fluid.levels - 1 and Covered.name == "time":
        if getattr(fluid, "_half", 0) == 0:
            Covered.before = fluid._levels[level].now[1].copy()
        fluid._half = 1 - getattr(fluid, "_half", 0)
    _STREAM(fluid, level, cuts)


@contextmanager
def covered(name: str) -> Iterator[None]:
    Covered.name = name
    NestedNativeFluid._restrict = restrict  # type: ignore[method-assign]
    NestedNativeFluid._stream = stream  # type: ignore[method-assign]
    try:
        yield
    finally:
        NestedNativeFluid._restrict = _RESTRICT  # type: ignore[method-assign]
        NestedNativeFluid._stream = _STREAM  # type: ignore[method-assign]


def three_d(name: str, stream: float = 0.05, every: int = 500) -> dict[str, Any]:
    """The 3D part of the vortex on level 0 (module docstring)."""
    field = vortex_field(16, 0.02, np.array([stream, 0.0, 0.0]))
    rows = []
    with covered(name):
        fluid = nested(16, FLIGHT_TAU, periodic=True)
        start_nested(fluid, field)
        n, lo, k = 16, fluid.nesting.offsets[0], fluid.nesting.cells[0]
        inside = np.zeros((n, n, n), bool)
        inside[lo : lo + k, lo : lo + k, lo : lo + k] = True
        for step in range(1, STEPS + 1):
            fluid.step()
            if step % every == 0:
                w = fluid.level_state(0)[1][0, ..., 2]
                grid = np.abs(w - sum(np.roll(w, s, a) for a in range(3) for s in (1, -1)) / 6)
                rows.append(
                    [
                        step,
                        float(np.abs(w[inside]).max()),
                        float(np.abs(w[~inside]).max()),
                        float(grid[inside].max()),
                        float(grid[~inside].max()),
                    ]
                )
    return {
        "covered": name,
        "stream": stream,
        "step, |w| covered, |w| other, grid-scale w covered, other": rows,
    }


def seeded_fine(stream: float, amplitude: float = 5e-4, every: int = 500) -> dict[str, Any]:
    """The uniform fine lattice, the vortex plus a random velocity, against the plain one."""
    drift = np.array([stream, 0.0, 0.0])
    plain, energy = vortex_field(16, 0.02, drift), checks.energy_of(drift)
    rng = np.random.default_rng(1)

    def seeded(coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rho, u = plain(coords)
        return rho, u + amplitude * rng.standard_normal(u.shape)

    ref, fine = checks.uniform(16, FLIGHT_TAU, 2, plain), checks.uniform(16, FLIGHT_TAU, 2, seeded)
    e_ref, e_fine, w = [], [], []
    for step in range(1, STEPS + 1):
        for lattice in (ref, fine, ref, fine):
            lattice.step()
        e_ref.append(checks.uniform_total(ref, 2, energy))
        e_fine.append(checks.uniform_total(fine, 2, energy))
        if step % every == 0:
            w.append([step, float(np.abs(fine.macroscopic()[1][0, ..., 2]).max())])
    return {
        "stream": stream,
        "amplitude": amplitude,
        "seeded / plain, 100-3000": checks.rate(e_fine, 100) / checks.rate(e_ref, 100),
        "windows": [
            [a, a + 250, checks.rate(e_fine[a : a + 250], 0) / checks.rate(e_ref[a : a + 250], 0)]
            for a in range(0, STEPS, 250)
        ],
        "step, |w|": w,
    }


def decay(name: str, stream: float, steps: int, **vortex: float) -> dict[str, Any]:
    """parent_stress.py's vortex (``u0``, ``shift``) with the covered nodes' ``name``, in
    windows of 250 steps."""
    with covered(name):
        out = {"covered": name, **vortex, **moved(stream, steps, 250, **vortex)}
    if name == "time":
        out["weights"] = Covered.weights
    if name == "scaled":
        out["factor"] = Covered.factor
    return out


def main() -> None:
    out: dict[str, Any] = {"tau": FLIGHT_TAU, "load before": os.getloadavg()[0]}
    names = ("scheme", "own", "ce", "departure", "reequilibrate", "blend")
    out["decay"] = [decay(name, stream, STEPS) for name in names for stream in (0.05, 0.0)]
    out["time"] = []
    for weights in ((-0.25, 0.5, 0.75), (0.25, 0.5, 0.25)):
        Covered.weights = weights
        out["time"] += [decay("time", stream, 1000) for stream in (0.05, 0.0)]
    out["scaled"] = []
    for factor in (0.98, 1.01, 1.02):
        Covered.factor = factor
        out["scaled"] += [decay("scaled", stream, 1000) for stream in (0.05, 0.0)]
    out["moved, at rest"] = [
        decay(name, 0.0, 1000, shift=shift)
        for name in ("scheme", "own", "reequilibrate")
        for shift in (1.0, 2.0, 3.0, 4.0)
    ]
    out["stream speed"] = [decay("scheme", stream, 1000) for stream in (0.025, 0.1)]
    out["u0 0.005"] = [
        decay(name, 0.05, STEPS, u0=0.005) for name in ("scheme", "own", "reequilibrate")
    ]
    plate = LEVELS_SMALL_PLATE
    fine, _ = plate.drag(FLIGHT_TAU, factor=2)
    out["held plate / uniform fine"] = {}
    for name in ("departure", "reequilibrate"):
        with covered(name):
            cd, _ = plate.drag(FLIGHT_TAU, levels=2, level_cells=plate.level_cells)
        out["held plate / uniform fine"][name] = cd / fine
    out["3d"] = [three_d(name) for name in ("scheme", "own", "reequilibrate")]
    out["seeded uniform fine"] = [seeded_fine(0.05), seeded_fine(0.0)]
    out["load after"] = os.getloadavg()[0]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
