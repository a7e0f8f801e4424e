"""Which channel of the coupling carries the nested lattice's excess decay at the flight τ
(docs/studies/refinement.md, §2.2): the vortex of checks.py on 16³ (default block, τ =
0.50018, steps 100–1000) on the nested lattice stepped in lock with the uniform lattice of
the finer spacing, whose nodes include the finer level's (ghosts too). Each case takes one
of the ghosts' quantities (ρ, v*, P) from the uniform fine lattice at the same time instead
of from the parent (with the velocity, the face ghosts' strain correction is off: it is
for ghosts that hold the parent's interpolant), or scales the ghosts' stress; the rest is
the scheme. Decay rates over the uniform fine lattice's, without and with the stream:

    PYTHONPATH=. .venv/bin/python docs/data/refinement/channels.py > docs/data/refinement/channels.json
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np
from checks import FLIGHT_TAU, energy_of, rate, start_nested, uniform, uniform_total, vortex_field

from shared.sim.backends.native.nested import NestedNativeFluid


class LockedToFine(NestedNativeFluid):
    """Two levels; the uniform fine lattice ``fine`` steps with the finer level, and the
    ghosts' ``take`` (a subset of "rvp") come from it after each fill. With ``coarse`` (the
    uniform lattice of level 0's spacing, stepped with level 0), the covered nodes of level
    0 take its state after the restriction instead of the finer level's."""

    def lock(self, fine: Any, take: str, p_factor: float, coarse: Any = None) -> None:
        self.fine, self.take, self.p_factor, self.coarse = fine, take, p_factor, coarse
        m, lo = self.nesting.edges[1], self.nesting.offsets[0]
        self.block = slice(2 * lo - 1, 2 * lo - 1 + m)  # the finer level's nodes in fine
        j = np.arange(m)
        x, y, z = np.meshgrid(j, j, j, indexing="ij")
        self.shell = np.isin(x, (0, m - 1)) | np.isin(y, (0, m - 1)) | np.isin(z, (0, m - 1))

    def _take(self, arrays: Any) -> None:
        m, e = self.nesting.edges[1], self.fine.n
        f32, f16 = self.fine._read()
        b, s = self.block, self.shell
        a32 = f32.reshape(4, e, e, e)[:, b, b, b]
        a16 = f16.reshape(6, e, e, e)[:, b, b, b]
        c32, c16 = arrays[0].reshape(4, m, m, m), arrays[1].reshape(6, m, m, m)
        if "r" in self.take:
            c32[0, s] = a32[0, s]
        if "v" in self.take:
            c32[1:4, s] = a32[1:4, s]
        if "p" in self.take:
            c16[:, s] = a16[:, s]

    def _advance(self, level: int) -> None:
        lv = self._levels[0]
        lv.stream()
        coupling, child = self._couplings[0], self._levels[1]
        ratio = self.plan.ratios[0] * self.p_factor
        # the strain correction is for ghosts that hold the parent's interpolant
        strain = 0.0 if "v" in self.take else self.plan.strains[0]
        if self.reflux:
            coupling.exchange(0, lv.now)
        for theta in (0.0, 0.5):
            coupling.ghosts(lv.now, lv.next, theta, child.now, ratio, self.shifts[0], strain=strain)
            self._take(child.now)
            if self.reflux:
                coupling.exchange(1, child.now)
            child.stream()
            child.swap()
            self.fine.step()
        coupling.ghosts(lv.now, lv.next, 1.0, child.now, ratio, self.shifts[0], strain=strain)
        self._take(child.now)
        coupling.restrict(
            lv.next,
            child.now,
            1.0 / ratio,
            self.unshifts[0],
            child.next,
            0.5,
            stress=self.restrict_stress,
        )
        if self.coarse is not None:
            self.coarse.step()
            n, lo, k = self.n, self.nesting.offsets[0], self.nesting.cells[0]
            c = slice(lo, lo + k)
            for mine, theirs in zip(lv.next, self.coarse._read(), strict=True):
                width = len(mine) // n**3
                mine.reshape(width, n, n, n)[:, c, c, c] = theirs.reshape(width, n, n, n)[
                    :, c, c, c
                ]
        if self.reflux:
            coupling.reflux(lv.next)
        lv.swap()


def case(
    stream: float,
    take: str,
    p_factor: float = 1.0,
    steps: int = 1000,
    *,
    parent_from_coarse: bool = False,
    **scheme: Any,
) -> dict[str, Any]:
    """``parent_from_coarse``: level 0's covered nodes from the uniform coarse lattice;
    ``scheme``: the nested fluid's options (``reflux``, ``restrict_stress``)."""
    n, start = 16, 100
    drift = np.array([stream, 0.0, 0.0])
    field, energy = vortex_field(n, 0.02, drift), energy_of(drift)
    fluid = LockedToFine(n, 1, tau=FLIGHT_TAU, levels=2, periodic=True, **scheme)
    start_nested(fluid, field)
    fine = uniform(n, FLIGHT_TAU, 2, field)
    fluid.lock(
        fine, take, p_factor, uniform(n, FLIGHT_TAU, 1, field) if parent_from_coarse else None
    )
    nested_e, fine_e = [], []
    for _ in range(steps):
        fluid.step()
        nested_e.append(
            float(
                fluid.plan.composite(
                    [energy(r, v) for r, v, _ in (fluid.level_state(i) for i in range(2))]
                )[0]
            )
        )
        fine_e.append(uniform_total(fine, 2, energy))
    out: dict[str, Any] = {
        "stream": stream,
        "from the uniform fine lattice": take,
        "ghost stress factor": p_factor,
    }
    if parent_from_coarse or scheme:
        out["covered nodes from the uniform coarse lattice"] = parent_from_coarse
        out["scheme"] = scheme
    out["nested / uniform fine"] = rate(nested_e, start) / rate(fine_e, start)
    return out


def main() -> None:
    out: dict[str, Any] = {"tau": FLIGHT_TAU, "load before": os.getloadavg()[0], "cases": []}
    for stream, take, factor in (
        (0.0, "", 1.0),
        (0.0, "v", 1.0),
        (0.0, "p", 1.0),
        (0.0, "", 0.99),
        (0.0, "", 1.01),
        (0.05, "", 1.0),
        (0.05, "v", 1.0),
        (0.05, "r", 1.0),
        (0.05, "p", 1.0),
    ):
        out["cases"].append(case(stream, take, factor))
    out["load after"] = os.getloadavg()[0]
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
