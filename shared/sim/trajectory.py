"""The result of one flight simulation."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from shared.sim.rigid import MassModel


TAIL_FRACTION = 0.3
"""The last share of a flight that steady-state figures (tail spin, tail descent) average
over: past the release transient, the window of the autorotation criterion."""


@dataclass(eq=False)
class Trajectory:
    """A simulated flight, sampled every ``record_every`` steps (and at the last step).

    All arrays share their first axis (n samples), SI units, world frame, z up:

    - ``t``: (n,) float64, s
    - ``position``: (n, 3) float64, centre of mass, m (the start is the origin)
    - ``rotation``: (n, 3, 3) float64, body-to-world rotation matrices
    - ``velocity``: (n, 3) float64, centre-of-mass velocity, m/s
    - ``angular_velocity``: (n, 3) float64, world frame, rad/s
    """

    t: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    diagnostics: dict[str, float] = field(default_factory=dict)
    """Scalars about the run: ``max_mach``, ``wall_seconds``, ``mlups``, ``steps``…"""
    mass_model: MassModel | None = None
    """The masses the seed flew with; None for a trajectory read back from a file."""

    def tail(self, fraction: float = TAIL_FRACTION) -> slice:
        """The samples of the last ``fraction`` of the flight, by sample index (the
        records are evenly spaced in time but for the last); at least the last sample."""
        n = len(self.t)
        return slice(min(n - 1, max(0, int(n * (1 - fraction)))), n)

    @property
    def final_position(self) -> np.ndarray:
        return self.position[-1]

    @property
    def final_angular_velocity(self) -> np.ndarray:
        return self.angular_velocity[-1]

    def save_npz(self, path: str | Path) -> None:
        """Write the arrays (``t``, ``position``, ``rotation``, ``velocity``,
        ``angular_velocity``) and the diagnostics as ``diag_<name>`` scalars."""
        arrays: dict[str, Any] = {
            "t": self.t,
            "position": self.position,
            "rotation": self.rotation,
            "velocity": self.velocity,
            "angular_velocity": self.angular_velocity,
            **{f"diag_{k}": np.float64(v) for k, v in self.diagnostics.items()},
        }
        np.savez(path, **arrays)

    @classmethod
    def load_npz(cls, path: str | Path) -> Trajectory:
        with np.load(path, allow_pickle=False) as z:
            diag = {k[5:]: float(z[k]) for k in z.files if k.startswith("diag_")}
            return cls(
                t=z["t"],
                position=z["position"],
                rotation=z["rotation"],
                velocity=z["velocity"],
                angular_velocity=z["angular_velocity"],
                diagnostics=diag,
            )
