"""Divergence detection: when a simulation has blown up; the launch-speed and size refusals."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shared.errors import InfeasibleDesign, InvalidInput, SimulationDiverged
from shared.nesting import holding_cells, largest_cells, nest
from shared.schemas import InitialCondition, SimulationSpec
from shared.sim.units import LatticeUnits


@dataclass(frozen=True)
class DivergenceLimits:
    """Thresholds of a sane simulation (lattice units unless stated)."""

    check_every: int = 50
    """Steps between full-lattice health checks: a blow-up is reported within this many
    steps of its onset (the divergence test holds it to 100)."""
    density_low: float = 0.5
    """Below this density the lattice has lost its low-Mach regime (expect |δρ| ~ Ma²)."""
    density_high: float = 1.5
    """Above this density likewise."""
    max_body_speed_si: float = 60.0
    """A seed faster than this (m/s) in any direction is a runaway body; a launch at the
    Mach limit (0.4 · cs · dx/dt ≈ 11.5 m/s at the defaults) is far below."""


DEFAULT_LIMITS = DivergenceLimits()
"""The limits used unless a caller passes its own."""


def check_launch(
    initial: InitialCondition, spec: SimulationSpec, radius_m: float, omega0: np.ndarray
) -> None:
    """Refuse a launch whose speed starts above the Mach limit (:class:`InvalidInput`: α
    alone is at fault), or whose spin takes the seed's tips past it (:class:`InfeasibleDesign`
    ``mach``: the tip speed of a given angular momentum depends on the design's inertia and
    radius, so another design may fly the same launch)."""
    units = LatticeUnits.from_spec(spec)
    speed = float(np.linalg.norm(initial.velocity))
    mach = units.mach(speed)
    if mach > spec.mach_limit:
        limit_speed = spec.mach_limit * units.velocity / np.sqrt(3.0)
        raise InvalidInput(
            f"launch speed {speed:.3g} m/s is Mach {mach:.3f} on this lattice, above the "
            f"Mach limit {spec.mach_limit} (at most {limit_speed:.3g} m/s with dx={spec.dx}, "
            f"dt={spec.dt}); lower the speed or refine dt"
        )
    tip = float(np.linalg.norm(omega0)) * radius_m
    if units.mach(speed + tip) > spec.mach_limit:
        raise InfeasibleDesign(
            "mach",
            f"launch spin gives a tip speed of {tip:.3g} m/s (Mach "
            f"{units.mach(speed + tip):.3f} with the launch speed), above the Mach limit "
            f"{spec.mach_limit}; lower the angular momentum",
        )


FIT_MARGIN_CELLS = 2.0
"""Cells the seed keeps from the lattice's border layer, at any orientation. The border
cells take their pulls from outside the domain as the far-field equilibrium; a cut link
joins two nodes within one cell of the surface, and each of them pulls from its neighbours
one cell further out. Two cells keep every cut cell and every cell it pulls from off the
border layer, so no wall link ever reads the imposed far field directly."""


def fit_half_width(n: int) -> float:
    """Cells from the centre of mass (``grid_center``) to the nearest border node of an n³
    lattice: (n − 2)/2 for odd n (the centre sits half a cell past the middle node),
    (n − 1)/2 for even n."""
    return (n - 2) / 2.0 if n % 2 else (n - 1) / 2.0


def smallest_fitting_grid(radius_cells: float, n: int) -> int:
    """The smallest lattice edge ≥ n on which a seed of this radius (cells) fits."""
    while fit_half_width(n) - FIT_MARGIN_CELLS < radius_cells:
        n += 1
    return n


def check_fit(radius_m: float, spec: SimulationSpec) -> None:
    """Refuse a seed that could reach the lattice's border layer (:class:`InfeasibleDesign`).

    The grid travels with the seed's centre of mass and the seed turns freely during the
    flight, so what must fit is its radius about the centre of mass (every orientation
    sweeps the same ball), not its extent at launch: radius + FIT_MARGIN_CELLS must not
    exceed :func:`fit_half_width`.
    """
    radius = radius_m / spec.dx
    room = fit_half_width(spec.grid) - FIT_MARGIN_CELLS
    if radius > room:
        raise InfeasibleDesign(
            "size",
            f"the seed does not fit the lattice: it reaches {radius:.1f} cells from its centre "
            f"of mass, and a {spec.grid}³ lattice leaves {room:.1f} ({fit_half_width(spec.grid):.1f} "
            f"to its border less a {FIT_MARGIN_CELLS:g}-cell margin); it needs a grid of at "
            f"least {smallest_fitting_grid(radius, spec.grid)} cells, or a smaller seed",
        )
    if spec.levels > 1 and spec.level_cells != "fit":  # fit: fit_level_cells holds the seed
        _check_finest_fit(radius, spec)


def fewest_level_cells(radius_cells: float, levels: int) -> int:
    """The fewest even ``level_cells`` whose finest block holds a seed reaching this far
    (level-0 cells) from its centre of mass on ``levels`` levels: its ball plus
    FIT_MARGIN_CELLS cells of the finest level's parent (:func:`_check_finest_fit`)."""
    parent_cell = 0.5 ** (levels - 2)  # level-0 cells per cell of the finest's parent
    k = 2 * math.ceil(radius_cells / parent_cell + FIT_MARGIN_CELLS - 1e-9)
    while (0.5 * k - FIT_MARGIN_CELLS) * parent_cell < radius_cells:  # rounding at the edge
        k += 2
    return k


