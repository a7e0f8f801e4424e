"""The Taichi backend: the simulator's kernels in Taichi, on the CPU or a CUDA device.

The reference implementation of the scheme and the GPU path. Its modules import Taichi at
their top (:mod:`.stream`, :mod:`.cut`, :mod:`.levels`) or inside their functions
(:mod:`.fluid`, :mod:`.nested`, :mod:`.cutcells`); :mod:`.runtime` initialises Taichi once per process, in
:meth:`TaichiBackend.prepare`, never at import.
"""

from __future__ import annotations

import importlib.util
from typing import TYPE_CHECKING, Any

from shared.sim.backends.base import SimulatorBackend

if TYPE_CHECKING:
    import numpy as np

    from shared.schemas import Arch
    from shared.sim.cutcells import CutCells, Surface
    from shared.sim.fluid import Fluid


class TaichiBackend(SimulatorBackend):
    """Taichi's kernels on ``cpu`` (``threads`` worker threads; None: all cores) or ``cuda``.

    Taichi starts once per process: a second :meth:`prepare` on another arch or thread
    count raises :class:`ConfigurationError` (see :func:`.runtime.ensure_taichi`).
    """

    name = "taichi"
    arches = ("cpu", "cuda")

    def _missing(self) -> str | None:
        if importlib.util.find_spec("taichi") is None:
            return "the taichi kernels need the taichi package, and it is not installed"
        return None

    def _prepare(self, arch: Arch) -> str:
        from shared.sim.backends.taichi.runtime import ensure_taichi

        if arch != "auto":
            self._refuse(arch)
        return ensure_taichi(arch, self.threads)

    def make_fluid(self, n: int, batch: int = 1, **kw: Any) -> Fluid:
        from shared.sim.backends.taichi.fluid import TaichiFluid

        if kw.get("levels", 1) > 1:
            from shared.sim.backends.taichi.nested import NestedTaichiFluid

            return NestedTaichiFluid(n, batch, **kw)
        return TaichiFluid(n, batch, **kw)

    def make_cut_cells(self, n: int, batch: int, surface: Surface, areas: np.ndarray) -> CutCells:
        from shared.sim.backends.taichi.cutcells import TaichiCutCells

        return TaichiCutCells(n, batch, surface, areas, threads=self.threads)


BACKEND = TaichiBackend
"""The backend this sub-package registers (``shared.sim.backends.IMPLEMENTATIONS``)."""
