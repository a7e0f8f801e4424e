"""Fixtures of the simulator tests: Taichi on the CPU once per process, and the kernel
implementations every lattice-level contract test runs against."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def taichi_cpu() -> str:
    """Initialise Taichi on the CPU (all cores) for the whole session."""
    from shared.sim.runtime import ensure_taichi

    return ensure_taichi("cpu")


@pytest.fixture(params=["native", "taichi"])
def kernels(request: pytest.FixtureRequest) -> str:
    """Each lattice and cut-cell implementation in turn (``native`` C, ``taichi``)."""
    if request.param == "taichi":
        request.getfixturevalue("taichi_cpu")
    else:
        from shared.sim import native

        if not native.available():
            pytest.skip("the native kernels need gcc, and it could not build them here")
    return str(request.param)
