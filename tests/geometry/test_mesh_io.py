"""load_mesh refuses bad files with a clear error; save_mesh/load_mesh round trips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shared.errors import InvalidInput, InvalidMesh
from shared.shapes.mesh import TriangleMesh
from shared.shapes.mesh_io import load_mesh, save_mesh

PLY_HEADER = """ply
format ascii 1.0
element vertex {nv}
property float x
property float y
property float z
element face {nf}
property list uchar int vertex_indices
end_header
"""


def _random_mesh() -> TriangleMesh:
    rng = np.random.default_rng(3)
    vertices = rng.normal(size=(30, 3))
    faces = np.array([rng.choice(30, 3, replace=False) for _ in range(40)])
    return TriangleMesh(vertices, faces)


@pytest.mark.parametrize("suffix", [".ply", ".obj", ".stl", ".glb"])
def test_round_trip_keeps_every_triangle(tmp_path: Path, suffix: str) -> None:
    mesh = _random_mesh()
    back = load_mesh(save_mesh(mesh, tmp_path / f"m{suffix}"))
    assert back.n_faces == mesh.n_faces
    # PLY, STL and GLB store float32; OBJ is written with 10 digits
    np.testing.assert_allclose(back.vertices[back.faces], mesh.vertices[mesh.faces], atol=2e-7 * 4)
    if suffix != ".stl":  # STL has no shared vertices: it is welded on load
        np.testing.assert_array_equal(back.faces, mesh.faces)


def test_stl_welds_the_corners_it_stores_separately(tmp_path: Path, make_grid) -> None:
    mesh = make_grid(3, 2)
    back = load_mesh(save_mesh(mesh, tmp_path / "g.stl"))
    assert back.n_vertices == mesh.n_vertices


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("name", "text", "problem"),
    [
        ("quad.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "4 vertices"),
        (
            "mixed.ply",
            PLY_HEADER.format(nv=5, nf=2)
            + "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 2 0\n4 0 1 2 3\n3 1 4 2\n",
            "not all triangles",
        ),
        (
            "quads.ply",
            PLY_HEADER.format(nv=4, nf=1) + "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
            "4 vertices",
        ),
        ("quad.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n", "4 vertices"),
        ("nan.obj", "v 0 0 0\nv nan 0 0\nv 1 1 0\nf 1 2 3\n", "NaN"),
        ("inf.obj", "v 0 0 0\nv inf 0 0\nv 1 1 0\nf 1 2 3\n", "NaN or infinite"),
        ("nan.ply", PLY_HEADER.format(nv=3, nf=1) + "0 0 0\nnan 0 0\n1 1 0\n3 0 1 2\n", "NaN"),
        ("empty.ply", "", "empty"),
        ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"),
        (
            "bad.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n1\n",
            "truncated PLY file",
        ),
        (
            "noheader.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\n0 0 0\n",
            "malformed PLY file (no ply ... end_header header)",
        ),
        ("bad.glb", "not a glb at all", "malformed GLB"),
        ("bad.off", "OFF\nthree one\n", "malformed OFF"),
        ("range.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n", "index 9 names no vertex"),
        ("zero.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n", "index 0 names no vertex"),
        ("back.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf -1 -2 -4\n", "index -4 names no vertex"),
        ("ahead.obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 1 1 0\n", "index -3 names no vertex"),
        ("word.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 b 3\n", "not an integer index"),
        (
            "cut.ply",
            PLY_HEADER.format(nv=4, nf=2) + "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n",
            "truncated PLY file: its header declares element vertex 4, element face 2",
        ),
        (
            "cutline.ply",
            PLY_HEADER.format(nv=4, nf=2) + "0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2",
            "its last face lists 2 of its 3 vertex indices",
        ),
        ("mesh.xyz", "0 0 0\n", "unsupported mesh format"),
    ],
)
def test_bad_files_are_refused_naming_file_and_problem(
    tmp_path: Path, name: str, text: str, problem: str
) -> None:
    path = _write(tmp_path, name, text)
    with pytest.raises(InvalidMesh) as err:
        load_mesh(path)
    assert name in str(err.value)
    assert problem in str(err.value)


def test_a_cut_binary_ply_is_called_truncated(tmp_path: Path) -> None:
    data = save_mesh(_random_mesh(), tmp_path / "whole.ply").read_bytes()
    for cut in (len(data) - 5, len(data) // 2):
        path = tmp_path / "cut.ply"
        path.write_bytes(data[:cut])
        with pytest.raises(InvalidMesh, match="truncated or padded PLY file"):
            load_mesh(path)


def test_obj_negative_indices_count_back_from_the_last_vertex(tmp_path: Path) -> None:
    mesh = load_mesh(_write(tmp_path, "rel.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nf -3 -2 -1\n"))
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2]])


def test_missing_file_and_folder_are_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidMesh, match="no such file"):
        load_mesh(tmp_path / "absent.ply")
    (tmp_path / "dir.ply").mkdir()
    with pytest.raises(InvalidMesh, match="not a regular file"):
        load_mesh(tmp_path / "dir.ply")


def test_vertex_limit(tmp_path: Path, make_grid) -> None:
    path = save_mesh(make_grid(4, 4), tmp_path / "g.ply")
    assert load_mesh(path, max_vertices=25).n_vertices == 25
    with pytest.raises(InvalidMesh, match="exceed the limit of 24"):
        load_mesh(path, max_vertices=24)


def test_save_refuses_unknown_suffix(tmp_path: Path, make_grid) -> None:
    with pytest.raises(InvalidInput, match=r"\.step"):
        save_mesh(make_grid(1, 1), tmp_path / "m.step")


def test_reference_seed_loads(seeds_dir: Path) -> None:
    mesh = load_mesh(seeds_dir / "reference" / "seed70_shot.ply")
    assert (mesh.n_vertices, mesh.n_faces) == (66444, 22154)


def test_off_triangles_load(tmp_path: Path) -> None:
    path = _write(
        tmp_path, "t.off", "OFF\n# a comment\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n"
    )
    mesh = load_mesh(path)
    assert (mesh.n_vertices, mesh.n_faces) == (4, 2)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])
