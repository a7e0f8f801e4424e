"""Lattice units ↔ SI (docs/architecture.md §5): dx = 1, dt = 1, ρ_air = 1 in lattice units."""

from __future__ import annotations

import math
from dataclasses import dataclass

from shared.schemas import SimulationSpec

CS = 1.0 / math.sqrt(3.0)
"""Lattice speed of sound of D3Q27 (lattice units)."""


@dataclass(frozen=True)
class LatticeUnits:
    """Conversion factors of one SimulationSpec; multiply a lattice value to get SI."""

    dx: float
    """m per lattice length."""
    dt: float
    """s per lattice step."""
    rho: float
    """kg/m³ per lattice density (the air is ρ = 1 in lattice units)."""

    @classmethod
    def from_spec(cls, spec: SimulationSpec) -> LatticeUnits:
        return cls(dx=spec.dx, dt=spec.dt, rho=spec.air_density)

    @property
    def velocity(self) -> float:
        """m/s per lattice velocity (1 m/s = 0.02 at the defaults)."""
        return self.dx / self.dt

    @property
    def acceleration(self) -> float:
        return self.dx / self.dt**2

    @property
    def mass(self) -> float:
        """kg per lattice mass (one cell of air at rest)."""
        return self.rho * self.dx**3

    @property
    def force(self) -> float:
        """N per lattice force."""
        return self.mass * self.acceleration

    @property
    def torque(self) -> float:
        """N·m per lattice torque."""
        return self.force * self.dx

    @property
    def angular_momentum(self) -> float:
        """kg·m²/s per lattice angular momentum."""
        return self.mass * self.dx**2 / self.dt

    def viscosity(self, nu_si: float) -> float:
        """Lattice kinematic viscosity of ``nu_si`` (m²/s)."""
        return nu_si * self.dt / self.dx**2

    def tau(self, nu_si: float) -> float:
        """BGK relaxation time τ = 0.5 + ν/cs² (≈ 0.50018 at the defaults)."""
        return 0.5 + 3.0 * self.viscosity(nu_si)

    def mach(self, speed_si: float) -> float:
        """Lattice Mach number of a speed in m/s."""
        return speed_si / self.velocity / CS
