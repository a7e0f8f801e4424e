"""Small test meshes (template units, z = 0 plane) and flows for the simulator's
validation."""

from __future__ import annotations

from typing import Any

import numpy as np

from shared.shapes.mesh import TriangleMesh


def flat_disk(radius: float, rings: int = 8, sectors: int = 40) -> TriangleMesh:
    """A flat disk in the z = 0 plane, centred at the origin, mirror-symmetric in x and y."""
    verts = [[0.0, 0.0, 0.0]]
    angles = np.arange(sectors) * 2 * np.pi / sectors
    for r in np.linspace(0, radius, rings + 1)[1:]:
        verts += [[r * np.cos(a), r * np.sin(a), 0.0] for a in angles]
    faces = []
    for k in range(sectors):  # the central fan
        faces.append([0, 1 + k, 1 + (k + 1) % sectors])
    for ring in range(rings - 1):
        inner, outer = 1 + ring * sectors, 1 + (ring + 1) * sectors
        for k in range(sectors):
            a, b = inner + k, inner + (k + 1) % sectors
            c, d = outer + k, outer + (k + 1) % sectors
            faces += [[a, c, d], [a, d, b]]
    return TriangleMesh(np.asarray(verts), np.asarray(faces, np.int64))


def flat_plate(half_x: float, half_y: float, cells: int = 8) -> TriangleMesh:
    """A flat rectangle in the z = 0 plane, [−half_x, half_x] × [−half_y, half_y]."""
    xs = np.linspace(-half_x, half_x, cells + 1)
    ys = np.linspace(-half_y, half_y, cells + 1)
    verts = np.array([[x, y, 0.0] for x in xs for y in ys])
    faces = []
    for i in range(cells):
        for j in range(cells):
            a = i * (cells + 1) + j
            b, c, d = a + 1, a + cells + 1, a + cells + 2
            faces += [[a, c, d], [a, d, b]]
    return TriangleMesh(verts, np.asarray(faces, np.int64))


def twisted_plate(half_x: float, half_y: float, twist: float, cells: int = 10) -> TriangleMesh:
    """:func:`flat_plate` warped to z = −twist·x·y: a two-bladed pinwheel (blades along y).

    In air flowing up past it (a fall), the pressure on the lower face pushes along the
    normal (twist·y, twist·x, 1), a torque about z of twist·∫(x² − y²) dA: for a plate
    longer in y than in x it turns clockwise seen from above (ω_z < 0) for twist > 0.
    """
    plate = flat_plate(half_x, half_y, cells)
    verts = np.asarray(plate.vertices, np.float64).copy()
    verts[:, 2] = -twist * verts[:, 0] * verts[:, 1]
    return TriangleMesh(verts, np.asarray(plate.faces))


def single_wing(
    length: float = 3.0, chord: float = 1.0, twist: float = 0.15, cells: int = 10
) -> TriangleMesh:
    """A simple samara: a cambered, twisted blade along +y from the origin (the nut end),
    its chord along x, leading edge (x < 0) thicker in the sense of lying lower."""
    ys = np.linspace(0.0, length, cells + 1)
    xs = np.linspace(-0.5 * chord, 0.5 * chord, 5)
    verts = []
    for y in ys:
        width = 0.4 + 0.6 * np.sin(np.pi * min(1.0, 0.15 + y / length))
        for x in xs:
            xx = x * width
            z = -twist * xx + 0.1 * (1 - (2 * x / chord) ** 2)
            verts.append([xx, y, z])
    faces = []
    nx = len(xs)
    for i in range(cells):
        for j in range(nx - 1):
            a = i * nx + j
            b, c, d = a + 1, a + nx, a + nx + 1
            faces += [[a, c, d], [a, d, b]]
    return TriangleMesh(np.asarray(verts), np.asarray(faces, np.int64))


def taylor_green(coords: np.ndarray, period: int, u0: float, stream: Any = (0, 0, 0)) -> np.ndarray:
    """(m, m, m, 3) velocity of a Taylor–Green vortex of the box's period (level-0 cells)
    at the nodes ``coords`` (m,) of each axis, on a uniform ``stream``."""
    k = 2 * np.pi / period
    x, y, _ = np.meshgrid(coords, coords, coords, indexing="ij")
    u = np.zeros((*x.shape, 3))
    u[..., 0] = u0 * np.cos(k * x) * np.sin(k * y)
    u[..., 1] = -u0 * np.sin(k * x) * np.cos(k * y)
    return u + np.asarray(stream, float)


def drive_frame(fluid: Any, accel: np.ndarray, far: np.ndarray, steps: int) -> np.ndarray:
    """Step ``fluid`` (uniform at ``far`` first) ``steps`` times in a frame accelerating at
    ``accel`` (lattice units) with the far field following, as a flight's grid does; the far
    field at the end."""
    from shared.nesting import center_of
    from shared.sim.fluid import PARAMS_WIDTH

    params = np.zeros((fluid.batch, PARAMS_WIDTH), np.float32)
    params[:, 9:12] = center_of(fluid.n)
    far = np.asarray(far, float).copy()
    params[:, 0:3], params[:, 3:6] = accel, far
    fluid.set_params(params)
    fluid.fill_uniform()
    for _ in range(steps):
        params[:, 0:3], params[:, 3:6] = accel, far
        fluid.set_params(params)
        fluid.step()
        far = far - accel
    return far
