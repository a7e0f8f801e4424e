"""The D3Q27 velocity set and the moment-encoded storage layout (pure numpy, no Taichi).

A cell stores ten numbers (Li et al. 2023): density ρ, the post-collision velocity v*
(first moment over ρ) and P, the non-equilibrium part of the post-collision second-order
Hermite coefficient, so that a2* = ρ v* v* + P. Streaming rebuilds each of the 27
distributions from a neighbour's ten numbers through third-order Hermite terms:

    f_i = w_i [ρ (1 + 3e + 4.5e² − 1.5v² + 4.5e(e² − v²)) + 4.5 H2(c_i) : P],  e = c_i·v

(the cubic terms are the full third-order equilibrium: the H3 components a D3Q27 lattice
cannot carry, xxx, yyy, zzz, vanish at its velocities).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from shared.schemas import WallRule

VELOCITIES: tuple[tuple[int, int, int], ...] = tuple(
    sorted(
        ((a, b, c) for a, b, c in itertools.product((-1, 0, 1), repeat=3)),
        key=lambda c: (abs(c[0]) + abs(c[1]) + abs(c[2]), c),
    )
)
"""The 27 lattice velocities c_i; index 0 is the rest velocity."""

WEIGHTS: tuple[float, ...] = tuple(
    {0: 8 / 27, 1: 2 / 27, 2: 1 / 54, 3: 1 / 216}[abs(c[0]) + abs(c[1]) + abs(c[2])]
    for c in VELOCITIES
)
"""Quadrature weights w_i of D3Q27."""

OPPOSITE: tuple[int, ...] = tuple(VELOCITIES.index((-c[0], -c[1], -c[2])) for c in VELOCITIES)
"""Index of −c_i."""

LINK_DIRECTIONS: tuple[int, ...] = tuple(
    i for i, c in enumerate(VELOCITIES) if c != (0, 0, 0) and next(a for a in c[::-1] if a) > 0
)
"""The 13 velocities whose last nonzero component is +1: one per lattice line direction."""


def _line(i: int) -> tuple[int, tuple[int, int, int], int, int, int]:
    d = VELOCITIES[i]
    k = max(ax for ax in range(3) if d[ax])
    a, c = (ax for ax in range(3) if ax != k)
    return i, d, k, a, c


N_LINES = 13
"""The lattice line directions of D3Q27."""

LINE_TABLE: tuple[tuple[int, ...], ...] = tuple(
    (i, OPPOSITE[i], k, a, c, d[a], d[c]) for i, d, k, a, c in (_line(j) for j in LINK_DIRECTIONS)
)
"""Per line direction (the cut-cell kernels): velocity index of d, of −d, the axis k
parametrising the line (d_k = +1), the two axes a, c across it, and d_a, d_c."""

SECOND_ORDER = ("xx", "yy", "zz", "xy", "xz", "yz")
"""Order of the six second-order components in storage."""

Storage = Literal["mixed16", "float32"]
"""``mixed16``: ρ and v* in float32, P in float16 (scaled); ``float32``: all float32."""

P_SCALE = 1024.0
"""P is stored times this factor in float16, so typical values stay far from subnormals."""

WALL_RULES: tuple[WallRule, ...] = get_args(WallRule)
"""The wall rules of ``SimulationSpec.wall``; the kernels take a rule by its index here."""


@dataclass(frozen=True)
class StorageLayout:
    """Bytes of lattice state per cell for a storage kind (two copies: read and write)."""

    kind: Storage

    @property
    def bytes_per_cell(self) -> int:
        second = 2 if self.kind == "mixed16" else 4
        return 2 * (4 * 4 + 6 * second)


def equilibrium(rho: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(…, 27) third-order D3Q27 equilibrium of ρ (…) and u (…, 3); used by tests."""
    c = np.asarray(VELOCITIES, dtype=np.float64)
    w = np.asarray(WEIGHTS)
    e = u @ c.T
    v2 = (u * u).sum(-1)[..., None]
    poly = 1 + 3 * e + 4.5 * e**2 - 1.5 * v2 + 4.5 * e * (e**2 - v2)
    return w * rho[..., None] * poly
