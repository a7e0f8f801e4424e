"""Procedural samara-like target meshes: the morphologies of the built-in library.

Six open thin shells of different morphology, sized like the natural library's shot seeds
(a few template units across; the natural template is a disk of radius ≈ 0.54 and a shot
single-winged seed is ≈ 7 units long), lying roughly in the plane z = 0 with the nut (or
seed) at the origin, which is where Exp* carries the template's origin:

- ``single_wing``: a maple-like wing with a thick nut at one end, slightly cambered;
- ``paired_wings``: two wings in a shallow V from a central nut (an Acer pair);
- ``three_wings`` / ``five_wings``: pitched blades around a hub (dipterocarp-like);
- ``disk_seed``: a round wing with a central seed bump (an elm samara);
- ``ribbon``: a long twisted ribbon with the seed in its middle (Ailanthus).

Each is a triangulated star-shaped disk (:mod:`shared.shapes.planar`) embedded by a smooth
height field or, for the ribbon, a twist about its long axis; both are embeddings, so the
meshes are free of self-intersections by construction. Everything is deterministic.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from shared.shapes.mesh import TriangleMesh
from shared.shapes.planar import (
    ellipse_radius,
    polar_angles,
    smooth_union,
    star_disk,
)

TARGET_NAMES = ("single_wing", "paired_wings", "three_wings", "five_wings", "disk_seed", "ribbon")
"""The procedural targets, in the order of the built-in library."""

NUT_BUMP_HEIGHT = -0.28
"""Height of the nut's bulge in template units (negative: below the wing, as seed70's)."""

NUT_BUMP_RADIUS = 0.32
"""Radius (1/e) of the nut's bulge in template units."""


def procedural_targets() -> dict[str, TriangleMesh]:
    """All targets by name (see :data:`TARGET_NAMES`); each ≈ 1000–3000 vertices."""
    return {name: _BUILDERS[name]() for name in TARGET_NAMES}


def single_wing() -> TriangleMesh:
    """A maple-like wing ≈ 5.3 units long along +y from a thick nut at the origin."""
    theta = polar_angles()
    length = 5.5
    axis = np.pi / 2 + 0.06
    direction = np.array([np.cos(axis), np.sin(axis)])
    blade = ellipse_radius(theta, tuple(direction * 2.45), axis, 2.9, 0.62)
    nut = ellipse_radius(theta, (0.0, 0.0), np.pi / 2, 0.45, 0.36)
    plane, faces = star_disk(smooth_union([nut, blade]))
    x, y = plane[:, 0], plane[:, 1]
    # reshape each row x ↦ α(y) + β(y) x with β > 0 (a diffeomorphism: no fold): the blade
    # widens in its outer half and its leading edge (+x) straightens, the nut is unchanged
    span = np.clip(y / length, 0.0, 1.0)
    grow = span**2 * (3.0 - 2.0 * span)
    beta = 1.0 + 0.9 * grow * (1.0 - 0.6 * span**4)
    alpha = -0.42 * grow * np.sin(np.pi * span) ** 0.5
    x = alpha + beta * x
    camber = 0.10 * np.sin(np.pi * span) * (1.0 - ((x - alpha) / 1.1) ** 2)
    z = camber + 0.04 * y + _nut_bump(x, y)
    return TriangleMesh(np.column_stack([x, y, z]), faces)


def leading_edge(
    mesh: TriangleMesh, side: float = 1.0, share: float = 0.15, stations: int = 20
) -> np.ndarray:
    """(k,) int64 indices of a wing's leading-edge vertices: for a wing laid along y with
    its chord along x, those within ``share`` of the local chord of its ``side`` (+1: +x,
    the built-in ``single_wing``'s leading edge) at each of ``stations`` span stations."""
    v = np.asarray(mesh.vertices)
    x, y = side * v[:, 0], v[:, 1]
    bounds = np.linspace(y.min(), y.max(), stations + 1)
    station = np.clip(np.searchsorted(bounds, y, side="right") - 1, 0, stations - 1)
    picked = []
    for k in range(stations):
        at = np.flatnonzero(station == k)
        if len(at) < 2:
            continue
        front, back = x[at].max(), x[at].min()
        picked.append(at[x[at] >= front - share * (front - back)])
    return np.concatenate(picked) if picked else np.zeros(0, np.int64)


def paired_wings() -> TriangleMesh:
    """Two wings ≈ 2.6 units long in a shallow V, joined at a nut at the origin."""
    theta = polar_angles()
    hub = ellipse_radius(theta, (0.0, 0.0), 0.0, 0.55, 0.38)
    blades = [_blade(theta, angle, 2.6, 0.62, offset=0.18) for angle in (0.30, np.pi - 0.30)]
    radius = smooth_union([hub, *blades])

    def height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        r = np.hypot(x, y)
        # dihedral: the wings rise away from the nut, twisted a little like maple keys
        return 0.09 * r + 0.05 * np.tanh(x / 0.4) * y * np.tanh(r) + _nut_bump(x, y)

    return _lifted(radius, height)


