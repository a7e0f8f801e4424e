"""Log* on shapes no library seed is a twin of: the protocol, its short case, and
``samara library add`` (a scan fitted into a library of one's own, then blended by a task)."""

from __future__ import annotations

import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from cli import _assemble
from cli.apps import app
from shared.errors import InvalidInput, LibraryError
from shared.shapes.fit_settings import UNSEEN
from shared.shapes.fitting import fit_momentum
from shared.shapes.library import add_seed, load_fits, load_library, write_library
from shared.shapes.log_protocol import (
    kinetic_energy,
    random_smooth_momentum,
    remesh,
    shot,
    species_members,
)
from shared.shapes.mesh_io import save_mesh

_assemble()

MEDIAN_GOAL, WORST_GOAL = 0.01, 0.02
"""The protocol's bars on the relative distance (the fit's own Exp* against the target)."""


def test_random_momenta_have_the_energy_asked_for_and_lift_the_disk(small_template) -> None:
    flat = random_smooth_momentum(small_template, 3, energy=2.0, lift=0.0)
    lifted = random_smooth_momentum(small_template, 3, energy=2.0, lift=4.0)
    assert kinetic_energy(small_template, flat) == pytest.approx(2.0, rel=1e-4)
    assert kinetic_energy(small_template, lifted) == pytest.approx(2.0, rel=1e-4)
    assert np.abs(flat[:, 2]).max() == 0.0 and np.abs(lifted[:, 2]).max() > 0
    a, b = (np.ptp(shot(small_template, m).vertices[:, 2]) for m in (flat, lifted))
    assert b > 5 * max(a, 1e-3)


def test_the_unseen_fit_recovers_an_out_of_plane_shape_the_same_twice(small_template) -> None:
    """The short case of the protocol: a shape lifted out of the disk's plane, from zero
    momentum (no library), on a small template; every stage reported."""
    p = random_smooth_momentum(small_template, 7, energy=1.5, lift=2.5)
    target = shot(small_template, p)
    assert np.ptp(target.vertices[:, 2]) > 0.3  # far out of the plane z = 0
    settings = replace(UNSEEN, control_points=(8, 16, 32, 64, 127, 127))
    first = fit_momentum(small_template, target, settings)
    assert first.relative_distance <= MEDIAN_GOAL
    assert [s.name for s in first.stages][: len(settings.widths)] == [
        f"stage {i + 1}" for i in range(len(first.stages))
    ]
    assert all(s.iterations <= n for s, n in zip(first.stages, settings.iterations, strict=False))
    nearest = min(s.relative_distance for s in first.stages)
    assert first.relative_distance == pytest.approx(nearest, rel=0.05)
    again = fit_momentum(small_template, target, settings)
    np.testing.assert_array_equal(again.momentum, first.momentum)


def test_a_stage_stops_on_its_tolerance_not_its_iteration_cap(small_template) -> None:
    target = shot(small_template, random_smooth_momentum(small_template, 2, 1.0, 1.0))
    loose = replace(UNSEEN, widths=(0.3,), iterations=(200,), control_points=16, tolerance=0.2)
    result = fit_momentum(small_template, target, loose)
    assert 5 < result.stages[0].iterations < 200


def test_remeshing_keeps_the_surface_and_changes_the_vertices(small_template) -> None:
    target = shot(small_template, random_smooth_momentum(small_template, 1, 1.0))
    finer, coarser = remesh(target, "subdivided"), remesh(target, "simplified")
    assert finer.n_vertices > target.n_vertices > coarser.n_vertices
    assert finer.area() == pytest.approx(target.area(), rel=1e-9)
    assert coarser.area() == pytest.approx(target.area(), rel=0.05)
    with pytest.raises(InvalidInput, match="unknown way"):
        remesh(target, "shuffled")


# -- library add -------------------------------------------------------------------------


def _own_library(tmp_path: Path, template, momenta: dict) -> Path:
    return write_library(tmp_path / "libs" / "mine", template, momenta)


def test_add_seed_stores_momentum_species_and_distance(tmp_path: Path, small_template) -> None:
    base = {"seed00": random_smooth_momentum(small_template, 0, 1.0)}
    folder = _own_library(tmp_path, small_template, base)
    lib = load_library(folder)
    new = random_smooth_momentum(small_template, 5, 1.0)
    add_seed(lib, "scan1", new, "Acer palmatum", 0.0042, "scan1.ply")
    again = load_library(folder)
    assert again.keys == ["seed00", "scan1"]
    np.testing.assert_array_equal(again.momentum("scan1"), new)
    assert again.species["scan1"] == "Acer palmatum"
    assert load_fits(again) == {"scan1": pytest.approx(0.0042)}
    with pytest.raises(LibraryError, match="already has a seed"):
        add_seed(again, "scan1", new, "Acer palmatum", 0.0042, "scan1.ply")
    with pytest.raises(LibraryError, match="not valid"):
        add_seed(again, "bad/key", new, "x", 0.0, "s")
    assert load_library(folder).keys == ["seed00", "scan1"]  # the refusals wrote nothing


