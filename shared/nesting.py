"""Where the finer levels of a nested lattice sit: the arithmetic the contracts validate
and the simulator's levels are built on (docs/studies/refinement.md).

Level 0 is the grid: n³ nodes at integer coordinates 0 … n − 1, one cell each. Level
ℓ + 1 halves the spacing (and the time step) of level ℓ over a cube of K × K × K of its
nodes, [lo, lo + K) on each axis, centred on the centre of mass's place in the grid
(:func:`center_of`). The refinement is cell-centred: each covered node's cell splits into
2³ child cells, whose nodes sit at ± 1/4 of a parent spacing from it, so that no finer node
lies on a coarser one and the centre of mass lies between nodes on every level, as it does
on one (``shared.sim.simulator.grid_center``). A finer level stores its 2K nodes an edge
plus one ghost layer around them: 2K + 2 nodes, node j at parent coordinate
lo − 3/4 + j/2 (the ghosts at j = 0 and 2K + 1).

K is even: the covered block is centred on a point half a cell from a node. Each finer
level covers its own K of the level above it (one K for every level, or one a level: a
coarser finer level need only hold its child's block and the margin). The interface's
stencils reach two nodes past the covered block, and those nodes must be neither the
grid's border layer (where the far field comes in) nor a finer level's ghost layer:
hence :data:`LEVEL_MARGIN` nodes between the block and the parent's outer layer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from shared.errors import InvalidInput

MAX_LEVELS = 4
"""The most levels a lattice may have (level 4 has an eighth of the grid's spacing)."""

LEVEL_MARGIN = 3
"""Nodes of its parent between a finer level's covered block and the parent's outer node
(its border layer, or its ghost layer): a ghost's quadratic stencil reaches two past the
block, and one more keeps it off that layer."""


def center_of(n: int) -> float:
    """Where the centre of mass sits on an n-node axis: the middle for an even n, half a
    cell past the middle node for an odd n (always between two nodes)."""
    return n / 2.0 - 0.5 if n % 2 == 0 else (n - 1) / 2.0 + 0.5


@dataclass(frozen=True)
class Nesting:
    """The levels of one lattice: the grid's edge and each finer level's covered block."""

    grid: int
    """Nodes along an edge of level 0."""
    cells: tuple[int, ...]
    """K of each finer level: nodes of its parent it covers along an edge (even)."""

    @property
    def levels(self) -> int:
        return len(self.cells) + 1

    @property
    def edges(self) -> tuple[int, ...]:
        """Stored nodes along an edge of each level (a finer level's ghost layer included)."""
        return (self.grid, *(2 * k + 2 for k in self.cells))

    @property
    def offsets(self) -> tuple[int, ...]:
        """lo of each finer level: the first node of its parent it covers."""
        edges = self.edges
        return tuple(_first_covered(edges[i], k) for i, k in enumerate(self.cells))

    def interior(self, level: int) -> int:
        """Nodes along an edge of a level that it updates itself (its ghosts excluded)."""
        return self.grid if level == 0 else 2 * self.cells[level - 1]

    def origin(self, level: int) -> float:
        """Level-0 coordinate of node 0 of a level (its spacing is 2⁻ˡᵉᵛᵉˡ)."""
        x = 0.0
        for i in range(level):
            x += (self.offsets[i] - 0.75) * 0.5**i
        return x

    def coordinates(self, level: int) -> list[float]:
        """Level-0 coordinate of each node along an edge of a level."""
        h = 0.5**level
        return [self.origin(level) + j * h for j in range(self.edges[level])]

    @property
    def finest_scale(self) -> int:
        """Nodes of the finest level per level-0 cell along an axis: 2ᴸ⁻¹."""
        return 2 ** (self.levels - 1)

    def finest_half_width(self) -> float:
        """Level-0 cells from the centre of mass to the faces of the finest level's block
        (the grid's border layer for one level: ``shared.sim.checks.fit_half_width``). The
        block is centred on the centre of mass on every level, so this is half its width:
        K cells of the finest level's parent, 2⁻⁽ᴸ⁻²⁾ level-0 cells each."""
        if self.levels == 1:
            raise ValueError("a one-level lattice has no finer block")
        return 0.5 * self.cells[-1] * 0.5 ** (self.levels - 2)

    def to_grid(self, level: int, index: np.ndarray) -> np.ndarray:
        """The level-0 node whose cell holds each node ``index`` (any shape, int) of a level
        along an axis; a ghost maps to the parent node beyond the block's face."""
        return self.to_level(level, index, 0)

    def to_level(self, level: int, index: np.ndarray, target: int) -> np.ndarray:
        """The node of the coarser level ``target`` whose cell holds each node ``index``
        (any shape, int) of ``level`` along an axis, as :meth:`to_grid` for level 0."""
        if not 0 <= target <= level < self.levels:
            raise ValueError(f"no map from level {level} to level {target} of {self.levels}")
        out = np.asarray(index, np.int64)
        for parent in range(level - 1, target - 1, -1):
            out = self.offsets[parent] + np.floor_divide(out - 1, 2)
        return out

    @property
    def updates_per_step(self) -> int:
        """Cell updates in one step of level 0: each level's own nodes, 2ˡᵉᵛᵉˡ times."""
        return sum(self.interior(i) ** 3 * 2**i for i in range(self.levels))

    @property
    def finest_uniform_updates(self) -> int:
        """Cell updates of the same step on a uniform lattice of the finest spacing over the
        grid's box: (n · 2ᴸ⁻¹)³ nodes, 2ᴸ⁻¹ steps."""
        f = 2 ** (self.levels - 1)
        return (self.grid * f) ** 3 * f


def _first_covered(n: int, k: int) -> int:
    """lo of a block of k nodes centred on center_of(n)."""
    return round(center_of(n) - (k - 1) / 2.0)


LevelCells = int | Sequence[int] | None
"""``level_cells`` as the nesting takes it: one K for every finer level, one K a finer level
(level ℓ + 1's block in level-ℓ nodes, coarsest first), or None (the default K)."""


def nest(grid: int, levels: int = 1, level_cells: LevelCells = None) -> Nesting:
    """The nesting of ``levels`` levels on a grid of ``grid`` nodes an edge, each finer one
    covering ``level_cells`` nodes of its parent: one number for every finer level, one a
    finer level (coarsest first), or None (the largest even number up to half the grid's
    edge, on every level). Raises :class:`InvalidInput` naming what does not fit."""
    if not 1 <= levels <= MAX_LEVELS:
        raise InvalidInput(f"levels must be from 1 to {MAX_LEVELS}, got {levels}")
    if levels == 1:
        if level_cells is not None and not isinstance(level_cells, int) and len(level_cells):
            raise InvalidInput(
                f"level_cells lists {len(level_cells)} blocks and a one-level lattice has no "
                "finer level"
            )
        return Nesting(grid, ())
    if level_cells is None or isinstance(level_cells, int):
        k = 2 * (grid // 4) if level_cells is None else level_cells
        cells: tuple[int, ...] = (k,) * (levels - 1)
    else:
        cells = tuple(int(k) for k in level_cells)
        if len(cells) != levels - 1:
            raise InvalidInput(
                f"level_cells lists {len(cells)} blocks ({_listed(cells)}) and {levels} "
                f"levels have {levels - 1} finer levels: one block each"
            )
    for k in cells:
        if k < 2 or k % 2:
            raise InvalidInput(
                f"level_cells must be even numbers of at least 2 (a finer level's block is "
                f"centred half a cell from a node), got {k}"
                + ("" if len(set(cells)) == 1 else f" in {_listed(cells)}")
            )
    nesting = Nesting(grid, cells)
    for level, (n, lo, k) in enumerate(zip(nesting.edges, nesting.offsets, cells, strict=False)):
        room = min(lo, n - lo - k)
        if room < LEVEL_MARGIN:
            most = most_level_cells(n)
            where = f"the {grid}³ grid" if level == 0 else f"level {level} ({n} nodes an edge)"
            raise InvalidInput(
                f"level {level + 1} of {k} cells does not fit {where}: its block leaves "
                f"{room} nodes to the outer layer and the interface needs {LEVEL_MARGIN}; "
                f"at most {most} cells fit there" + (", and 2 is the least" if most < 2 else "")
            )
    return nesting


def _listed(cells: Sequence[int]) -> str:
    return ",".join(str(k) for k in cells)


def fewest_parent_cells(child: int) -> int:
    """The fewest even K of a level whose 2K + 2 nodes an edge hold a child block of
    ``child`` nodes with LEVEL_MARGIN nodes to its outer layer on each side."""
    k = 2
    while most_level_cells(2 * k + 2) < child:
        k += 2
    return k


def holding_cells(finest: int, levels: int) -> tuple[int, ...]:
    """The smallest blocks of ``levels`` levels whose finest covers ``finest`` nodes of its
    parent: each coarser finer level the fewest cells that hold its child's block with the
    interface's margin (:func:`fewest_parent_cells`), coarsest first."""
    cells = [finest]
    for _ in range(levels - 2):
        cells.insert(0, fewest_parent_cells(cells[0]))
    return tuple(cells)


def largest_cells(grid: int, levels: int) -> tuple[int, ...]:
    """The largest blocks of ``levels`` levels on a grid: each finer level the most its
    parent takes (:func:`most_level_cells`), coarsest first."""
    cells: list[int] = []
    n = grid
    for _ in range(levels - 1):
        cells.append(most_level_cells(n))
        n = 2 * cells[-1] + 2
    return tuple(cells)


def spec_updates(grid: int, levels: int, level_cells: LevelCells | str) -> int:
    """Cell updates a level-0 step of a spec's lattice performs (``fit``: the largest
    blocks it may take, an upper bound known before the seed is)."""
    cells = largest_cells(grid, levels) if level_cells == "fit" else level_cells
    assert not isinstance(cells, str)  # only "fit" is a string
    return nest(grid, levels, cells).updates_per_step


def refined_cells(level_cells: LevelCells | str, factor: float) -> LevelCells | str:
    """``level_cells`` on a lattice ``factor`` times finer: each block's count times the
    factor (``fit`` and None stay: the seed's cells grow with the lattice); InvalidInput
    where a count is not whole."""
    if level_cells is None or isinstance(level_cells, str):
        return level_cells
    counts = [level_cells] if isinstance(level_cells, int) else list(level_cells)
    finer = []
    for i, k in enumerate(counts):
        value = k * factor
        if abs(value - round(value)) > 1e-9:
            name = "level_cells" if isinstance(level_cells, int) else f"level_cells[{i}]"
            raise InvalidInput(
                f"refinement factor {factor} gives {value:g} for {name} ({k} × {factor}); "
                "it must give a whole number"
            )
        finer.append(round(value))
    return finer[0] if isinstance(level_cells, int) else tuple(finer)


def reported_cells(cells: Sequence[int]) -> int | list[int] | None:
    """The finer levels' blocks as the outputs report them: None on one level, one number
    where every finer level covers the same (one finer level among them), else a list, one
    a finer level, coarsest first."""
    if not cells:
        return None
    return int(cells[0]) if len(set(cells)) == 1 else [int(k) for k in cells]


def flown_cells(diagnostics: Mapping[str, float]) -> int | list[int] | None:
    """The finer levels' blocks a flight's diagnostics name (``level_cells_1`` … one a
    finer level; ``level_cells`` alone, the finest, where those are absent), as
    :func:`reported_cells`."""
    finest = diagnostics.get("level_cells")
    if finest is None:
        return None
    cells: list[int] = []
    while f"level_cells_{len(cells) + 1}" in diagnostics:
        cells.append(int(diagnostics[f"level_cells_{len(cells) + 1}"]))
    return reported_cells(cells or [int(finest)])


def cells_diagnostics(cells: Sequence[int]) -> dict[str, float]:
    """The diagnostics of a nested flight's blocks: ``level_cells`` the finest (the block
    the seed flew in) and ``level_cells_<ℓ>`` level ℓ's, in nodes of level ℓ − 1."""
    if not cells:
        return {}
    return {"level_cells": float(cells[-1])} | {
        f"level_cells_{i + 1}": float(k) for i, k in enumerate(cells)
    }


def most_level_cells(n: int) -> int:
    """The largest even K whose centred block keeps LEVEL_MARGIN nodes on an n-node axis
    (0 where none does): the largest ``level_cells`` a grid of n nodes an edge takes at
    any number of levels (a finer level of 2K + 2 nodes an edge holds its own block of K
    for every K ≥ 4)."""
    k = n
    while k >= 2:
        lo = _first_covered(n, k)
        if k % 2 == 0 and min(lo, n - lo - k) >= LEVEL_MARGIN:
            return k
        k -= 1
    return 0
