"""What a target must be for Log*: refusals (exit 2 in the CLI) and warnings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from shared.errors import InvalidMesh
from shared.shapes.fit_target import check_fit_target
from shared.shapes.mesh import TriangleMesh


def test_a_deformed_disk_passes_without_warnings(small_template) -> None:
    bent = small_template.vertices * np.array([3.0, 2.0, 1.0])
    report = check_fit_target(small_template.with_vertices(bent), small_template)
    assert report.warnings == [] and report.rims == 1 and report.components == 1


def test_holes_components_and_scale_are_named(small_template) -> None:
    t = small_template
    # a hole: drop the faces around the centre vertex
    centre = int(np.argmin(np.linalg.norm(t.vertices, axis=1)))
    holed = TriangleMesh(t.vertices, t.faces[~(t.faces == centre).any(axis=1)])
    assert any("1 hole" in w for w in check_fit_target(holed, t).warnings)
    # two components: a second disk beside the first
    n = t.n_vertices
    two = TriangleMesh(
        np.vstack([t.vertices, t.vertices + np.array([3.0, 0.0, 0.0])]),
        np.vstack([t.faces, t.faces + n]),
    )
    assert any("2 separate components" in w for w in check_fit_target(two, t).warnings)
    big = t.with_vertices(t.vertices * 40.0)
    assert any("check its units" in w for w in check_fit_target(big, t).warnings)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda t: t.with_vertices(t.vertices * 1000.0), "far outside"),
        (lambda t: t.with_vertices(t.vertices * 1e-3), "far outside"),
        (lambda t: t.with_vertices(np.zeros_like(t.vertices)), "degenerate"),
        (
            lambda t: TriangleMesh(
                np.vstack([t.vertices, [[0.0, 0.0, 1.0]]]),
                np.vstack([t.faces, [[*t.faces[0, :2], t.n_vertices]]]),
            ),
            "non-manifold",
        ),
    ],
)
def test_bad_targets_are_refused_with_the_reason(small_template, make, message) -> None:
    with pytest.raises(InvalidMesh, match=message):
        check_fit_target(make(small_template), small_template, "scan.ply")


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", "empty"),
        (b"ply\nformat ascii 1.0\nelement vertex 0\nelement face 0\nend_header\n", "no"),
        (b"not a mesh at all", "malformed"),
    ],
)
def test_shape_fit_exits_2_on_bad_targets(tmp_path: Path, content: bytes, message: str) -> None:
    from typer.testing import CliRunner

    from cli import _assemble
    from cli.apps import app
    from shared.shapes.mesh_io import save_mesh
    from shared.shapes.template import disk_template

    _assemble()
    template = save_mesh(disk_template(rings=4), tmp_path / "template.ply")
    scan = tmp_path / "scan.ply"
    scan.write_bytes(content)
    args = ["shape", "fit", "--template", str(template), "--target", str(scan), "--json"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output


def test_shape_fit_exits_2_on_a_non_manifold_or_far_too_large_target(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from cli import _assemble
    from cli.apps import app
    from shared.shapes.mesh_io import save_mesh
    from shared.shapes.template import disk_template

    _assemble()
    disk = disk_template(rings=4)
    template = save_mesh(disk, tmp_path / "template.ply")
    huge = save_mesh(disk.with_vertices(disk.vertices * 5000.0), tmp_path / "huge.ply")
    args = ["shape", "fit", "--template", str(template), "--target", str(huge)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "5e+03 times the template" in result.output
