"""Small test meshes (template units, z = 0 plane) and flows for the simulator's
validation."""

from __future__ import annotations

from dataclasses import dataclass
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


def icosphere(radius: float, subdivisions: int = 3) -> TriangleMesh:
    """A closed sphere: the icosahedron's faces split in four ``subdivisions`` times, the
    vertices pushed out to ``radius`` (20 · 4ˢ faces, outward-wound, its centre at the
    origin)."""
    t = (1.0 + np.sqrt(5.0)) / 2.0
    verts = [
        [-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0],
        [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
        [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1],
    ]  # fmt: skip
    faces = [
        [0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11],
        [1, 5, 9], [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8],
        [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9],
        [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1],
    ]  # fmt: skip
    points = [np.asarray(v, np.float64) / np.linalg.norm(v) for v in verts]
    for _ in range(subdivisions):
        middle: dict[tuple[int, int], int] = {}  # each edge's new vertex
        split = []
        for face in faces:
            mids = []
            for a, b in ((face[0], face[1]), (face[1], face[2]), (face[2], face[0])):
                key = (min(a, b), max(a, b))
                if key not in middle:
                    m = points[a] + points[b]
                    points.append(m / np.linalg.norm(m))
                    middle[key] = len(points) - 1
                mids.append(middle[key])
            ab, bc, ca = mids
            split += [[face[0], ab, ca], [face[1], bc, ab], [face[2], ca, bc], [ab, bc, ca]]
        faces = split
    return TriangleMesh(radius * np.asarray(points), np.asarray(faces, np.int64))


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


def held_body_loads(
    mesh: TriangleMesh,
    cells: float,
    n: int,
    stream: Any,
    steps: int,
    tau: float,
    *,
    factor: int = 1,
    wall: str = "regularised",
    **nesting: Any,
) -> np.ndarray:
    """(steps, 6) force and torque on ``mesh`` (``cells`` level-0 cells per template unit,
    centred on the centre of mass's place) held in a uniform ``stream`` (lattice units) on
    the native kernels, in level-0 lattice units per level-0 step. ``nesting``: ``levels``
    and ``level_cells`` of a nested fluid (the walls on its finest level); ``factor``: the
    uniform lattice ``factor`` times finer over the same box instead (n · factor nodes,
    τ − ½ times ``factor``, ``factor`` steps a level-0 step, its loads summed over them and
    turned into level-0 units: momentum per step scales as δx⁴/δt, angular momentum as
    δx⁵/δt)."""
    from shared.nesting import center_of
    from shared.sim.backends import make_cut_cells, make_fluid
    from shared.sim.cutcells import Surface
    from shared.sim.fluid import PARAMS_WIDTH

    fluid = make_fluid(
        n * factor, 1, kernels="native", tau=0.5 + factor * (tau - 0.5), wall=wall, **nesting
    )
    params = np.zeros((1, PARAMS_WIDTH), np.float32)
    params[0, 3:6] = stream
    params[0, 9:12] = center_of(n * factor)
    fluid.set_params(params)
    fluid.fill_uniform()
    scale = fluid.wall_scale * factor
    verts = mesh.vertices * (cells * scale)
    surface = Surface(verts, mesh.faces, np.zeros(len(verts)), np.zeros(mesh.n_faces))
    area = mesh.area() * (cells * scale) ** 2
    cuts = make_cut_cells(fluid.wall_edge, 1, surface, np.array([area]), kernels="native")
    cuts.update(np.eye(3)[None], fluid.wall_params)
    loads = np.zeros((steps, 6))
    for step in range(steps):
        for _ in range(factor):
            fluid.step(cuts)
            loads[step] += fluid.take_wall_load()[0]
    loads[:, :3] /= factor**3
    loads[:, 3:] /= factor**4
    return loads


@dataclass(frozen=True)
class HeldBody:
    """A body held about the centre of mass's place in a stream of ``speed`` along +z, on
    ``grid``³ with a finer level over ``level_cells``³ of its nodes (or on a uniform
    lattice); Cd over the second half of ``steps``."""

    grid: int = 20
    level_cells: int = 14
    speed: float = 0.02
    steps: int = 300

    def body(self) -> tuple[TriangleMesh, float, float]:
        """The mesh (template units), its level-0 cells a unit, and Cd's area (cells²)."""
        raise NotImplementedError

    def drag(self, tau: float, **kw: Any) -> tuple[float, np.ndarray]:
        """Cd and the (6,) mean load (level-0 lattice units) over the second half of the
        run; ``kw`` as for :func:`held_body_loads` (``levels``, ``level_cells`` or
        ``factor``)."""
        mesh, cells, area = self.body()
        stream = (0.0, 0.0, self.speed)
        loads = held_body_loads(mesh, cells, self.grid, stream, self.steps, tau, **kw)
        late = loads[self.steps // 2 :].mean(axis=0)
        return float(late[2] / (0.5 * self.speed**2 * area)), late


@dataclass(frozen=True)
class LevelsPlate(HeldBody):
    """The held plate of the seed's checks on nested levels (docs/studies/refinement.md §3):
    ``2 half`` template units square at ``cells`` level-0 cells a unit (6 × 6 cells)
    broadside to the stream, on 20³ with a finer level over 14³ of its nodes by default
    (the plate's ball of 4.2 cells plus the 2-cell margin inside the block's 7)."""

    half: float = 1.0
    cells: float = 3.0
    offset: float = 0.0
    """Template units along x from the plate's centre to the centre of mass's place: the
    drag then has an arm about it, and the torque about y is −offset · cells × the drag."""

    def body(self) -> tuple[TriangleMesh, float, float]:
        square = flat_plate(self.half, self.half)
        plate = TriangleMesh(square.vertices + np.array([self.offset, 0.0, 0.0]), square.faces)
        return plate, self.cells, (2 * self.half * self.cells) ** 2


@dataclass(frozen=True)
class LevelsSphere(HeldBody):
    """The held sphere of those checks: a closed :func:`icosphere` of ``radius`` level-0
    cells, Cd the drag over ½ u² π r². Its inside is sealed off by its walls (every link
    across a closed shell is cut) and holds the stream's fluid it started with."""

    radius: float = 1.5
    subdivisions: int = 3

    def body(self) -> tuple[TriangleMesh, float, float]:
        return icosphere(1.0, self.subdivisions), self.radius, np.pi * self.radius**2


@dataclass(frozen=True)
class LevelsFlight:
    """The free flight of those checks: the built-in library's ``species`` at
    ``cells_per_unit`` cells a template unit (the single wing's ball is then 4.85 level-0
    cells about its centre of mass) released from rest at ``euler``, ``steps`` level-0
    steps (40 ms), on ``grid``³ with a finer level over ``level_cells``³ nodes."""

    species: str = "single_wing"
    grid: int = 20
    level_cells: int = 14
    cells_per_unit: float = 1.5
    seed_mass: float = 5e-5
    steps: int = 400
    euler: tuple[float, float, float] = (0.3, 0.2, 0.1)

    def specs(self) -> dict[str, Any]:
        """The flight at 2 levels (``nested``), on the uniform lattice of the finer spacing
        (``uniform_fine``: ``SimulationSpec.refined(2)``, one level) and on the uniform
        level-0 lattice (``uniform_coarse``); each records at the same times."""
        from shared.schemas import SimulationSpec

        base = SimulationSpec(
            grid=self.grid,
            steps=self.steps,
            record_every=self.steps // 8,
            cells_per_unit=self.cells_per_unit,
            seed_mass=self.seed_mass,
        )
        return {
            "nested": base.model_copy(update={"levels": 2, "level_cells": self.level_cells}),
            "uniform_fine": base.refined(2),
            "uniform_coarse": base,
        }

    def seed(self) -> tuple[TriangleMesh, np.ndarray]:
        """The mesh and nut (template units) of the species in the built-in library."""
        from shared.shapes.library import load_library
        from shared.shapes.seed import shoot_seed
        from shared.shapes.weights import parse_weights

        seed = shoot_seed(load_library("builtin", []), parse_weights(f"{self.species}=1"))
        return seed.mesh, seed.nut


LEVELS_PLATE = LevelsPlate()
LEVELS_SMALL_PLATE = LevelsPlate(half=2.0 / 3.0, steps=200, offset=0.5)
"""4 × 4 level-0 cells, 1.5 cells off the centre of mass (its ball 4.0 cells): too small
for level 0 to resolve, and its arm checks the torque's units."""
LEVELS_TINY_PLATE = LevelsPlate(half=1.0 / 3.0, grid=22, level_cells=16, steps=200, offset=0.5)
"""2 × 2 level-0 cells, 1.5 cells off the centre of mass (its ball 2.7 cells), for 3
levels: inside the finest block of 16 cells of level 1 (4 level-0 cells to its faces, 3
with the margin)."""
LEVELS_SPHERE = LevelsSphere()
"""A sphere 3 level-0 cells across (its ball 1.5 cells): too small for level 0 to resolve."""
LEVELS_FLIGHT = LevelsFlight()
