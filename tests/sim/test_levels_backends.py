"""Nested lattice levels keep one contract on every backend (docs/studies/refinement.md §4):
the composite lattice conserves mass across its interfaces and a nested run repeats its
bits on each; every level's nodes come out the same on the native and the Taichi kernels
to within rounding, far closer than any of the scheme's choices moves them; and a short
flight of the built-in wing at 2 levels agrees on both to within what their arithmetic
differs by on one level. The cases are those of ``docs/data/refinement/backends.py``,
whose JSON (``backends.json``) holds the numbers quoted here."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from shared.schemas import InitialCondition
from shared.sim.backends import BACKENDS, make_fluid
from shared.sim.simulator import RunOptions, simulate
from shared.sim.testing import LEVELS_FLIGHT, taylor_green

STREAM = np.array([0.05, 0.0, 0.0])
"""The vortex's carrier, along x: 2.5 m/s at the defaults, through the interface."""

MASS_BOUND = 1e-7
"""The composite mass's worst relative change over 200 level-0 steps. Measured: at most
2.2·10⁻⁸ (native) and 1.4·10⁻⁸ (Taichi), the float32 rounding of ρ ≈ 1 over the nodes;
without the reflux 2.4·10⁻⁶ at 2 levels and 8.6·10⁻⁷ at 3 on both, so an interface that
does not conserve fails it by a factor of 8 or more."""

FLIGHT_TAU = 0.50018
"""τ of the flights' air (dx 5 mm, dt 0.1 ms)."""

FIELD_BOUND = 1.5e-5
"""The largest |Δρ| and |Δv*| over every level's nodes between the backends after 20
level-0 steps of the vortex at the flight's τ. The backends round in other orders (float32:
1.2·10⁻⁷ a step in ρ ≈ 1), and at τ near ½ the lattice barely damps what rounding starts.
Measured (backends.json): |Δρ| 3.8·10⁻⁶ and |Δv*| 2.6·10⁻⁶ at 2 levels, 2.3·10⁻⁶ and
1.6·10⁻⁶ at 3; the bound is 4 times the larger. Each of the scheme's choices taken back
on the native kernels (the ghosts' strain correction, the cubic restriction, the mean
stress, the reflux) moves ρ by 5.5·10⁻⁵ or more, or v* by 6.9·10⁻⁵ or more: a coupling
that departs from the scheme in any of them fails the bound by a factor of 3.7 or more."""

FLIGHT = dataclasses.replace(LEVELS_FLIGHT, steps=40)
"""4 ms of the nested flight of §3.4 (20³ and a finer level over 14³ nodes), recorded every
10 level-0 steps."""

SPIN_BOUND = 1e-3
"""|Δω| over |ω| between the backends at the flight's end. They sum in other orders (Taichi
fuses and reorders the float32 arithmetic, and sums the walls' load in fixed point where the
native kernels sum in float64), so they part by rounding, which the flight carries on.
Measured (backends.json): 1.59·10⁻⁴ at 2 levels, 1.51·10⁻⁴ for the same flight on the
uniform lattice of the finer spacing (one level): the coupling adds nothing of its own
size. The bound is 6 times that, and the nested flight's difference from that uniform
lattice, 8.8·10⁻³, 9 times the bound: what this check guards is the seed on the finest
level (its cut cells, parameter block and the load's scaling to level 0), whose errors
are of the scheme's size or more. The coupling's finer choices move this short flight less
than rounding does (the strain correction 4.3·10⁻⁵, the restriction's filter 1.1·10⁻⁴):
the node-by-node check above is theirs."""

POSITION_BOUND = 1e-5
"""|Δx| over the drop at the flight's end. Measured 1.43·10⁻⁶ (6.6·10⁻⁷ on one level; the
float32 storage against mixed16 moves it by 1.36·10⁻⁶); the bound is 7 times that, the
scheme's own difference from the uniform lattice 1.6·10⁻² of the drop."""


def _vortex(kernels: str, levels: int, **kw: Any) -> Any:
    """A vortex carried through a periodic box with ``levels`` levels inside (12³, or 16³
    at 3 levels)."""
    n = 12 if levels == 2 else 16
    fluid = make_fluid(n, 1, kernels=kernels, levels=levels, periodic=True, **kw)
    for level in range(levels):
        u = taylor_green(np.asarray(fluid.nesting.coordinates(level)), n, 0.02, STREAM)
        fluid.set_level_state(level, np.ones((1, *u.shape[:-1])), u[None])
    return fluid


