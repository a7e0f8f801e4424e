"""The simulator's one backend seam: a :class:`SimulatorBackend` per kernel implementation.

A backend makes the air (:class:`shared.sim.fluid.Fluid`) and the seed's cut cells
(:class:`shared.sim.cutcells.CutCells`) on its own kernels and readies its runtime; the
simulator's host side (rigid body, units, checks, records) is the same for all. Each
implementation lives in its own sub-package, which defines ``BACKEND``:

- :mod:`.native`: C kernels for CPUs, built with gcc on first use (the fast CPU path);
- :mod:`.taichi`: Taichi kernels on the CPU or a CUDA device (the reference, the GPU path).

:data:`IMPLEMENTATIONS` names the sub-packages, in the order ``auto`` prefers them, and
:data:`BACKENDS` holds their classes by name: adding a backend is its sub-package plus its
name in :data:`IMPLEMENTATIONS`. :func:`select_backend` turns a request (a name, ``auto`` or
a backend object, an :data:`~shared.schemas.Arch`, threads) into a backend ready to run.
Importing this package imports no accelerator library.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

import numpy as np

from shared.errors import ConfigurationError, UnknownKey
from shared.sim.backends.base import SimulatorBackend

if TYPE_CHECKING:
    from shared.schemas import Arch
    from shared.sim.cutcells import CutCells, Surface
    from shared.sim.fluid import Fluid

Kernels = str
"""Which simulator backend: ``auto`` or a name of :data:`BACKENDS` (``native``, ``taichi``)."""

AUTO = "auto"
"""The first backend of :data:`IMPLEMENTATIONS` that can run on the arch asked for."""

IMPLEMENTATIONS: tuple[str, ...] = ("native", "taichi")
"""The sub-packages holding a backend, in order of preference for ``auto``."""

BACKENDS: dict[str, type[SimulatorBackend]] = {}
"""Every registered backend class, by its name (the one registry; ``--kernels``,
``RunOptions.kernels`` and ``Settings.kernels`` are checked against it)."""


def register_backend(cls: type[SimulatorBackend]) -> type[SimulatorBackend]:
    """Add ``cls`` to :data:`BACKENDS` under its name (after those there: last for ``auto``)."""
    if not (isinstance(cls, type) and issubclass(cls, SimulatorBackend)):
        raise TypeError(f"{cls!r} is not a SimulatorBackend class")
    if cls.name == AUTO or cls.name in BACKENDS:
        raise ConfigurationError(f"a backend called {cls.name!r} cannot be registered twice")
    BACKENDS[cls.name] = cls
    return cls


def check_kernels(name: str) -> str:
    """``name`` if it is ``auto`` or a registered backend, else :class:`UnknownKey` naming
    the known ones."""
    if name != AUTO and name not in BACKENDS:
        known = ", ".join((AUTO, *BACKENDS))
        raise UnknownKey(f"unknown kernels {name!r}; known: {known}")
    return name


def resolve_kernels(kernels: Kernels, arch: str) -> str:
    """The backend name a request runs on a concrete ``arch`` (``cpu``, ``cuda``), without
    readying anything: the one named, or for ``auto`` the first registered that can run
    there; :class:`ConfigurationError` with the reason where none can."""
    check_kernels(kernels)
    names = list(BACKENDS) if kernels == AUTO else [kernels]
    reasons = []
    for name in names:
        reason = BACKENDS[name]().why_not(arch)
        if reason is None:
            return name
        reasons.append(reason)
    if kernels != AUTO:
        raise ConfigurationError(reasons[0])
    raise ConfigurationError(f"no simulator backend runs on {arch} here: {'; '.join(reasons)}")


def select_backend(
    kernels: Kernels | SimulatorBackend = AUTO, arch: Arch = "cpu", threads: int | None = None
) -> SimulatorBackend:
    """The backend a flight runs on, prepared for ``arch`` (its ``arch`` says which one is in
    use). ``kernels``: a name, ``auto``, or a backend object, which brings its own options
    (``threads`` is then ignored). ``arch`` ``auto`` is a CUDA device where one answers,
    else the CPU; only the runtimes that will run (and the one that looks for a device) are
    readied."""
    if isinstance(kernels, SimulatorBackend):
        kernels.prepare(arch)
        return kernels
    concrete = _device_arch(threads) if arch == "auto" else arch
    backend = BACKENDS[resolve_kernels(kernels, concrete)](threads=threads)
    backend.prepare(concrete)  # type: ignore[arg-type]
    return backend


def _device_arch(threads: int | None) -> str:
    """What arch ``auto`` means here: the first backend able to run beyond the CPU looks for
    a device (and keeps its runtime, readied on the arch it found); ``cpu`` without one."""
    for cls in BACKENDS.values():
        backend = cls(threads=threads)
        beyond_cpu = [a for a in cls.arches if a != "cpu"]
        if beyond_cpu and backend.why_not(beyond_cpu[0]) is None:
            return backend.prepare("auto")
    return "cpu"


def make_fluid(n: int, batch: int = 1, *, kernels: Kernels, **kw: Any) -> Fluid:
    """A fluid alone (tests, tools) on the CPU: ``kernels`` a backend's name or ``auto``
    (:func:`select_backend`); ``kw`` as for :class:`~shared.sim.fluid.Fluid`, and
    ``threads``."""
    threads = kw.pop("threads", None)
    return select_backend(kernels, "cpu", threads).make_fluid(n, batch, **kw)


def make_cut_cells(
    n: int,
    batch: int,
    surface: Surface,
    areas: np.ndarray,
    *,
    kernels: Kernels,
    threads: int | None = None,
) -> CutCells:
    """Cut cells alone (tests, tools) on the CPU: ``kernels`` a backend's name or ``auto``
    (:func:`select_backend`); arguments as for :class:`~shared.sim.cutcells.CutCells`."""
    return select_backend(kernels, "cpu", threads).make_cut_cells(n, batch, surface, areas)


for _package in IMPLEMENTATIONS:
    register_backend(importlib.import_module(f"{__name__}.{_package}").BACKEND)

__all__ = [
    "AUTO",
    "BACKENDS",
    "IMPLEMENTATIONS",
    "Kernels",
    "SimulatorBackend",
    "check_kernels",
    "make_cut_cells",
    "make_fluid",
    "register_backend",
    "resolve_kernels",
    "select_backend",
]
