"""Fixtures of the simulator tests: Taichi on the CPU once per process, and the kernel
implementations every lattice-level contract test runs against."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

from shared.sim.backends import BACKENDS

if TYPE_CHECKING:
    from shared.shapes.seed import SeedShape


@pytest.fixture(scope="session")
def taichi_cpu() -> str:
    """Initialise Taichi on the CPU (all cores) for the whole session."""
    from shared.sim.backends.taichi.runtime import ensure_taichi

    return ensure_taichi("cpu")


@pytest.fixture(scope="module")
def native_kernels() -> None:
    """Skip where the native kernels cannot run here (gcc could not build them)."""
    reason = BACKENDS["native"]().why_not("cpu")
    if reason is not None:
        pytest.skip(reason)


@pytest.fixture(params=list(BACKENDS))
def kernels(request: pytest.FixtureRequest) -> str:
    """Each registered backend's lattice and cut cells in turn (``native`` C, ``taichi``),
    readied for the CPU; skipped where it cannot run here (``native``: gcc could not build
    the kernels)."""
    backend = BACKENDS[request.param]()
    reason = backend.why_not("cpu")
    if reason is not None:
        pytest.skip(reason)
    backend.prepare("cpu")
    return str(request.param)


@pytest.fixture
def natural_seed(seeds_dir: Path) -> Callable[[str], SeedShape]:
    """A natural seed of ``natural5000`` by key (``"seed70"``), shot by Exp* alone; skipped
    where the library is absent."""
    from shared.schemas import ShapeWeights
    from shared.shapes.library import load_library
    from shared.shapes.seed import shoot_seed

    library = load_library("natural5000", search_dirs=[seeds_dir])
    return lambda key: shoot_seed(library, ShapeWeights(weights={key: 1.0}))
