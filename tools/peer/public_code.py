"""Fly one shot mesh with the paper's public code (its ``LBM.py`` and ``rigid.py``).

Runs in the public code's own environment (Python 3.10, the Taichi and NumPy it pins), not in
samara's: it imports nothing of samara. ``tools/peer/run.py`` calls it once per flight::

    python public_code.py --checkout DIR --mesh seed30.ply --steps 8000 --out seed30.npz

The settings are the public code's own (``sim4opt.py``): 41³ cells, dx = 0.2 m / 40 = 5 mm,
dt = 0.1 ms, ν = 1.5e-5 m²/s, ρ = 1.29 kg/m³, g = −9.8 m/s², 3 cells a template unit, a seed
of 0.5 g with 30 % of it in a nut at the origin of the shot shape's coordinates and the rest
in equal masses on the vertices, centred on cell 20. The flight is released level (Euler
angles 0: the public code's optimisers add a noise of ±0.005 rad, left out so that both
solvers fly the same release) and from rest.

The output ``.npz`` has samara's trajectory layout (SI units, world frame, z up), sampled every
``--record-every`` steps and at step 0:

- ``t``: (n,) s
- ``position``: (n, 3) centre of mass, m (the start is the origin)
- ``rotation``: (n, 3, 3) body-to-world (body = the shot shape as released)
- ``velocity``: (n, 3) m/s
- ``angular_velocity``: (n, 3) rad/s
- ``nut``: (3,) the nut in the shape's coordinates (template units)
- ``wall_seconds``, ``max_lattice_speed`` (the largest |v| in the fluid, lattice units, at
  the samples; the public code has no stability check, so this tells whether a flight left
  the lattice's Mach range), ``mesh_sha256`` (of the mesh file flown) and the versions as
  strings.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SETTINGS = {
    "grid": 41,
    "length_m": 0.2,
    "dt_s": 0.1e-3,
    "nu_m2_s": 1.5e-5,
    "rho_kg_m3": 1.29,
    "gravity_m_s2": -9.8,
    "cells_per_unit": 3.0,
    "mass_kg": 0.0005,
    "nut_fraction": 0.3,
    "euler": [0.0, 0.0, 0.0],
}
"""The public code's flight settings (its ``sim4opt.py``), as this driver flies them."""


class _Positions:
    """The vertex positions in the form ``rigid_body.reinitialize_simulation`` reads them:
    it calls ``from_torch``, which needs only ``.contiguous()`` giving an array Taichi can copy
    (so the public code runs unchanged without PyTorch)."""

    def __init__(self, positions: np.ndarray) -> None:
        self._positions = np.ascontiguousarray(positions, np.float32)

    def contiguous(self) -> np.ndarray:
        return self._positions


def _commit(checkout: Path) -> str:
    """The checkout's commit: ``git rev-parse HEAD``, else a ``COMMIT`` file written beside
    the files (a ``git archive`` export has no ``.git``)."""
    marker = checkout / "COMMIT"
    if marker.exists():
        return marker.read_text().strip()
    out = subprocess.run(
        ["git", "-C", str(checkout), "rev-parse", "HEAD"], capture_output=True, text=True
    )
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def fly(checkout: Path, mesh: Path, steps: int, record_every: int) -> dict[str, object]:
    """Run the public code on ``mesh`` for ``steps`` steps; the arrays and facts above."""
    sys.path.insert(0, str(checkout))
    import taichi as ti

    # one CPU thread, as the recorded runs were made: several flights share the machine
    ti.init(arch=ti.cpu, cpu_max_num_threads=1, random_seed=0, offline_cache=True)
    from LBM import LBM3D  # the public code, imported only after ti.init
    from rigid import rigid_info

    s = SETTINGS
    n = int(s["grid"])
    dx = float(s["length_m"]) / (n - 1)
    dt = float(s["dt_s"])
    rho = float(s["rho_kg_m3"])
    c_m = rho * dx**3
    gravity_star = float(s["gravity_m_s2"]) / (dx / dt / dt)
    nu_star = float(s["nu_m2_s"]) / (dx * dx / dt)
    vec3 = ti.math.vec3
    k = float(s["cells_per_unit"])
    info = rigid_info(
        str(mesh),
        float(s["mass_kg"]) / c_m,
        vec3(0, 0, 0),
        vec3(0, 0, 0),  # the nut: the origin of the shot shape's own coordinates
        float(s["nut_fraction"]),
        vec3(k, k, k),
        vec3(20.0),
        vec3(0, 0, 0),
        vec3(0, 0, 0),
        gravity_star,
        vec3(*s["euler"]),
    )
    lbm = LBM3D(n, n, n, nu_star, info)
    lbm.init_simulation()
    lbm.rb.reinitialize_simulation(info, _Positions(lbm.rb.pos_numpy))

    rb = lbm.rb
    t, pos, rot, vel, omega = [], [], [], [], []
    max_speed = 0.0

    def record(step: int) -> None:
        nonlocal max_speed
        t.append(step * dt)
        pos.append(rb.global_mass_center[None].to_numpy() * dx)
        rot.append(rb.frame[None].to_numpy())
        vel.append(rb.lin_vel[None].to_numpy() * dx / dt)
        omega.append(rb.ang_vel[None].to_numpy() / dt)
        speed = float(np.linalg.norm(lbm.v.to_numpy(), axis=-1).max())
        max_speed = max(max_speed, speed)

    start = time.perf_counter()
    record(0)
    for step in range(1, steps + 1):
        lbm.step()
        if step % record_every == 0 or step == steps:
            record(step)
        if step % 1000 == 0:  # progress: a flight takes minutes to tens of minutes on a CPU
            print(f"step {step}/{steps} ({time.perf_counter() - start:.0f} s)", flush=True)
    wall = time.perf_counter() - start
    return {
        "t": np.asarray(t, np.float64),
        "position": np.asarray(pos, np.float64),
        "rotation": np.asarray(rot, np.float64),
        "velocity": np.asarray(vel, np.float64),
        "angular_velocity": np.asarray(omega, np.float64),
        "nut": np.zeros(3),
        "wall_seconds": np.float64(wall),
        "max_lattice_speed": np.float64(max_speed),
        "mesh_sha256": np.str_(hashlib.sha256(mesh.read_bytes()).hexdigest()),
        "commit": np.str_(_commit(checkout)),
        "taichi": np.str_(".".join(str(v) for v in ti.__version__)),
        "numpy": np.str_(np.__version__),
        "python": np.str_(sys.version.split()[0]),
        "settings": np.str_(json.dumps(SETTINGS)),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkout", type=Path, required=True, help="the public code's files")
    parser.add_argument("--mesh", type=Path, required=True, help="the shot shape (PLY)")
    parser.add_argument("--steps", type=int, required=True)
    parser.add_argument("--record-every", type=int, default=100)
    parser.add_argument("--out", type=Path, required=True, help="the trajectory (.npz)")
    args = parser.parse_args(argv)
    for name in ("LBM.py", "rigid.py"):
        if not (args.checkout / name).is_file():
            parser.error(f"{args.checkout} has no {name}: not a checkout of the public code")
    if args.steps < 1 or args.record_every < 1:
        parser.error("--steps and --record-every must be positive")
    result = fly(args.checkout, args.mesh, args.steps, args.record_every)
    partial = args.out.with_suffix(".partial.npz")
    np.savez(partial, **result)
    partial.replace(args.out)  # whole or not at all: a resumed run skips only finished flights
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