def test_library_add_refuses_the_shipped_library_before_fitting(tmp_path: Path) -> None:
    from shared.shapes.library import BUILTIN_DIR

    scan = save_mesh(load_library(BUILTIN_DIR).template, tmp_path / "scan.ply")
    args = ["library", "add", str(scan), "--library", str(BUILTIN_DIR), "--key", "scan1"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "never written to" in result.stderr


def test_withhold_species_must_name_a_species_of_the_library(seeds_dir: Path) -> None:
    lib = load_library("natural5000", [seeds_dir])
    assert species_members(lib, lib.species["seed120"]) == ("seed120",)
    assert len(species_members(lib, lib.species["seed70"])) == 4
    template = seeds_dir / "natural5000" / "template.ply"
    args = ["shape", "fit", "--template", str(template), "--target", str(template)]
    result = CliRunner().invoke(app, [*args, "--withhold-species", "Dandelion"])
    assert result.exit_code == 2 and "no species 'Dandelion'" in result.stderr


def test_the_log_fit_bench_shares_its_targets_among_worker_processes(tmp_path: Path) -> None:
    """Two workers of one thread each fit two of the built-in protocol's targets; the report
    keeps the protocol's order and says how it was fitted. Bad counts are refused."""
    out = tmp_path / "report.json"
    argv = ["bench", "log-fit", "--library", "builtin", "--targets", "ribbon,disk_seed"]
    result = CliRunner().invoke(app, [*argv, "--workers", "2", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    report = json.loads(out.read_text())
    assert (report["workers"], report["threads"]) == (2, 1)
    assert [r["name"] for r in report["targets"]] == ["disk_seed", "ribbon"]
    assert all(r["relative_distance"] <= WORST_GOAL for r in report["targets"])
    refused = CliRunner().invoke(app, [*argv, "--workers", "0"])
    assert refused.exit_code == 2 and "workers must be at least 1" in refused.output


@pytest.mark.long
@pytest.mark.protocol
def test_log_protocol_fits_every_target_within_the_bars(seeds_dir: Path, tmp_path: Path) -> None:
    """One seed of every species with its species withheld, five random shapes of the
    library's energy (two remeshed): median ≤ 1 %, none above 2 % (times: the bench).

    Its 19 fits took 1124 s wall-clock, 886 s of processor time, one after the other on 2
    cores a study shared (docs/studies/log-fit.json; the slowest 99 s). Here they run in a
    `samara bench log-fit --workers 2` process, two worker processes of one thread each, as
    a pool of two workers would fit them: a fit runs about one core's worth, so two at once
    take about half the wall-clock time, and each fit's arithmetic is that of one thread. A
    fit is deterministic on one machine, but its path follows the last bits of its sums,
    which another machine or torch build may round otherwise: the worst target (seed20)
    fits to 1.64 %, under a bar of 2 %."""
    import subprocess
    import sys

    from shared.shapes.log_protocol import protocol_names

    names = protocol_names(load_library("natural5000", [seeds_dir]))
    out = tmp_path / "report.json"
    command = [sys.executable, "-m", "cli", "bench", "log-fit", "--workers", "2", "--json"]
    done = subprocess.run(
        [*command, "--out", str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(out.read_text())
    assert report["workers"] == 2 and report["threads"] == 1
    rows = report["targets"]
    assert [r["name"] for r in rows] == names  # every target, in the protocol's order
    distances = {r["name"]: r["relative_distance"] for r in rows}
    assert len(distances) == 14 + 5
    assert float(np.median(list(distances.values()))) <= MEDIAN_GOAL, distances
    assert max(distances.values()) <= WORST_GOAL, distances


def _add_and_blend(source: Path, partner: str, tmp_path: Path, monkeypatch) -> None:
    """Copy the library at ``source``, add a subdivided random shape of ``partner``'s energy
    by ``samara library add``, and run a tiny task that blends it with ``partner``."""
    original = load_library(source)
    libs = tmp_path / "libs"
    shutil.copytree(source, libs / "mine")
    energy = kinetic_energy(original.template, original.momentum(partner))
    p = random_smooth_momentum(original.template, 11, energy, lift=1.0)
    scan = save_mesh(remesh(shot(original.template, p), "subdivided"), tmp_path / "scan.obj")
    args = ["library", "add", str(scan), "--library", str(libs / "mine"), "--key", "scan1"]
    result = CliRunner().invoke(app, [*args, "--species", "Test scan", "--json"])
    assert result.exit_code == 0, result.output
    added = json.loads(result.stdout)
    assert added["added"] and added["relative_distance"] <= WORST_GOAL
    mine = load_library(libs / "mine")
    assert mine.species["scan1"] == "Test scan" and "scan1" in load_fits(mine)
    monkeypatch.setenv("SAMARA_LIBRARY_DIRS", json.dumps([str(libs)]))
    monkeypatch.setenv("SAMARA_DATABASE_URL", f"sqlite:///{tmp_path / 'db.sqlite'}")
    monkeypatch.setenv("SAMARA_DATA_DIR", str(tmp_path))
    task = tmp_path / "task.yaml"
    task.write_text(
        f"kind: spin\nlibrary: mine\nbases: [scan1, {partner}]\nmode: barycentric\n"
        "simulation: {grid: 16, dx: 0.015, cells_per_unit: 1.0, steps: 40, record_every: 20}\n"
        "optimizer: {kind: random, iterations: 1, probes: 2}\n"
    )
    run = CliRunner().invoke(app, ["run", str(task), "--out", str(tmp_path / "out")])
    assert run.exit_code == 0, run.output
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "done"


def test_a_remeshed_scan_added_to_a_builtin_copy_is_blended_by_a_task(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from shared.shapes.library import BUILTIN_DIR

    _add_and_blend(BUILTIN_DIR, "single_wing", tmp_path, monkeypatch)


@pytest.mark.long
def test_a_remeshed_scan_added_to_a_natural_copy_is_blended_by_a_task(
    seeds_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _add_and_blend(seeds_dir / "natural5000", "seed72", tmp_path, monkeypatch)
