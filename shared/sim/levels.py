"""The scheme of nested lattice levels, whatever the kernels: each level's relaxation time,
the rescaling of the non-equilibrium stress between levels, each level's parameter block,
and each node's share of the composite volume (docs/studies/refinement.md).

Where the levels sit is :mod:`shared.nesting`. A finer level halves the spacing and the
time step (acoustic scaling): lattice velocities are the same on every level, the
lattice viscosity doubles, τ_f − ½ = 2 (τ_c − ½), and a frame acceleration or an angular
velocity per step halves. The stored stress is the post-collision non-equilibrium part,
P = (1 − 1/τ) Π_neq with Π_neq ≈ −2ρ c_s² τ S δt (Chapman–Enskog; S the strain rate in
lattice units of the level, which halves on the finer one), so that

    P_f / P_c = (τ_f − 1) / (2 (τ_c − 1))

(Dupuis & Chopard's rescaling of f_neq by τ_f / (2 τ_c), carried to the post-collision
stress the lattice stores). It is undefined where a level's τ is 1: there the stored
stress is zero whatever the strain, so a nesting is refused when any level's τ comes within
:data:`TAU_GAP` of 1 (the flights' τ is about ½, the finer levels' closer still).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from shared.errors import ConfigurationError
from shared.nesting import Nesting

TAU_GAP = 0.05
"""How close to 1 a level's τ may come when levels are coupled: the stress ratio grows as
1/(τ − 1) and amplifies the parent's rounding with it."""


@dataclass(frozen=True)
class LevelPlan:
    """The levels of one nested lattice and their relaxation times."""

    nesting: Nesting
    taus: tuple[float, ...]
    """τ of each level, coarsest first."""

    @classmethod
    def of(cls, nesting: Nesting, tau: float) -> LevelPlan:
        """The plan of ``nesting`` whose coarsest level relaxes with ``tau``;
        :class:`ConfigurationError` where a coupled level's τ is too near 1."""
        taus = [float(tau)]
        for _ in nesting.cells:
            taus.append(0.5 + 2.0 * (taus[-1] - 0.5))
        if nesting.levels > 1:
            for level, t in enumerate(taus):
                if abs(t - 1.0) < TAU_GAP:
                    raise ConfigurationError(
                        f"level {level} of a {nesting.levels}-level lattice relaxes with "
                        f"τ = {t:.4g}, within {TAU_GAP} of 1, where its stored stress carries "
                        "no strain for the coupling to rescale; change the viscosity, dx or "
                        "dt (τ − ½ doubles on each finer level)"
                    )
        return cls(nesting, tuple(taus))

    @property
    def ratios(self) -> tuple[float, ...]:
        """P of each finer level over P of its parent at the same strain rate."""
        t = self.taus
        return tuple((t[i + 1] - 1.0) / (2.0 * (t[i] - 1.0)) for i in range(len(t) - 1))

    @property
    def strains(self) -> tuple[float, ...]:
        """P over ρS of each finer level at a uniform strain rate S (lattice units of the
        level): 2 c_s² (1 − τ), exact for a uniform shear at any τ. The ghosts' stress takes
        the finer level's own velocities through it (``levels.c``: the strain correction)."""
        return tuple(2.0 / 3.0 * (1.0 - t) for t in self.taus[1:])

    def level_params(self, params: np.ndarray, out: list[np.ndarray]) -> None:
        """Write each level's (B, 12) parameter block into ``out`` from the coarsest one's
        ``params``: the frame acceleration and ω·δt halve from level to level, the far
        field stays, the centre is moved into the level's node coordinates."""
        out[0][...] = params
        for i, lo in enumerate(self.nesting.offsets):
            parent, child = out[i], out[i + 1]
            child[:, 0:3] = 0.5 * parent[:, 0:3]
            child[:, 3:6] = parent[:, 3:6]
            child[:, 6:9] = 0.5 * parent[:, 6:9]
            child[:, 9:12] = 2.0 * (parent[:, 9:12] - lo) + 1.5

    @staticmethod
    def shift(parent: np.ndarray, child: np.ndarray, out: np.ndarray) -> None:
        """The (B, 3) change of the stored velocity v* = u + g/2 from a parent to a child
        (g = −a, the frame's body force per mass, of each level's block) into ``out``."""
        out[...] = 0.5 * (parent[:, 0:3] - child[:, 0:3])

    def weights(self, level: int) -> np.ndarray:
        """(m, m, m) share of the composite volume of each stored node of a level, in
        level-0 cells: 8⁻ˡᵉᵛᵉˡ where the level holds the flow, 0 on its ghost layer and
        under a finer level's block (those nodes only mirror it)."""
        nest = self.nesting
        m = nest.edges[level]
        w = np.full((m, m, m), 0.125**level)
        if level > 0:
            inner = np.zeros((m, m, m), bool)
            inner[1:-1, 1:-1, 1:-1] = True
            w[~inner] = 0.0
        if level + 1 < nest.levels:
            lo, k = nest.offsets[level], nest.cells[level]
            w[lo : lo + k, lo : lo + k, lo : lo + k] = 0.0
        return w

    def composite(self, values: list[np.ndarray]) -> np.ndarray:
        """(B,) integral over the box of a per-node quantity given on every level as
        (B, m, m, m) (float64 sums, in level-0 cells)."""
        return np.asarray(
            sum(
                np.einsum("bxyz,xyz->b", np.asarray(v, np.float64), self.weights(i))
                for i, v in enumerate(values)
            )
        )
