"""The shape-space CLI: one JSON object with --json, clear refusals with exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from shapes_support import smooth_momentum
from typer.testing import CliRunner

from cli import _assemble
from cli.apps import app
from shared.shapes.mesh_io import load_mesh, save_mesh
from shared.shapes.shooting import exp_map
from shared.shapes.template import disk_template

_assemble()


def _run(*args: str) -> tuple[int, str, str]:
    result = CliRunner().invoke(app, list(args))
    return result.exit_code, result.stdout, result.stderr


def _json(stdout: str) -> dict:
    lines = [line for line in stdout.splitlines() if line.strip()]
    assert len(lines) == 1, stdout
    return json.loads(lines[0])


def _refused(args: list[str], message: str) -> None:
    code, out, err = _run(*args)
    assert code == 2, (out, err)
    assert message in err
    assert "Traceback" not in err + out
    assert out == ""


@pytest.fixture
def raw_files(tmp_path: Path) -> tuple[Path, Path]:
    template = disk_template(rings=4)
    t_path = save_mesh(template, tmp_path / "t.ply")
    m_path = tmp_path / "m.npy"
    np.save(m_path, smooth_momentum(template, seed=2))
    return t_path, m_path


def test_shoot_a_builtin_blend(tmp_path: Path) -> None:
    out, png = tmp_path / "s.ply", tmp_path / "s.png"
    code, stdout, err = _run(
        "shape", "shoot", "--library", "builtin", "--weights", "single_wing=0.5,ribbon=0.5",
        "--mode", "arbitrary", "--out", str(out), "--png", str(png), "--json",
    )  # fmt: skip
    assert code == 0, err
    payload = _json(stdout)
    assert payload["vertices"] == load_mesh(out).n_vertices
    assert payload["seconds"] > 0 and payload["self_intersections"] == 0
    assert png.stat().st_size > 0


def test_shoot_a_raw_momentum(tmp_path: Path, raw_files: tuple[Path, Path]) -> None:
    t_path, m_path = raw_files
    out = tmp_path / "raw.obj"
    code, stdout, err = _run(
        "shape", "shoot", "--template", str(t_path), "--momentum", str(m_path),
        "--out", str(out), "--json",
    )  # fmt: skip
    assert code == 0, err
    expected = exp_map(load_mesh(t_path).vertices, np.load(m_path)).points
    assert np.allclose(load_mesh(out).vertices, expected, atol=1e-6)
    assert _json(stdout)["vertices"] == 61


def test_fit_reports_its_figures(tmp_path: Path) -> None:
    template = disk_template(rings=3)
    target = template.with_vertices(
        exp_map(template.vertices, smooth_momentum(template, seed=4)).points.astype(float)
    )
    t_path, g_path = save_mesh(template, tmp_path / "t.ply"), save_mesh(target, tmp_path / "g.ply")
    out = tmp_path / "p.npy"
    code, stdout, err = _run(
        "shape", "fit", "--template", str(t_path), "--target", str(g_path), "--out", str(out),
        "--png", str(tmp_path / "fit.png"), "--json",
    )  # fmt: skip
    assert code == 0, err
    payload = _json(stdout)
    assert {"seconds", "cpu_seconds", "iterations", "data_term", "mean_distance"} <= set(payload)
    stages = payload["stages"]
    assert stages and {"width", "control_points", "iterations", "seconds"} <= set(stages[0])
    assert sum(s["iterations"] for s in stages) == payload["iterations"]
    assert stages[-1]["relative_distance"] > 0
    assert (tmp_path / "fit.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lo, hi = target.vertices.min(axis=0), target.vertices.max(axis=0)
    diagonal = float(np.linalg.norm(hi - lo))
    assert np.isclose(payload["relative_distance"], payload["mean_distance"] / diagonal)
    assert np.load(out).shape == (37, 3)


def test_library_list(tmp_path: Path) -> None:
    code, stdout, _ = _run("library", "list", "--json")
    assert code == 0
    names = [lib["name"] for lib in _json(stdout)["libraries"]]
    assert "builtin" in names
    code, stdout, _ = _run("library", "list", "--library", "builtin", "--json")
    assert code == 0 and {"single_wing", "five_wings"} <= set(_json(stdout)["keys"])


def test_library_import_of_the_release(seeds_dir: Path, tmp_path: Path) -> None:
    code, stdout, err = _run(
        "library", "import", str(seeds_dir / "release-pt"),
        "--template", str(seeds_dir / "natural5000" / "template.ply"),
        "--out", str(tmp_path / "rel"), "--json",
    )  # fmt: skip
    assert code == 0, err
    assert sorted(_json(stdout)["keys"]) == ["seed00", "seed70"]


def test_bad_weights_are_refused(tmp_path: Path) -> None:
    base = ["shape", "shoot", "--library", "builtin", "--out", str(tmp_path / "x.ply")]
    _refused([*base, "--weights", "single_wing=nan"], "finite")
    _refused([*base, "--weights", "single_wing=inf"], "finite")
    _refused([*base, "--weights", "nosuch=0.5"], "nosuch")
    _refused([*base, "--weights", "single_wing=1.5"], "[0, 1]")
    _refused([*base, "--weights", "single_wing=1,ribbon=1,disk_seed=1"], "at most 2")
    _refused([*base, "--weights", "single_wing=-1", "--mode", "barycentric"], ">= 0")
    _refused([*base, "--weights", "single_wing"], "key=weight")
    _refused(
        ["shape", "shoot", "--library", "../etc", "--weights", "a=1", "--out", "x.ply"], "../etc"
    )


def test_bad_raw_input_is_refused(tmp_path: Path, raw_files: tuple[Path, Path]) -> None:
    t_path, m_path = raw_files
    out = str(tmp_path / "x.ply")
    nan = tmp_path / "nan.npy"
    np.save(nan, np.full((61, 3), np.nan, np.float32))
    short = tmp_path / "short.npy"
    np.save(short, np.zeros((60, 3), np.float32))
    garbage = tmp_path / "bad.ply"
    garbage.write_text("this is not a mesh")
    raw = ["shape", "shoot", "--out", out, "--template"]
    _refused([*raw, str(t_path), "--momentum", str(nan)], "NaN or infinite")
    _refused([*raw, str(t_path), "--momentum", str(short)], "(61, 3)")
    _refused([*raw, str(garbage), "--momentum", str(m_path)], "bad.ply")
    _refused([*raw, str(t_path), "--momentum", str(tmp_path / "none.npy")], "none.npy")


def test_bad_release_file_is_refused(tmp_path: Path, raw_files: tuple[Path, Path]) -> None:
    import torch

    t_path, _ = raw_files
    bad = tmp_path / "seed11.pt"
    torch.save([torch.zeros(61, 3)], bad)
    _refused(
        ["library", "import", str(bad), "--template", str(t_path), "--out", str(tmp_path / "o")],
        "seed11.pt: holds a list",
    )


def _keops_can_compile() -> str | None:
    """Why KeOps cannot build its kernels here, or None when it can."""
    import importlib.util
    import shutil

    if importlib.util.find_spec("pykeops") is None:
        return "pykeops is not installed"
    if shutil.which("g++") is None and shutil.which("c++") is None:
        return "pykeops needs a C++ compiler to build its kernels"
    return None


@pytest.mark.slow
@pytest.mark.skipif(_keops_can_compile() is not None, reason=str(_keops_can_compile()))
def test_keops_shoot_prints_only_its_json(tmp_path: Path) -> None:
    # KeOps prints its warnings and build lines on stdout (from Python and its compiler):
    # in a separate process, on file descriptor 1, they would precede the JSON object
    import subprocess
    import sys

    command = [sys.executable, "-c", "from cli import main; main()"]
    args = ["shape", "shoot", "--library", "builtin", "--weights", "single_wing=1"]
    args += ["--backend", "keops", "--out", str(tmp_path / "k.ply"), "--json"]
    done = subprocess.run(command + args, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr
    payload = json.loads(done.stdout)
    assert payload["vertices"] == load_mesh(tmp_path / "k.ply").n_vertices


def test_library_build_needs_a_folder_and_spares_the_shipped_library(tmp_path: Path) -> None:
    from shared.shapes.library import BUILTIN_DIR

    before = (BUILTIN_DIR / "momenta.npz").stat().st_mtime_ns
    _refused(["library", "build"], "give --out DIR")
    _refused(["library", "build", "--out", str(BUILTIN_DIR)], "--replace-builtin")
    _refused(["library", "build", "--out", str(tmp_path), "--replace-builtin"], "not both")
    assert (BUILTIN_DIR / "momenta.npz").stat().st_mtime_ns == before


@pytest.mark.slow
def test_an_invalid_shape_is_written_and_exits_with_its_own_status(
    tmp_path: Path, seeds_dir: Path
) -> None:
    from cli.shape import EXIT_INVALID_SHAPE

    # seed70 on the template's own mesh (no unfolding) meets itself at its wing tip
    args = ["shape", "shoot", "--library", str(seeds_dir / "natural5000"), "--weights"]
    args += ["seed70=1", "--no-unfold", "--out", str(tmp_path / "s.ply"), "--json"]
    code, stdout, err = _run(*args)
    assert code == EXIT_INVALID_SHAPE == 3
    payload = _json(stdout)
    assert payload["valid"] is False and payload["self_intersections"] == 41
    assert "warning: the shape is not valid" in err and "Traceback" not in err
    assert load_mesh(tmp_path / "s.ply").n_faces == payload["faces"]


def test_fit_starts_from_the_templates_library_less_what_is_withheld(tmp_path: Path) -> None:
    from cli.shape import fit_library
    from shared.shapes.library import write_library

    template = disk_template(rings=3)
    momenta = {f"seed{k}0": smooth_momentum(template, seed=k) for k in range(3)}
    folder = write_library(tmp_path / "lib", template, momenta)
    t_path = folder / "template.ply"
    n = template.n_vertices
    assert set(fit_library("auto", t_path, n, "seed10")) == {"seed00", "seed20"}
    assert fit_library("none", t_path, n, None) is None
    lone = save_mesh(template, tmp_path / "lone.ply")
    assert fit_library("auto", lone, n, None) is None
    target = template.with_vertices(exp_map(template.vertices, momenta["seed10"]).points)
    g_path = save_mesh(target.with_vertices(target.vertices.astype(float)), tmp_path / "g.ply")
    fit = ["shape", "fit", "--template", str(t_path), "--target", str(g_path)]
    _refused([*fit, "--withhold", "seed99"], "seed99")
    _refused([*fit, "--library", "none", "--withhold", "seed10"], "needs a library")
    _refused([*fit, "--withhold", "seed00,seed10,seed20"], "leaves no seed")
