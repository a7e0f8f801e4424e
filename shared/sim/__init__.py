"""The fluid–solid simulator: moment-encoded D3Q27 LBM, cut cells, 6-DoF rigid body.

Public API: :func:`simulate`, :func:`simulate_batch` (``shared.sim.simulator``),
:class:`Trajectory`, and :func:`ensure_taichi` (``shared.sim.backends.taichi.runtime``); the
kernels are chosen through :mod:`shared.sim.backends`. Importing this package never imports
Taichi; the kernels load on the first simulation.
"""

from shared.sim.backends.taichi.runtime import ensure_taichi
from shared.sim.simulator import FlightItem, RunOptions, simulate, simulate_batch
from shared.sim.trajectory import Trajectory

__all__ = ["FlightItem", "RunOptions", "Trajectory", "ensure_taichi", "simulate", "simulate_batch"]
