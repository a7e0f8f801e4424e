"""Diagnose a divergence: the body's state and the lattice's hot spots every 50 steps.

    .venv/bin/python docs/data/divergence/diagnose.py KEY MASS_MODEL STEPS '{"start": 3400}'

(`natural5000`; the JSON holds SimulationSpec fields, ``start``: the first step with a row
every 50 steps, a row every 1000 before it). Each row: body velocity (m/s) and ω (rad/s),
far-field and largest lattice Mach, the fastest cell and its distance (cells) from the
nearest cut cell and its count of cut links, the 99th percentile of |v − v_far|, the
density range, the lowest f_i of the plain second-order rebuild (without the
third-order term) and where, the count of cells with a negative one,
the largest |P| and where; every 200 steps the cells no open link joins to the border
(``trapped``). The last line is the outcome.
"""

import json
import sys

import numpy as np

from cli.output import settings
from shared.schemas import InitialCondition, ShapeWeights, SimulationSpec
from shared.shapes.library import load_library
from shared.shapes.seed import shoot_seed
from shared.sim import simulator as S
from shared.sim.lattice import VELOCITIES, WEIGHTS

key, mass, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
extra = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
START0 = int(extra.pop("start", 4000))
lib = load_library(extra.pop("library", "natural5000"), settings().library_dirs)
seed = shoot_seed(lib, ShapeWeights(weights={key: 1.0}))
spec = SimulationSpec(steps=steps, mass_model=mass, record_every=100, **extra)
C = np.asarray(VELOCITIES, float)
Ci = np.asarray(VELOCITIES)
W = np.asarray(WEIGHTS)
H2 = np.einsum("ia,ib->iab", C, C) - np.eye(3) / 3
rows = []
START = START0
orig = S._BatchRun._check_lattice


def check(self, step):
    if step % 50 == 0 and (step >= START or step % 1000 == 0):
        rho, vel = self.fluid.macroscopic()
        P = self.fluid.second_order()
        r, v, p = rho[0].astype(float), vel[0].astype(float), P[0].astype(float)
        far = self.params[0, 3:6].astype(float)
        dv = np.linalg.norm(v - far, axis=-1)
        sp = np.linalg.norm(v, axis=-1)
        i = np.unravel_index(np.argmax(sp), sp.shape)
        # min rebuilt f over the lattice
        Pm = np.zeros((*p.shape[:-1], 3, 3))
        idx = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]
        for k, (a, b) in enumerate(idx):
            Pm[..., a, b] = p[..., k]
            Pm[..., b, a] = p[..., k]
        e = v @ C.T
        v2 = (v * v).sum(-1)[..., None]
        poly = 1 + 3 * e + 4.5 * e**2 - 1.5 * v2 + 4.5 * e * (e**2 - v2)
        f = W * (r[..., None] * poly + 4.5 * np.einsum("...ab,iab->...i", Pm, H2))
        fmin = f.min(-1)
        j = np.unravel_index(np.argmin(fmin), fmin.shape)
        blocked = self.cuts.blocked_mask()[0] != 0
        bl = np.argwhere(blocked)

        def dsurf(q: tuple[int, ...]) -> float:
            return float(np.min(np.linalg.norm(bl - np.asarray(q), axis=1))) if len(bl) else -1

        pn = np.sqrt((p[..., :3] ** 2).sum(-1) + 2 * (p[..., 3:] ** 2).sum(-1))
        k = np.unravel_index(np.argmax(pn), pn.shape)
        row = dict(
            step=step,
            vel=self.bodies.velocity[0].round(3).tolist(),
            omega=self.omega[0].round(2).tolist(),
            far_mach=float(np.linalg.norm(far) * np.sqrt(3)),
            max_mach=float(sp.max() * np.sqrt(3)),
            at=list(map(int, i)),
            at_surf=dsurf(i),
            p99_dv=float(np.percentile(dv, 99)),
            rho=[float(r.min()), float(r.max())],
            fmin=float(fmin.min()),
            fmin_at=list(map(int, j)),
            fmin_surf=dsurf(j),
            n_neg=int((fmin < 0).sum()),
            pmax=float(pn.max()),
            pmax_at=list(map(int, k)),
            pmax_surf=dsurf(k),
            accel=self.accel[0].round(2).tolist(),
            load=self.prev_load[0].round(5).tolist(),
        )
        m = self.cuts.blocked_mask()[0]
        row["at_cut_links"] = int(bin(int(m[i])).count("1"))
        if step % 200 == 0:
            reach = np.zeros(m.shape, bool)
            reach[0, :, :] = reach[-1, :, :] = reach[:, 0, :] = reach[:, -1, :] = reach[
                :, :, 0
            ] = reach[:, :, -1] = True
            for _ in range(400):
                new = reach.copy()
                for d in range(1, 27):
                    cx, cy, cz = Ci[d]
                    # x pulls from x - c_d: open when bit d of x is clear; then x reachable if x - c_d is
                    src = np.roll(reach, shift=(cx, cy, cz), axis=(0, 1, 2))
                    new |= src & (((m >> d) & 1) == 0)
                if (new == reach).all():
                    break
                reach = new
            trapped = ~reach
            row["trapped"] = int(trapped.sum())
            row["max_trapped"] = bool(trapped[i])
            if trapped.any():
                row["trapped_max_mach"] = float(sp[trapped].max() * np.sqrt(3))
                row["trapped_rho"] = [float(r[trapped].min()), float(r[trapped].max())]
                row["free_max_mach"] = float(sp[~trapped].max() * np.sqrt(3))
        rows.append(row)
        print(json.dumps(row), flush=True)
    return orig(self, step)


S._BatchRun._check_lattice = check
try:
    tr = S.simulate(seed.mesh, seed.nut, InitialCondition(), spec)
    print(json.dumps({"done": True, "v": tr.velocity[-1].tolist()}))
except Exception as exc:
    print(json.dumps({"error": str(exc)}))
