"""Nested lattice levels, the fluid alone (docs/studies/refinement.md): where the levels sit,
what is refused, and the coupled air against the physics and the uniform lattices."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from shared.errors import ConfigurationError, InvalidInput, SamaraError
from shared.nesting import center_of, nest
from shared.sim.testing import drive_frame, taylor_green

pytestmark = pytest.mark.usefixtures("native_kernels")

STREAM = np.array([0.05, 0.0, 0.0])
"""A far field of 2.5 m/s at the defaults, along x: it carries the vortex across the
interface."""


def _nested(n: int, tau: float, levels: int = 2, **kw: Any) -> Any:
    from shared.sim.backends import make_fluid

    return make_fluid(n, 1, kernels="native", tau=tau, levels=levels, **kw)


def _start_vortex(fluid: Any, u0: float, stream: np.ndarray) -> None:
    for level in range(fluid.levels):
        c = np.asarray(fluid.nesting.coordinates(level))
        u = taylor_green(c, fluid.n, u0, stream)
        fluid.set_level_state(level, np.ones((1, *u.shape[:-1])), u[None])


def _composite(fluid: Any, quantity: Any) -> float:
    """∫ quantity(ρ, v) over the box, every level's own nodes (level-0 cells)."""
    states = [fluid.level_state(level) for level in range(fluid.levels)]
    return float(fluid.plan.composite([quantity(r, v) for r, v, _ in states])[0])


def _decay_rate(energy: list[float], start: int) -> float:
    t = np.arange(len(energy))
    return float(-np.polyfit(t[start:], np.log(energy[start:]), 1)[0])


# -- geometry and refusals ------------------------------------------------------------------
def test_each_finer_level_is_centred_on_the_centre_of_mass_between_nodes() -> None:
    for grid, levels in ((16, 2), (41, 2), (41, 3), (24, 4)):
        nesting = nest(grid, levels)
        centre = center_of(grid)
        for level in range(1, levels):
            coords = np.asarray(nesting.coordinates(level))
            h = 0.5**level
            # the centre of mass is half a spacing from the nearest node of every level, and
            # it sits where the level's own edge puts it
            assert np.abs(coords - centre).min() == pytest.approx(h / 2)
            edge = nesting.edges[level]
            assert nesting.origin(level) + center_of(edge) * h == pytest.approx(centre)
            # the ghost layer sits outside the parent nodes the level covers
            lo, k = nesting.offsets[level - 1], nesting.cells[level - 1]
            parent = np.asarray(nesting.coordinates(level - 1))
            assert coords[0] < parent[lo] - h < coords[1]  # the face of its first cell
            assert coords[-2] < parent[lo + k - 1] + h < coords[-1]


def test_bad_levels_are_refused_with_the_root_error() -> None:
    for args in ((16, 0), (16, 5), (16, 2, 3), (16, 2, 12), (16, 3, 2)):
        with pytest.raises(InvalidInput) as refused:
            nest(*args)
        assert isinstance(refused.value, SamaraError)
    with pytest.raises(InvalidInput, match="level 1 of 12 cells does not fit the 16³ grid"):
        nest(16, 2, 12)
    with pytest.raises(InvalidInput, match="levels must be from 1 to 4"):
        _nested(16, 0.56, levels=0)


def test_the_spec_refuses_levels_that_do_not_fit_and_counts_their_cost() -> None:
    from pydantic import ValidationError

    from shared.schemas import SimulationSpec

    with pytest.raises(ValidationError, match="at most 34 cells fit"):
        SimulationSpec(levels=2, level_cells=36)
    with pytest.raises(ValidationError, match="levels"):
        SimulationSpec(levels=0)
    one, two = SimulationSpec(), SimulationSpec(levels=2)
    assert one.cost == 41**3 * one.steps
    assert two.cost == (41**3 + 2 * 40**3) * two.steps  # level 1: 2·20 nodes an edge


def test_a_level_relaxing_at_tau_1_is_refused() -> None:
    with pytest.raises(ConfigurationError, match=r"level 1 .* within 0.05 of 1"):
        _nested(16, 0.75)  # τ = 0.75 on level 0 is τ = 1 on level 1


# -- the coupled air ----------------------------------------------------------------------
def test_mass_is_conserved_across_the_interface() -> None:
    """A vortex carried by a stream through a periodic 12³ box with a level of 12³ nodes
    (half the spacing) inside: 2000 level-0 steps, mass to 10⁻⁶ of itself. Without the
    reflux the interface moves 2.4·10⁻⁶ of it (the two levels' fluxes differ at second
    order); the float32 streams alone drift by a few 10⁻⁷ (docs/studies/refinement.md)."""
    fluid = _nested(12, 0.56, periodic=True)
    _start_vortex(fluid, 0.02, STREAM)
    before = _composite(fluid, lambda r, v: r)
    worst = 0.0
    for step in range(1, 2001):
        fluid.step()
        if step % 100 == 0:
            worst = max(worst, abs(_composite(fluid, lambda r, v: r) / before - 1.0))
    assert worst < 1e-6


