"""The seed as a rigid body: mass model (docs/architecture.md §5) and 6-DoF integration, in SI units."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Protocol

import numpy as np

NUT_RADIUS_CELLS = 1.5
"""The nut is a point mass with the inertia of a solid sphere of this radius (cells of the
level the seed's walls are on: the grid, or the finest of nested levels)."""


@dataclass(frozen=True)
class MassModel:
    """Mass properties of a seed, body frame = template axes scaled to metres.

    - ``mass``: kg
    - ``center``: (3,) float64, centre of mass in the body frame, m
    - ``inertia``: (3, 3) float64, inertia tensor about the centre of mass, kg·m²
    - ``vertices``: (V, 3) float64, mesh vertices relative to the centre of mass, m
    - ``nut``: (3,) float64, where the model put the nut, body frame, m
    - ``vein``: (k,) int64, the vertices that carry a leading-edge vein (empty: none)
    """

    mass: float
    center: np.ndarray
    inertia: np.ndarray
    vertices: np.ndarray
    nut: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vein: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))

    @cached_property
    def inertia_inverse(self) -> np.ndarray:
        """(3, 3) I⁻¹, body frame (kept: every step needs it for each seed)."""
        return np.linalg.inv(self.inertia)

    @cached_property
    def radius(self) -> float:
        """Largest distance of a vertex from the centre of mass, m (kept, as above)."""
        return float(np.linalg.norm(self.vertices, axis=1).max())


def euler_matrix(euler: tuple[float, float, float] | np.ndarray) -> np.ndarray:
    """(3, 3) rotation of intrinsic x-y-z Euler angles (rad): R = Rx(a) Ry(b) Rz(c)."""
    a, b, c = (float(x) for x in euler)
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rx @ ry @ rz


def rotation_step(omega: np.ndarray, dt: float) -> np.ndarray:
    """(…, 3, 3) exp of the skew matrices of ω·dt (Rodrigues) for (…, 3) ω."""
    omega = np.asarray(omega, np.float64)
    speed = np.sqrt((omega * omega).sum(-1))
    theta = speed * dt
    k = omega / np.where(speed > 0, speed, 1.0)[..., None]
    zero = np.zeros_like(k[..., 0])
    kx = np.stack(
        [
            np.stack([zero, -k[..., 2], k[..., 1]], -1),
            np.stack([k[..., 2], zero, -k[..., 0]], -1),
            np.stack([-k[..., 1], k[..., 0], zero], -1),
        ],
        -2,
    )
    turn = (
        np.eye(3)
        + np.sin(theta)[..., None, None] * kx
        + (1 - np.cos(theta))[..., None, None] * (kx @ kx)
    )
    return np.where((theta < 1e-12)[..., None, None], np.eye(3), turn)


def orthonormalize(r: np.ndarray) -> np.ndarray:
    """The nearest rotations to nearly orthonormal (…, 3, 3) ``r`` (one Newton step of the
    polar decomposition: enough to hold drift at round-off when applied every step)."""
    return 1.5 * r - 0.5 * r @ np.swapaxes(r, -1, -2) @ r


class Inertia(Protocol):
    """What the integrator needs of a mass model: a :class:`MassModel`, or :class:`Bodies`
    for a batch (``mass`` (B,), ``inertia_inverse`` (B, 3, 3))."""

    @property
    def mass(self) -> Any: ...

    @property
    def inertia_inverse(self) -> np.ndarray: ...


@dataclass(frozen=True)
class Bodies:
    """The mass properties of B seeds stacked, for advancing a batch at once."""

    mass: np.ndarray
    inertia_inverse: np.ndarray

    @classmethod
    def of(cls, models: Sequence[MassModel]) -> Bodies:
        return cls(
            np.array([m.mass for m in models]), np.stack([m.inertia_inverse for m in models])
        )


@dataclass
class BodyState:
    """Rigid-body state in the world frame (SI): z up, the start's centre of mass at 0; one
    body, or B of them stacked along a leading axis.

    - ``position``, ``velocity``: (3,) or (B, 3) centre of mass, m and m/s
    - ``rotation``: (3, 3) or (B, 3, 3) body-to-world
    - ``angular_momentum``: (3,) or (B, 3) about the centre of mass, kg·m²/s
    """

    position: np.ndarray
    velocity: np.ndarray
    rotation: np.ndarray
    angular_momentum: np.ndarray

    def angular_velocity(self, model: Inertia) -> np.ndarray:
        """ω = R I⁻¹ Rᵀ L (world frame, rad/s), (3,) or (B, 3)."""
        body = np.einsum("...ji,...j->...i", self.rotation, self.angular_momentum)
        body = np.einsum("...ij,...j->...i", model.inertia_inverse, body)
        return np.einsum("...ij,...j->...i", self.rotation, body)


def advance(
    state: BodyState,
    model: Inertia,
    force: np.ndarray,
    torque: np.ndarray,
    gravity: float,
    dt: float,
) -> np.ndarray:
    """Advance ``state`` in place by one step under the fluid force and torque (SI, world
    frame, about the centre of mass) and gravity along −z; return the linear acceleration
    (m/s²) that the air feels as the frame's inertial force. One body with a
    :class:`MassModel`, or a stacked batch with :class:`Bodies` ((B, 3) force and torque)."""
    accel = force / np.asarray(model.mass)[..., None] + np.array([0.0, 0.0, -gravity])
    state.velocity = state.velocity + accel * dt
    state.position = state.position + state.velocity * dt
    state.angular_momentum = state.angular_momentum + torque * dt
    omega = state.angular_velocity(model)
    state.rotation = orthonormalize(rotation_step(omega, dt) @ state.rotation)
    return accel
