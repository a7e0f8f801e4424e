"""Cut links: closed shells leak nowhere, open shells block both sides, q is consistent."""

from __future__ import annotations

import numpy as np
import pytest

from shared.sim.cutcells import LinkTable
from shared.sim.lattice import OPPOSITE, VELOCITIES


def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _cuts(
    kernels: str, n: int, verts: np.ndarray, faces: np.ndarray, rot: np.ndarray, center: np.ndarray
):
    from shared.sim.backends import make_cut_cells, make_fluid
    from shared.sim.cutcells import Surface

    fluid = make_fluid(n, 1, kernels=kernels, tau=0.6)
    params = np.zeros((1, 12), np.float32)
    params[0, 9:12] = center
    fluid.set_params(params)
    surface = Surface(verts, faces, np.zeros(len(verts)), np.zeros(len(faces)))
    cuts = make_cut_cells(n, 1, surface, np.array([100.0]), kernels=kernels)
    cuts.update(rot[None], fluid.params)
    return cuts


def _icosphere(radius: float) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    return np.asarray(sphere.vertices), np.asarray(sphere.faces)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_closed_shell_leaks_nowhere(kernels: str, seed: int) -> None:
    """Every link from inside a rotated polyhedron to outside is cut (seams included)."""
    import trimesh

    n = 16
    verts, faces = _icosphere(5.2)
    rot = _rotation(seed)
    center = np.array([7.5, 7.3, 7.6])
    cuts = _cuts(kernels, n, verts, faces, rot, center)
    mask = cuts.blocked_mask()[0]
    world = trimesh.Trimesh(verts @ rot.T + center, faces)
    grid = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    inside = world.contains(grid).reshape(n, n, n)
    crossing = leaks = 0
    for i, c in enumerate(VELOCITIES[1:], start=1):
        src = np.roll(inside, shift=c, axis=(0, 1, 2))  # inside[x − c]
        valid = np.ones_like(inside)
        for axis, ca in enumerate(c):  # drop pulls that wrapped around the domain
            idx = [slice(None)] * 3
            if ca == 1:
                idx[axis] = slice(0, 1)
            elif ca == -1:
                idx[axis] = slice(n - 1, n)
            else:
                continue
            valid[tuple(idx)] = False
        across = valid & (src != inside)
        crossing += int(across.sum())
        leaks += int((across & ((mask >> i) & 1 == 0)).sum())
    assert crossing > 1000
    assert leaks == 0


def test_open_plate_blocks_both_sides_with_consistent_q(kernels: str) -> None:
    from shared.sim.testing import flat_plate

    plate = flat_plate(4.0, 3.0)
    rot = _rotation(5)
    cuts = _cuts(kernels, 16, plate.vertices, plate.faces, rot, np.full(3, 7.5))
    table = cuts.links()
    assert len(table.q) > 100
    assert table.q.min() >= 0.0 and table.q.max() <= 1.0
    # each cut link appears at both of its ends: at x (pull along c_i) and x − c_i (along −c_i)
    q_at = {}
    for cell, i, q in zip(table.cells, table.directions, table.q, strict=True):
        q_at[(tuple(cell[1:]), int(i))] = float(q)
    for (cell, i), q in q_at.items():
        other = tuple(np.asarray(cell) - np.asarray(VELOCITIES[i]))
        if all(0 <= a < 16 for a in other):
            assert (other, OPPOSITE[i]) in q_at
            assert q + q_at[(other, OPPOSITE[i])] == pytest.approx(1.0, abs=1e-4)


def test_cut_links_follow_the_surface_area(kernels: str) -> None:
    """Twice the plate area, about twice the cut links (work ∝ surface)."""
    from shared.sim.testing import flat_plate

    rot = _rotation(3)
    small = _cuts(
        kernels,
        24,
        flat_plate(3.0, 3.0).vertices,
        flat_plate(3.0, 3.0).faces,
        rot,
        np.full(3, 11.5),
    )
    big = _cuts(
        kernels,
        24,
        flat_plate(3.0 * np.sqrt(2), 3.0 * np.sqrt(2)).vertices,
        flat_plate(3.0 * np.sqrt(2), 3.0 * np.sqrt(2)).faces,
        rot,
        np.full(3, 11.5),
    )
    assert big.n_links / small.n_links == pytest.approx(2.0, rel=0.12)


def test_growing_the_capacities_changes_no_link(kernels: str) -> None:
    """Capacities sized for a quarter of the surface overflow on the first update; after
    they grow, this update and the next give the links and cut cells of ones sized right."""
    from shared.sim.backends import make_cut_cells, make_fluid
    from shared.sim.cutcells import Surface

    verts, faces = _icosphere(6.0)
    surface = Surface(verts, faces, np.zeros(len(verts)), np.zeros(len(faces)))
    fluid = make_fluid(24, 1, kernels=kernels, tau=0.6)
    params = np.zeros((1, 12), np.float32)
    params[0, 9:12] = 11.5
    fluid.set_params(params)
    area = 4 * np.pi * 6.0**2
    tight = make_cut_cells(24, 1, surface, np.array([area / 4]), kernels=kernels)
    roomy = make_cut_cells(24, 1, surface, np.array([area]), kernels=kernels)
    for seed in (4, 5):
        rot = _rotation(seed)[None]
        for cuts in (tight, roomy):
            cuts.update(rot, fluid.params)
        assert tight.n_links > 28 * area / 4 and tight.n_slots > 1024  # past both capacities
        a, b = tight.links(), roomy.links()
        if kernels != "native":  # the Taichi kernels record links in no fixed order
            a, b = _in_order(a), _in_order(b)
        assert np.array_equal(a.cells, b.cells) and np.array_equal(a.directions, b.directions)
        assert np.array_equal(a.q, b.q)
        assert np.array_equal(tight.blocked_mask(), roomy.blocked_mask())


def _in_order(table: LinkTable) -> LinkTable:
    """The links sorted by cell, direction and q."""
    c = table.cells
    order = np.lexsort((table.q, table.directions, c[:, 3], c[:, 2], c[:, 1], c[:, 0]))
    return LinkTable(c[order], table.directions[order], table.q[order])