def three_wings() -> TriangleMesh:
    """Three pitched blades ≈ 2 units long, 120° apart, around a hub at the origin."""
    return _bladed(blades=3, length=2.0, width=0.55, pitch=0.22)


def five_wings() -> TriangleMesh:
    """Five pitched blades ≈ 1.6 units long, 72° apart, around a hub at the origin."""
    return _bladed(blades=5, length=1.6, width=0.42, pitch=0.18)


def disk_seed() -> TriangleMesh:
    """A round, gently dished wing ≈ 3.2 units across with a seed bump at its centre."""
    theta = polar_angles()
    disk = ellipse_radius(theta, (0.12, 0.0), 0.0, 1.6, 1.35)
    # a shallow apical notch, as elm samaras have, makes the outline less than symmetric
    radius = disk * (1.0 - 0.12 * np.exp(-((((theta - np.pi) % (2 * np.pi) - np.pi) / 0.18) ** 2)))

    def height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return 0.05 * (x**2 + y**2) - 0.35 * np.exp(-(x**2 + y**2) / 0.42**2)

    return _lifted(radius, height)


def ribbon() -> TriangleMesh:
    """A ribbon ≈ 6.4 units long, twisted ±40° about its axis, seed in the middle."""
    theta = polar_angles()
    half_length, half_width, exponent = 3.2, 0.42, 4.0
    # a superellipse: a ribbon with rounded ends
    radius = (
        np.abs(np.cos(theta) / half_length) ** exponent
        + np.abs(np.sin(theta) / half_width) ** exponent
    ) ** (-1.0 / exponent)
    plane, faces = star_disk(radius)
    u, v = plane[:, 0], plane[:, 1]
    twist = 0.70 * u / half_length
    bump = NUT_BUMP_HEIGHT * np.exp(-(u**2 / 0.45**2 + v**2 / 0.3**2))
    # twisting each cross-section about the long axis keeps cross-sections apart: embedded
    vertices = np.stack(
        [u, v * np.cos(twist) - bump * np.sin(twist), v * np.sin(twist) + bump * np.cos(twist)],
        axis=1,
    )
    return TriangleMesh(vertices, faces)


def _bladed(blades: int, length: float, width: float, pitch: float) -> TriangleMesh:
    """``blades`` elliptic blades around a round hub, each pitched about its own axis."""
    theta = polar_angles()
    angles = np.pi / 2 + 2 * np.pi * np.arange(blades) / blades
    hub = ellipse_radius(theta, (0.0, 0.0), 0.0, 0.5, 0.5)
    radius = smooth_union([hub, *(_blade(theta, a, length, width, offset=0.0) for a in angles)])

    def height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        r = np.hypot(x, y)
        phi = np.arctan2(y, x)
        # the blade each point belongs to, smoothly: weights of the angular distances
        gaps = (phi[:, None] - angles[None, :] + np.pi) % (2 * np.pi) - np.pi
        weights = np.exp(-((gaps / 0.5) ** 2))
        weights /= weights.sum(axis=1, keepdims=True)
        across = r[:, None] * np.sin(gaps)  # signed distance from each blade's axis
        twist = (weights * across).sum(axis=1) * np.tan(pitch) * np.tanh(r / 0.6)
        return twist + 0.06 * r + _nut_bump(x, y)

    return _lifted(radius, height)


def _blade(
    theta: np.ndarray, angle: float, length: float, width: float, offset: float
) -> np.ndarray:
    """Polar radius of an elliptic blade along ``angle`` whose root covers the origin."""
    direction = np.array([np.cos(angle), np.sin(angle)])
    normal = np.array([-direction[1], direction[0]])
    a = 0.5 * length + 0.3
    centre = direction * (a - 0.35) + normal * offset * width
    return ellipse_radius(theta, (float(centre[0]), float(centre[1])), angle, a, 0.5 * width)


def _nut_bump(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return NUT_BUMP_HEIGHT * np.exp(-(x**2 + y**2) / NUT_BUMP_RADIUS**2)


def _lifted(
    radius: np.ndarray, height: Callable[[np.ndarray, np.ndarray], np.ndarray]
) -> TriangleMesh:
    """The star-shaped region of ``radius`` lifted by ``height(x, y)`` (a graph: embedded)."""
    plane, faces = star_disk(radius)
    z = height(plane[:, 0], plane[:, 1])
    return TriangleMesh(np.column_stack([plane, z]), faces)


_BUILDERS: dict[str, Callable[[], TriangleMesh]] = {
    "single_wing": single_wing,
    "paired_wings": paired_wings,
    "three_wings": three_wings,
    "five_wings": five_wings,
    "disk_seed": disk_seed,
    "ribbon": ribbon,
}
