"""Fixtures of the simulator tests: Taichi on the CPU once per process, and the kernel
implementations every lattice-level contract test runs against."""

from __future__ import annotations

import pytest

from shared.sim.backends import BACKENDS


@pytest.fixture(scope="session")
def taichi_cpu() -> str:
    """Initialise Taichi on the CPU (all cores) for the whole session."""
    from shared.sim.backends.taichi.runtime import ensure_taichi

    return ensure_taichi("cpu")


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