def _mass(fluid: Any) -> float:
    states = [fluid.level_state(level) for level in range(fluid.levels)]
    return float(fluid.plan.composite([r for r, _, _ in states])[0])


@pytest.mark.parametrize("levels", [2, pytest.param(3, marks=pytest.mark.slow)])
def test_nested_levels_conserve_mass_on_every_backend(kernels: str, levels: int) -> None:
    fluid = _vortex(kernels, levels, tau=0.56)
    assert fluid.backend == kernels
    before, worst = _mass(fluid), 0.0
    for step in range(1, 201):
        fluid.step()
        if step % 20 == 0:
            worst = max(worst, abs(_mass(fluid) / before - 1.0))
    assert worst < MASS_BOUND, worst
    # the vortex is still there, carried 10 level-0 cells along the stream through the block,
    # at no less than half the amplitude viscosity leaves it: exp(−2νk²t), ν = (τ − ½)/3
    _, v, _ = fluid.level_state(0)
    k = 2 * np.pi / fluid.n
    assert np.abs(v[0, ..., 1]).max() > 0.5 * 0.02 * np.exp(-2 * 0.02 * k**2 * 200)


def test_a_nested_run_repeats_its_bits_on_every_backend(kernels: str) -> None:
    runs = []
    for _ in range(2):
        fluid = _vortex(kernels, 2, tau=0.56)
        for _ in range(10):
            fluid.step()
        runs.append([fluid.level_state(level) for level in range(2)] + [fluid.health()])
    for a, b in zip(*runs, strict=True):
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)


def _native_or_skip() -> None:
    reason = BACKENDS["native"]().why_not("cpu")
    if reason is not None:
        pytest.skip(reason)


@pytest.mark.parametrize(
    ("levels", "scheme"),
    [(2, {}), (3, {}), (3, {"level_cells": (8, 12)}), (2, {"restrict_stress": False})],
    ids=["2", "3", "3-own-blocks", "2-own-stress"],
)
def test_the_backends_agree_node_by_node_on_nested_levels(
    taichi_cpu: str, levels: int, scheme: dict[str, Any]
) -> None:
    """Also with a block of its own for each finer level (level 1 over 8³ of the 16³ grid,
    level 2 over 12³ of level 1's 18³ nodes: the geometry both backends take from
    ``shared.nesting``), and with the option that leaves the parent's covered nodes the
    stress of their own collision (``restrict_stress`` off): measured (parent_stress.json) |Δρ| 2.7·10⁻⁶ and
    |Δv*| 2.4·10⁻⁶ between the backends, where the option itself moves the native nodes by
    9.1·10⁻⁴ and 1.3·10⁻³."""
    _native_or_skip()
    states = []
    for kernels in ("native", "taichi"):
        fluid = _vortex(kernels, levels, tau=FLIGHT_TAU, **scheme)
        for _ in range(20):
            fluid.step()
        states.append([fluid.level_state(level) for level in range(levels)])
    for (r_n, v_n, _), (r_t, v_t, _) in zip(*states, strict=True):
        assert np.abs(np.float64(r_t) - r_n).max() < FIELD_BOUND
        assert np.abs(np.float64(v_t) - v_n).max() < FIELD_BOUND
    # the vortex and the stream are there on every level, far above the bound
    assert all(np.abs(v[..., 1]).max() > 0.01 for _, v, _ in states[0])


def _fly(kernels: str) -> Any:
    mesh, nut = FLIGHT.seed()
    spec = FLIGHT.specs()["nested"]
    initial = InitialCondition(euler=FLIGHT.euler)
    return simulate(mesh, nut, initial, spec, options=RunOptions(kernels=kernels))


@pytest.mark.slow
def test_the_backends_fly_the_built_in_wing_alike_at_two_levels(taichi_cpu: str) -> None:
    _native_or_skip()
    native, taichi = _fly("native"), _fly("taichi")
    assert np.array_equal(native.t, taichi.t)
    drop = -native.position[-1, 2]
    assert drop > 0
    spin = native.angular_velocity[-1]
    assert np.linalg.norm(spin) > 0.1  # the walls turn it: the finest level's loads at work
    moved = np.linalg.norm(taichi.position[-1] - native.position[-1]) / drop
    turned = np.linalg.norm(taichi.angular_velocity[-1] - spin) / np.linalg.norm(spin)
    assert moved < POSITION_BOUND, moved
    assert turned < SPIN_BOUND, turned
