"""Cells in creases: for each seed (`natural5000`, default spec) at seven orientations, the
cells no open link joins to the border and the cut cells with 20 or more of their 26 links
cut. ``.venv/bin/python docs/data/divergence/crease_cells.py seed120 seed30 ...``"""

import sys

import numpy as np

from cli.output import settings
from shared.schemas import InitialCondition, ShapeWeights, SimulationSpec
from shared.shapes.library import load_library
from shared.shapes.seed import shoot_seed
from shared.sim import simulator as S
from shared.sim.lattice import VELOCITIES
from shared.sim.rigid import euler_matrix

Ci = np.asarray(VELOCITIES)
lib = load_library("natural5000", settings().library_dirs)


def trapped(m):
    reach = np.zeros(m.shape, bool)
    reach[0, :, :] = reach[-1, :, :] = reach[:, 0, :] = reach[:, -1, :] = reach[:, :, 0] = reach[
        :, :, -1
    ] = True
    for _ in range(400):
        new = reach.copy()
        for d in range(1, 27):
            new |= np.roll(reach, shift=tuple(Ci[d]), axis=(0, 1, 2)) & (((m >> d) & 1) == 0)
        if (new == reach).all():
            break
        reach = new
    return ~reach


for key in sys.argv[1:]:
    seed = shoot_seed(lib, ShapeWeights(weights={key: 1.0}))
    spec = SimulationSpec(steps=1)
    run = S._BatchRun(
        [S.FlightItem(seed.mesh, seed.nut, InitialCondition())],
        spec,
        S.RunOptions(kernels="native", threads=1),
        S.select_backend("native", "cpu", 1),
    )
    out = []
    for ang in (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0):
        run.cuts.update(np.stack([euler_matrix((ang, 0.3 * ang, 0.0))]), run.fluid.params)
        m = run.cuts.blocked_mask()[0]
        t = trapped(m)
        pc = np.array([bin(int(x)).count("1") for x in m[m != 0]])
        out.append((int(t.sum()), int((pc >= 20).sum())))
    print(key, "trapped, cells with >=20 cut links per orientation:", out, flush=True)
