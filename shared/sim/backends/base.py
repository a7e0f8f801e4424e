"""What one implementation of the simulator's kernels provides: :class:`SimulatorBackend`."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, Any, ClassVar

from shared.errors import ConfigurationError

if TYPE_CHECKING:
    import numpy as np

    from shared.schemas import Arch
    from shared.sim.cutcells import CutCells, Surface
    from shared.sim.fluid import Fluid


_ARCH_WORDS = {"cpu": "the CPU", "cuda": "CUDA"}
"""How a reason names an arch."""


class SimulatorBackend(ABC):
    """One implementation of the lattice and cut-cell kernels, on the arches it names.

    Call order: construct (cheap: nothing is built, loaded or initialised), :meth:`prepare`
    for the arch the flight asks for, then :meth:`make_fluid` and :meth:`make_cut_cells`
    as often as wanted; :meth:`why_not` any time before. Invariants every implementation
    keeps (the contract tests check them on each registered backend):

    - its fluid steps only its own cut cells, and both follow the storage layout and the
      parameter block of :mod:`shared.sim.backends.taichi.stream`, so that states of two
      backends compare value for value and the simulator's host side is the same for all;
    - a flight is deterministic for the same inputs, arch and thread count;
    - importing the backend's package imports no accelerator library (Taichi and the like
      load in :meth:`prepare` or later).

    ``threads``: CPU threads of its kernels (None: all cores); an implementation may take
    further options of its own, as keyword arguments with defaults (``auto`` constructs
    each backend without arguments to ask it :meth:`why_not`).
    """

    name: ClassVar[str]
    """The name ``RunOptions.kernels`` and ``--kernels`` select it by."""

    arches: ClassVar[tuple[str, ...]]
    """The concrete arches (``cpu``, ``cuda``) its kernels run on."""

    def __init__(self, *, threads: int | None = None) -> None:
        self.threads = threads
        self.arch: str | None = None
        """The arch in use once :meth:`prepare` has run, else None."""

    def why_not(self, arch: str) -> str | None:
        """Why the backend cannot run on ``arch`` here, or None where it can (no device is
        probed: ``prepare`` may still find none)."""
        if arch not in self.arches:
            where = " or ".join(_ARCH_WORDS.get(a, a) for a in self.arches)
            return f"the {self.name} kernels run on {where}, not on {arch}"
        return self._missing()

    def _missing(self) -> str | None:
        """What this machine lacks for the kernels (a compiler, a package), or None."""
        return None

    def prepare(self, arch: Arch = "cpu") -> str:
        """Ready the runtime for ``arch`` (build or load the kernels, initialise a device
        runtime) and return the arch in use; raises :class:`ConfigurationError` naming the
        reason where the backend cannot run there. Calling it again is cheap."""
        used = self._prepare(arch)
        self.arch = used
        return used

    @abstractmethod
    def _prepare(self, arch: Arch) -> str:
        """:meth:`prepare` of the implementation; ``auto`` may resolve to any of ``arches``."""

    def _refuse(self, arch: str) -> None:
        """Raise the reason of :meth:`why_not` for ``arch``, if any."""
        reason = self.why_not(arch)
        if reason is not None:
            raise ConfigurationError(reason)

    @abstractmethod
    def make_fluid(self, n: int, batch: int = 1, **kw: Any) -> Fluid:
        """The air of ``batch`` simulations on an ``n``³ lattice, uniform at rest in the far
        field; ``kw`` as for :class:`shared.sim.fluid.Fluid` (tau, storage, periodic,
        smagorinsky; ``levels`` > 1 with ``level_cells``: nested lattice levels, which a
        backend without the coupling's kernels refuses with a :class:`ConfigurationError`,
        :mod:`shared.sim.levels`)."""

    @abstractmethod
    def make_cut_cells(self, n: int, batch: int, surface: Surface, areas: np.ndarray) -> CutCells:
        """The cut cells of ``surface`` on the same lattice; arguments as for
        :class:`shared.sim.cutcells.CutCells`."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(threads={self.threads!r}, arch={self.arch!r})"
