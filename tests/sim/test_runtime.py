"""Taichi starts once per process, on first use, and refuses a silent switch."""

from __future__ import annotations

import subprocess
import sys

import pytest

from shared.errors import ConfigurationError


def test_importing_the_simulator_does_not_import_taichi() -> None:
    code = "import shared.sim, shared.sim.simulator, sys; print('taichi' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_a_second_initialisation_must_agree(taichi_cpu: str) -> None:
    from shared.sim.backends.taichi.runtime import ensure_taichi

    assert taichi_cpu == "cpu"
    assert ensure_taichi("cpu") == "cpu"
    assert ensure_taichi("auto") == "cpu"
    with pytest.raises(ConfigurationError, match="already runs"):
        ensure_taichi("cpu", threads=1)


def test_kernel_choice_follows_the_arch() -> None:
    from shared.sim.backends import resolve_kernels
    from shared.sim.backends.native import library as native

    assert resolve_kernels("taichi", "cpu") == "taichi"
    assert resolve_kernels("auto", "cuda") == "taichi"  # the native kernels are CPU code
    with pytest.raises(ConfigurationError, match="CPU"):
        resolve_kernels("native", "cuda")
    expected = "native" if native.available() else "taichi"
    assert resolve_kernels("auto", "cpu") == expected
