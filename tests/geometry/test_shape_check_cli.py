"""``samara shape check`` and ``samara shape outline`` through the command tree."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_support import cli_json
from typer.testing import CliRunner

import cli.shape_check  # noqa: F401  (registers the commands)
from cli.apps import app
from shared.shapes.mesh_io import save_mesh
from shared.shapes.procedural import disk_seed


@pytest.fixture(scope="module")
def disk_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return save_mesh(disk_seed(), tmp_path_factory.mktemp("cli") / "disk.ply")


def test_check_json_is_one_object(disk_file: Path) -> None:
    result = CliRunner().invoke(app, ["shape", "check", str(disk_file), "--json"])
    assert result.exit_code == 0, result.stderr
    payload = json.loads(result.stdout)
    assert payload["self_intersections"] == 0
    assert payload["valid"] is True
    assert payload["faces"] == disk_seed().n_faces
    assert result.stdout.count("\n") == 1


def test_check_prints_a_readable_report(disk_file: Path) -> None:
    result = CliRunner().invoke(app, ["shape", "check", str(disk_file)])
    assert result.exit_code == 0
    assert "self-intersecting pairs: 0" in result.stdout


@pytest.mark.parametrize(
    ("content", "message"),
    [("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n", "4 vertices"), ("", "empty")],
)
def test_check_bad_file_exits_2_without_traceback(
    tmp_path: Path, content: str, message: str
) -> None:
    bad = tmp_path / "bad.obj"
    bad.write_text(content)
    result = CliRunner().invoke(app, ["shape", "check", str(bad), "--json"])
    assert result.exit_code == 2
    assert result.stdout == ""
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_outline_writes_the_svg(tmp_path: Path, disk_file: Path) -> None:
    out = tmp_path / "cut.svg"
    payload = cli_json("shape outline --nut 0,0,0 --scale 0.01", str(disk_file), "--out", str(out))
    assert out.read_text().startswith("<?xml")
    assert payload["metres_per_unit"] == 0.01
    # a nearly flat shape keeps its x axis in the plane: 10 mm per unit of its x extent
    x_extent = float(np.ptp(disk_seed().vertices[:, 0]))
    assert payload["width_mm"] == pytest.approx(10.0 * x_extent, rel=0.01)


def test_outline_refuses_a_bad_nut(tmp_path: Path, disk_file: Path) -> None:
    result = CliRunner().invoke(
        app, ["shape", "outline", str(disk_file), "--out", str(tmp_path / "c.svg"), "--nut", "1,x"]
    )
    assert result.exit_code == 2
    assert "--nut" in result.stderr
