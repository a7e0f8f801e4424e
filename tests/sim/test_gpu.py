"""The cuda path: Taichi's kernels on a GPU fly a seed as the native CPU kernels do.

Marked ``gpu`` (not in the default suite); ``make bench-gpu`` runs it on a machine with an
NVIDIA device, in a process of its own so that Taichi starts on cuda.
"""

from __future__ import annotations

import numpy as np
import pytest

from shared.errors import ConfigurationError
from shared.schemas import InitialCondition, SimulationSpec
from shared.sim import simulate
from shared.sim.simulator import RunOptions
from shared.sim.testing import single_wing


@pytest.mark.gpu
def test_cuda_kernels_fly_like_the_native_ones() -> None:
    from shared.sim.backends.native import library as native
    from shared.sim.backends.taichi.runtime import ensure_taichi

    try:
        ensure_taichi("cuda")
    except ConfigurationError as exc:
        pytest.skip(f"no CUDA device here: {exc}")
    if not native.available():
        pytest.skip("the native kernels need gcc")
    spec = SimulationSpec(grid=20, steps=60, record_every=10, arch="cuda")
    alpha = InitialCondition(euler=(0.3, 0.2, 0.1), velocity=(0.3, 0.0, -0.5))
    wing = single_wing(2.5)
    gpu = simulate(wing, np.zeros(3), alpha, spec, options=RunOptions(kernels="taichi"))
    cpu_spec = spec.model_copy(update={"arch": "cpu"})
    cpu = simulate(wing, np.zeros(3), alpha, cpu_spec, options=RunOptions(kernels="native"))
    scale = np.abs(cpu.velocity).max()
    np.testing.assert_allclose(gpu.velocity, cpu.velocity, rtol=0, atol=1e-5 * scale)
    spin = np.abs(cpu.angular_velocity).max()
    np.testing.assert_allclose(gpu.angular_velocity, cpu.angular_velocity, rtol=0, atol=1e-4 * spin)