@pytest.mark.parametrize("levels", [2, 3])
def test_a_uniform_stream_under_the_frame_force_crosses_the_interface_unreflected(
    levels: int,
) -> None:
    """The flight's case without a seed: the frame accelerates (−ρa on every level, halved
    per level in its lattice units), the far field follows, and the air on every level
    must move as one: the hydrodynamic velocity u = v* − g/2 everywhere within 10⁻³ of the
    stream of the far field. A finer level that took its parent's acceleration, or skipped
    the half-step shift of v*, or its ghosts' time interpolation, fails it."""
    fluid = _nested(16, 0.50018, levels=levels, level_cells=8)
    accel = np.array([2.5e-4, -1e-4, 1.5e-4])
    far = drive_frame(fluid, accel, STREAM, 200)
    for level in range(levels):
        rho, v, _ = fluid.level_state(level)
        own = fluid.plan.weights(level) > 0
        u = v[0][own] + 0.5 * accel * 0.5**level  # v* = u + g/2, g = −a of the level
        assert np.abs(u - (far + 0.5 * accel)).max() < 1e-3 * np.linalg.norm(STREAM)
        assert np.abs(rho[0][own] - 1.0).max() < 1e-5


def _decay_over_uniform_fine(tau: float, stream: np.ndarray, steps: int, start: int) -> float:
    """The energy decay rate of the vortex (u₀ = 0.02 on ``stream``) on 16³ with a level of
    16³ cells, fitted over steps ``start``–``steps``, over the rate on the uniform lattice of
    the finer spacing over the whole box (32³, two steps per level-0 step)."""
    from shared.sim.backends import make_fluid

    n = 16
    nested = _nested(n, tau, periodic=True)
    _start_vortex(nested, 0.02, stream)
    fine = make_fluid(2 * n, 1, kernels="native", tau=0.5 + 2 * (tau - 0.5), periodic=True)
    coords = (np.arange(2 * n) + 0.5) / 2 - 0.5  # the finer level's node places
    u = taylor_green(coords, n, 0.02, stream)
    fine.set_macroscopic(np.ones((1, *u.shape[:-1])), u[None])

    def energy(r: np.ndarray, v: np.ndarray) -> np.ndarray:
        return r * ((v - stream) ** 2).sum(-1)

    e_nested, e_fine = [], []
    for _ in range(steps):
        nested.step()
        fine.step()
        fine.step()
        e_nested.append(_composite(nested, energy))
        r, v = fine.macroscopic()
        e_fine.append(float(energy(r, v).astype(np.float64).sum()) / 8)
    return _decay_rate(e_nested, start) / _decay_rate(e_fine, start)


def test_a_vortex_crossing_the_interface_decays_as_on_the_uniform_fine_lattice() -> None:
    """The vortex of the mass test on 16³ (τ = 0.56, ν = 0.02 lattice) carried across the
    interface: its decay rate over steps 20–300 within 5 % of the uniform fine lattice's.
    With the mean of the 2³ children as the restriction the nested lattice decays 2.3 %
    faster; with the cubic filter, 0.1 % (docs/studies/refinement.md)."""
    assert _decay_over_uniform_fine(0.56, STREAM, 300, 20) == pytest.approx(1.0, abs=0.05)


def test_the_vortex_decays_as_on_the_uniform_fine_lattice_at_the_flight_tau() -> None:
    """The same vortex at rest at the flight's τ = 0.50018 (ν = 6·10⁻⁵ lattice), steps
    100–1000: within the 5 % of the resolved check. At τ near ½ the stored stress is almost
    all the part that cancels the streaming's own diffusion, so the ghosts' stress must
    agree with the finer level's velocities to within (τ − ½) of itself: with the parent's
    interpolated stress alone the nested lattice decays the vortex 17 % faster (the strain
    correction of the face ghosts, docs/studies/refinement.md). With the stream crossing
    the interface it is still 36 % faster, the open problem there."""
    ratio = _decay_over_uniform_fine(0.50018, np.zeros(3), 1000, 100)
    assert ratio == pytest.approx(1.0, abs=0.05)


def test_starting_from_the_parent_interpolates_every_finer_node() -> None:
    """set_macroscopic sets level 0 and starts the finer level from it, as its ghosts are
    filled: a smooth field comes out to the interpolation's third order."""
    n = 16
    fluid = _nested(n, 0.56, periodic=True)
    c = np.arange(n, dtype=float)
    u = taylor_green(c, n, 0.02, STREAM)
    fluid.set_macroscopic(np.ones((1, n, n, n)), u[None])
    _, v, _ = fluid.level_state(1)
    exact = taylor_green(np.asarray(fluid.nesting.coordinates(1)), n, 0.02, STREAM)
    k = 2 * np.pi / n
    # quadratic interpolation at a quarter spacing: |s(s² − 1)/6| = 0.039 of the third
    # derivative (u₀k³ here) on each of the two axes the vortex varies along
    assert np.abs(v[0] - exact).max() < 2 * 0.039 * 0.02 * k**3


def test_nested_levels_are_repeatable_on_any_thread_count() -> None:
    runs = []
    for threads in (1, 2):
        fluid = _nested(12, 0.50018, periodic=True, threads=threads)
        _start_vortex(fluid, 0.02, STREAM)
        for _ in range(20):
            fluid.step()
        runs.append([fluid.level_state(level) for level in range(2)])
    for a, b in zip(*runs, strict=True):
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x, y)