def fit_level_cells(radius_m: float, spec: SimulationSpec) -> SimulationSpec:
    """``spec`` with ``level_cells`` fit resolved for a seed (a batch: its largest) that
    reaches ``radius_m`` from its centre of mass: the finest level the fewest even cells
    that hold it (:func:`fewest_level_cells`), each coarser finer level the fewest that hold
    its child's block with the interface's margin (``shared.nesting.holding_cells``); one
    number on two levels, one a finer level on more. Any other spec as it is (fit on one
    level: None). The blocks are centred on the centre of mass on every level and the grid
    travels with it, so the blocks that hold the seed at launch hold it for the whole
    flight. Refuses a seed for which no blocks fit the grid (:class:`InfeasibleDesign`
    ``size``, with the numbers)."""
    if spec.level_cells != "fit":
        return spec
    if spec.levels == 1:
        return spec.model_copy(update={"level_cells": None})
    radius = radius_m / spec.dx
    need = fewest_level_cells(radius, spec.levels)
    cells = holding_cells(need, spec.levels)
    most = largest_cells(spec.grid, 2)[0]
    if cells[0] > most:
        parent_cell = 0.5 ** (spec.levels - 2)
        largest = largest_cells(spec.grid, spec.levels)[-1]  # the finest block any fit takes
        room = (0.5 * largest - FIT_MARGIN_CELLS) * parent_cell
        blocks = "" if spec.levels == 2 else f" (blocks {','.join(map(str, cells))})"
        raise InfeasibleDesign(
            "size",
            f"the seed does not fit the finest of {spec.levels} levels at any level_cells: it "
            f"reaches {radius:.1f} cells from its centre of mass and needs level_cells of at "
            f"least {need}{blocks}, and a {spec.grid}³ grid takes at most {most} for level 1"
            + ("" if spec.levels == 2 else f" and {largest} for the finest")
            + f" (leaving {room:.1f} cells with the margin); it needs fewer levels, a larger "
            "grid, or a smaller seed",
        )
    nest(spec.grid, spec.levels, cells)  # InvalidInput were it not to fit (it does)
    return spec.model_copy(update={"level_cells": cells[0] if spec.levels == 2 else cells})


def _check_finest_fit(radius: float, spec: SimulationSpec) -> None:
    """On nested levels the seed's walls live on the finest level alone (its cut cells, wall
    rule and momentum exchange; ``backends.native.nested``), so its ball about the centre of
    mass plus FIT_MARGIN_CELLS cells of the finest level's parent must lie inside the finest
    level's block. The block is centred on the centre of mass and the grid travels with it,
    so a seed that fits at launch stays inside at every orientation."""
    cells = None if spec.level_cells == "fit" else spec.level_cells  # fit: fitted first
    nesting = nest(spec.grid, spec.levels, cells)
    parent_cell = 0.5 ** (spec.levels - 2)  # level-0 cells per cell of the finest's parent
    half = nesting.finest_half_width()
    room = half - FIT_MARGIN_CELLS * parent_cell
    if radius > room:
        need = fewest_level_cells(radius, spec.levels)
        k = nesting.cells[-1]
        raise InfeasibleDesign(
            "size",
            f"the seed does not fit the finest of {spec.levels} levels: it reaches "
            f"{radius:.1f} cells from its centre of mass, and a finest block of {k} cells of "
            f"level {spec.levels - 2} ({2 * half:g} grid cells wide) leaves {room:.1f} "
            f"({half:g} to its faces less a {FIT_MARGIN_CELLS:g}-cell margin of level "
            f"{spec.levels - 2}); it needs "
            + ("level_cells" if isinstance(spec.level_cells, int) else "a finest block")
            + f" of at least {need}, or a smaller seed",
        )


def check_lattice(
    health: np.ndarray, step: int, mach_limit: float, limits: DivergenceLimits = DEFAULT_LIMITS
) -> SimulationDiverged | None:
    """The divergence one lattice's health row (min ρ, max ρ, max |v|², non-finite count)
    shows, or None."""
    rho_min, rho_max, v2_max, bad = (float(x) for x in health)
    if bad > 0:
        return SimulationDiverged("nan", step, f"{int(bad)} cells are not finite")
    if rho_min < limits.density_low or rho_max > limits.density_high:
        return SimulationDiverged(
            "density",
            step,
            f"density in [{rho_min:.3f}, {rho_max:.3f}] left "
            f"[{limits.density_low}, {limits.density_high}]",
        )
    mach = float(np.sqrt(max(v2_max, 0.0)) * np.sqrt(3.0))
    if mach > mach_limit:
        return SimulationDiverged("mach", step, f"Mach {mach:.3f} above the limit {mach_limit}")
    return None


def check_body(
    velocity: np.ndarray,
    omega: np.ndarray,
    rotation: np.ndarray,
    radius_m: float,
    step: int,
    spec: SimulationSpec,
    limits: DivergenceLimits = DEFAULT_LIMITS,
) -> SimulationDiverged | None:
    """The divergence a body state shows (non-finite, too fast, spinning past Mach), or None."""
    if not (
        np.isfinite(velocity).all() and np.isfinite(omega).all() and np.isfinite(rotation).all()
    ):
        return SimulationDiverged("nan", step, "the seed's state is not finite")
    speed = float(np.linalg.norm(velocity))
    if speed > limits.max_body_speed_si:
        return SimulationDiverged("runaway", step, f"the seed moves at {speed:.3g} m/s")
    units = LatticeUnits.from_spec(spec)
    tip = float(np.linalg.norm(omega)) * radius_m
    if units.mach(tip) > spec.mach_limit:
        return SimulationDiverged(
            "runaway",
            step,
            f"the seed spins at {np.linalg.norm(omega):.3g} rad/s (tip Mach {units.mach(tip):.3f})",
        )
    if units.mach(speed) > spec.mach_limit:
        return SimulationDiverged(
            "mach", step, f"the far field reaches Mach {units.mach(speed):.3f}"
        )
    return None
