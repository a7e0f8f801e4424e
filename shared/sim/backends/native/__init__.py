"""The native backend: the simulator's kernels in C for CPUs, vectorised along z.

gcc builds them on first use and caches the shared object (:mod:`.library`); the fluid
(:mod:`.fluid`) and the cut cells (:mod:`.cutcells`) hold numpy arrays and pass pointers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from shared.errors import ConfigurationError
from shared.sim.backends.base import SimulatorBackend

if TYPE_CHECKING:
    import numpy as np

    from shared.schemas import Arch
    from shared.sim.cutcells import CutCells, Surface
    from shared.sim.fluid import Fluid


class NativeBackend(SimulatorBackend):
    """The C kernels on the CPU's cores (``threads`` of them; None: all)."""

    name = "native"
    arches = ("cpu",)

    def _missing(self) -> str | None:
        from shared.sim.backends.native.library import LIBRARY

        try:
            LIBRARY.load()  # builds on the first call, remembers a failed build
        except ConfigurationError as exc:
            return str(exc)
        return None

    def _prepare(self, arch: Arch) -> str:
        self._refuse("cpu" if arch == "auto" else arch)
        return "cpu"

    def make_fluid(self, n: int, batch: int = 1, **kw: Any) -> Fluid:
        from shared.sim.backends.native.fluid import NativeFluid

        if kw.get("levels", 1) > 1:
            from shared.sim.backends.native.nested import NestedNativeFluid

            return NestedNativeFluid(n, batch, threads=self.threads, **kw)
        return NativeFluid(n, batch, threads=self.threads, **kw)

    def make_cut_cells(self, n: int, batch: int, surface: Surface, areas: np.ndarray) -> CutCells:
        from shared.sim.backends.native.cutcells import NativeCutCells

        return NativeCutCells(n, batch, surface, areas, threads=self.threads)


BACKEND = NativeBackend
"""The backend this sub-package registers (``shared.sim.backends.IMPLEMENTATIONS``)."""
