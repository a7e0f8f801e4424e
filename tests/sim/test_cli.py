"""``samara simulate`` and ``samara bench lbm`` through the command line (in process)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_support import cli_json
from typer.testing import CliRunner

from cli import _assemble
from cli.apps import app
from shared.errors import SimulationDiverged
from shared.schemas import SimulationSpec
from shared.shapes.mesh_io import save_mesh
from shared.sim.testing import flat_disk
from shared.sim.trajectory import Trajectory

_assemble()
runner = CliRunner()


def test_simulate_writes_the_trajectory_and_flow(tmp_path: Path, taichi_cpu: str) -> None:
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(1.2), mesh)
    out, png, vtk = tmp_path / "t.npz", tmp_path / "t.png", tmp_path / "flow"
    result = runner.invoke(
        app,
        [
            "simulate",
            "--mesh",
            str(mesh),
            "--steps",
            "40",
            "--grid",
            "16",
            "--euler",
            "0.1,0,0",
            "--out",
            str(out),
            "--png",
            str(png),
            "--vtk",
            str(vtk),
            "--every",
            "20",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["steps"] == 40
    traj = Trajectory.load_npz(out)
    assert traj.position.shape[1] == 3 and traj.rotation.shape[1:] == (3, 3)
    assert traj.position[-1, 2] < 0  # it fell
    assert png.stat().st_size > 0
    frames = sorted(p.name for p in vtk.iterdir())
    assert frames == [
        "flow_0000020.png",
        "flow_0000020.vti",
        "flow_0000040.png",
        "flow_0000040.vti",
    ]
    assert (vtk / "flow_0000040.vti").read_bytes().startswith(b"<?xml")


def test_simulate_refined_flies_the_same_time_on_a_finer_lattice(tmp_path: Path) -> None:
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(1.2), mesh)
    flights = {}
    for refine in ("1", "2"):
        out = tmp_path / f"t{refine}.npz"
        # 40 steps: over the first 20-25 steps of a release from rest the start-up pressure
        # wave pushes the disk down a little faster than free fall, under either wall rule
        common = ["simulate", "--mesh", str(mesh), "--steps", "40", "--grid", "14"]
        result = runner.invoke(app, [*common, "--refine", refine, "--out", str(out), "--json"])
        assert result.exit_code == 0, result.output
        flights[refine] = (json.loads(result.stdout), Trajectory.load_npz(out))
    (coarse, coarse_traj), (fine, fine_traj) = flights["1"], flights["2"]
    assert (coarse["steps"], fine["steps"]) == (40, 80)
    np.testing.assert_allclose(fine_traj.t, coarse_traj.t)  # the same sampling times
    free_fall = -0.5 * 9.8 * coarse_traj.t[-1] ** 2
    for traj in (coarse_traj, fine_traj):
        assert free_fall < traj.position[-1, 2] < 0  # it fell, slowed by the air
    bad = runner.invoke(app, ["simulate", "--mesh", str(mesh), "--refine", "0", "--out", "x"])
    assert bad.exit_code == 2 and "--refine" in bad.output


def test_simulate_at_the_validation_fidelity(tmp_path: Path) -> None:
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(1.2), mesh)
    out = str(tmp_path / "t.npz")
    common = ["simulate", "--mesh", str(mesh), "--steps", "20", "--out", out]
    result = runner.invoke(
        app, [*common, "--grid", "15", "--fidelity", "validate", "--positivity", "--json"]
    )
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["steps"] == 30 and payload["positivity"] is True  # 1.5× finer in time too
    nested = runner.invoke(app, [*common, "--grid", "24", "--fidelity", "nested2", "--json"])
    assert nested.exit_code == 0, nested.output
    payload = json.loads(nested.stdout)
    assert (payload["steps"], payload["levels"]) == (20, 2)
    assert payload["level_cells"] == payload["diagnostics"]["level_cells"]  # fitted to the disk
    for extra, message in (
        (["--grid", "15", "--fidelity", "fine"], "unknown fidelity 'fine'"),
        (["--grid", "15", "--fidelity", "validate", "--refine", "2"], "not both"),
        (["--grid", "14", "--fidelity", "validate"], "it must give a whole number"),
    ):
        bad = runner.invoke(app, [*common, *extra])
        assert bad.exit_code == 2 and message in bad.output, (extra, bad.output)


def test_simulate_takes_a_wall_rule_and_refuses_an_unknown_one(tmp_path: Path) -> None:
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(1.2), mesh)
    common = ["simulate", "--mesh", str(mesh), "--steps", "20", "--grid", "15", "--json"]
    finals = {}
    for wall in ("bounce_back", "regularised"):
        out = tmp_path / f"{wall}.npz"
        result = runner.invoke(app, [*common, "--out", str(out), "--wall", wall])
        assert result.exit_code == 0, result.output
        payload = json.loads(result.stdout)
        assert payload["wall"] == wall
        finals[wall] = payload["final_velocity"][2]
    assert finals["bounce_back"] != finals["regularised"]  # the rule reached the kernels
    bad = runner.invoke(app, [*common, "--out", str(tmp_path / "x.npz"), "--wall", "slip"])
    assert bad.exit_code == 2 and "bounce_back" in bad.output and "regularised" in bad.output


def test_simulate_with_a_vein_flies_a_different_body(tmp_path: Path) -> None:
    from shared.shapes.procedural import procedural_targets

    mesh = tmp_path / "wing.ply"
    save_mesh(procedural_targets()["single_wing"], mesh)
    common = ["simulate", "--mesh", str(mesh), "--steps", "30", "--grid", "28", "--json"]
    spins = {}
    for edge in (None, "+x", "-x"):
        out = tmp_path / f"t{edge}.npz"
        extra = [] if edge is None else ["--vein", edge]
        result = runner.invoke(app, [*common, *extra, "--out", str(out)])
        assert result.exit_code == 0, result.output
        payload = json.loads(result.stdout)
        assert payload["vein"] == (None if edge is None else {"edge": edge, "fraction": 0.3})
        spins[edge] = Trajectory.load_npz(out).angular_velocity[-1]
    # a vein moves the centre of mass: the air's first pushes turn each body differently
    assert not np.allclose(spins[None], spins["+x"]) and not np.allclose(spins["+x"], spins["-x"])
    bad = runner.invoke(app, [*common, "--vein", "y", "--out", str(tmp_path / "t.npz")])
    assert bad.exit_code == 2 and "--vein must be +x or -x" in bad.output
    alone = runner.invoke(app, [*common, "--vein-fraction", "0.2", "--out", "t.npz"])
    assert alone.exit_code == 2 and "--vein-fraction needs --vein" in alone.output


def test_simulate_refuses_bad_input_with_exit_2(tmp_path: Path, taichi_cpu: str) -> None:
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(1.0), mesh)
    fast = runner.invoke(
        app,
        [
            "simulate",
            "--mesh",
            str(mesh),
            "--grid",
            "16",
            "--steps",
            "5",
            "--velocity",
            "30,0,0",
            "--out",
            str(tmp_path / "t.npz"),
        ],
    )
    assert fast.exit_code == 2
    assert "Mach limit" in fast.output
    bad = runner.invoke(
        app,
        ["simulate", "--mesh", str(mesh), "--euler", "1,nan,0", "--out", str(tmp_path / "t.npz")],
    )
    assert bad.exit_code == 2 and "--euler" in bad.output


def test_simulate_reports_the_mass_model_and_refuses_an_unknown_one(tmp_path: Path) -> None:
    from shared.shapes.procedural import procedural_targets

    wing, disk = tmp_path / "wing.ply", tmp_path / "disk.ply"
    save_mesh(procedural_targets()["single_wing"], wing)
    save_mesh(flat_disk(1.0), disk)
    # 28³: the wing fits under each model (under `paper` it reaches 10.6 cells from its
    # centre of mass, more than 24³ leaves)
    common = ["--steps", "5", "--grid", "28", "--json", "--out", str(tmp_path / "t.npz")]
    reports = {}
    for name in ("shell", "paper", "natural"):
        result = runner.invoke(
            app, ["simulate", "--mesh", str(wing), "--mass-model", name, *common]
        )
        assert result.exit_code == 0, result.output
        reports[name] = json.loads(result.stdout)["mass_model"]
        assert reports[name]["name"] == name
        assert np.asarray(reports[name]["inertia"]).shape == (3, 3)
    # shell and paper put the bare mesh's nut at its origin; natural finds the bulb
    assert reports["shell"]["nut"] == [0.0, 0.0, 0.0] == reports["paper"]["nut"]
    assert reports["natural"]["vein_vertices"] > 0 and reports["shell"]["vein_vertices"] == 0
    # a flat disk has no bulb: the documented fallback, the nut at its centroid, no vein
    flat = runner.invoke(app, ["simulate", "--mesh", str(disk), "--mass-model", "natural", *common])
    assert flat.exit_code == 0, flat.output
    fallback = json.loads(flat.stdout)["mass_model"]
    np.testing.assert_allclose(fallback["nut"], 0.0, atol=1e-9)
    assert fallback["vein_vertices"] == 0
    bad = runner.invoke(app, ["simulate", "--mesh", str(disk), "--mass-model", "lead", *common])
    assert bad.exit_code == 2 and "unknown mass model 'lead'" in bad.output


def test_bench_lbm_prints_one_json_object(taichi_cpu: str) -> None:
    payload = cli_json("bench lbm --grid 28 --steps 5 --repeats 1 --batch 2")
    for key in ("mlups", "ms_per_step", "grid", "batch", "bytes_per_cell"):
        assert key in payload
    assert payload["grid"] == 28 and payload["batch"] == 2 and payload["bytes_per_cell"] <= 64
    assert np.isfinite(payload["mlups"]) and payload["mlups"] > 0
    assert payload["steps_run"] == [5, 5] and payload["diverged"] == []


def test_bench_lbm_times_nested_levels_against_the_uniform_finest_lattice() -> None:
    payload = cli_json("bench lbm --grid 16 --steps 2 --repeats 1 --levels 2")
    assert payload["levels"] == 2 and payload["edges"] == [16, 18]
    assert payload["cell_updates_per_step"] == 16**3 + 2 * 16**3
    assert payload["uniform_finest_grid"] == 32
    assert payload["uniform_finest_cell_updates_per_step"] == 2 * 32**3
    for key in ("mlups", "uniform_finest_mlups", "time_ratio"):
        assert np.isfinite(payload[key]) and payload[key] > 0
    smaller = cli_json("bench lbm --grid 16 --steps 2 --repeats 1 --levels 2 --level-cells 6")
    assert smaller["edges"] == [16, 14] and smaller["cell_updates_per_step"] == 16**3 + 2 * 12**3
    runner = CliRunner()
    for extra, message in (
        ("--levels 2 --level-cells fit", "--level-cells fit needs a seed"),
        ("--level-cells 6", "--level-cells needs --levels 2 or more"),
        ("--levels 2 --level-cells 7", "level_cells must be even"),
    ):
        bad = runner.invoke(app, ["bench", "lbm", "--grid", "16", *extra.split()])
        assert bad.exit_code == 2 and message in bad.output, (extra, bad.output)


def test_bench_lbm_counts_the_steps_a_diverged_flight_really_ran(
    monkeypatch: pytest.MonkeyPatch, taichi_cpu: str
) -> None:
    """The second flight of the batch (pitched by 0.01 rad) is stopped at step 20 of 60:
    it is reported, and MLUPS counts 60 + 20 steps of lattice, not 2 × 60."""
    import shared.sim.simulator as simulator

    real_check = simulator.check_body

    def stop_the_pitched_one_at_20(*args: Any, **kwargs: Any) -> SimulationDiverged | None:
        rotation, step = args[2], args[4]
        if step >= 20 and rotation[0, 2] > 0.005:
            return SimulationDiverged("runaway", step, "forced by the test")
        return real_check(*args, **kwargs)

    monkeypatch.setattr(simulator, "check_body", stop_the_pitched_one_at_20)
    # 28³: the smallest lattice the bench's wing (10.6 cells from its centre) fits
    argv = ["bench", "lbm", "--grid", "28", "--steps", "60", "--repeats", "1", "--batch", "2"]
    result = runner.invoke(app, [*argv, "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["steps"] == 60 and payload["steps_run"] == [60, 20]
    assert [(d["flight"], d["step"], d["reason"]) for d in payload["diverged"]] == [
        (1, 20, "runaway")
    ]
    wall = payload["wall_seconds"][0]
    assert payload["mlups"] == pytest.approx(28**3 * 80 / wall / 1e6)
    assert payload["ms_per_step"] == pytest.approx(wall / 60 * 1e3)


def _reach_cells(
    library: str, weights: dict[str, float], spec: SimulationSpec, mode: str = "barycentric"
) -> float:
    """How far the shot seed reaches from its centre of mass under ``spec``'s mass model."""
    from shared.schemas import ShapeWeights
    from shared.shapes.library import load_library
    from shared.shapes.seed import shoot_seed
    from shared.sim.masses import mass_model

    seed = shoot_seed(load_library(library), ShapeWeights(weights=weights, mode=mode))
    return float(mass_model(seed.mesh, seed.nut, spec).radius / spec.dx)


def test_a_seed_that_does_not_fit_is_refused_with_both_sizes(
    tmp_path: Path, taichi_cpu: str
) -> None:
    """The built-in single wing reaches about 9 cells from its centre of mass; 12³ leaves 3.5."""
    out = tmp_path / "t.npz"
    argv = ["--library", "builtin", "--weights", "single_wing=1", "--grid", "12"]
    result = runner.invoke(app, ["simulate", *argv, "--steps", "5", "--out", str(out)])
    assert result.exit_code == 2 and not out.exists()
    reach = _reach_cells("builtin", {"single_wing": 1.0}, SimulationSpec(grid=12))
    assert reach > 3.5
    assert "does not fit" in result.stderr and f"{reach:.1f} cells" in result.stderr
    assert "12³" in result.stderr and "leaves 3.5" in result.stderr
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(2.0), mesh)  # 6 cells
    bench = ["bench", "lbm", "--mesh", str(mesh), "--grid", "12", "--steps", "5", "--json"]
    refused = runner.invoke(app, bench)
    assert refused.exit_code == 2 and refused.stdout == ""
    assert "does not fit" in refused.stderr and "6.0 cells" in refused.stderr


def test_a_valid_blend_too_big_for_41_cubed_is_refused(tmp_path: Path, seeds_dir: Path) -> None:
    """seed70=1,seed20=1 is a valid arbitrary point and reaches 21 cells (41³ leaves 17.5)."""
    natural = str(seeds_dir / "natural5000")
    argv = ["--library", natural, "--weights", "seed70=1,seed20=1", "--steps", "5"]
    result = runner.invoke(app, ["simulate", *argv, "--out", str(tmp_path / "t.npz")])
    assert result.exit_code == 2
    reach = _reach_cells(natural, {"seed70": 1.0, "seed20": 1.0}, SimulationSpec(), "arbitrary")
    assert reach > 17.5
    assert "does not fit" in result.stderr and f"{reach:.1f} cells" in result.stderr
    assert "41³" in result.stderr


def test_study_fidelity_keeps_a_row_for_a_seed_that_cannot_fly(tmp_path: Path) -> None:
    out = tmp_path / "fidelity"
    common = ["study", "fidelity", "--library", "builtin", "--grid", "12", "--steps", "20"]
    result = runner.invoke(app, [*common, "--seeds", "single_wing", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    (row,) = json.loads(result.stdout)["seeds"]
    assert row["key"] == "single_wing" and row["pattern"] == "infeasible"
    assert row["autorotates"] is False and "does not fit" in row["diverged"]
    stored_summary = json.loads((out / "summary.json").read_text())
    (stored,) = stored_summary["seeds"]
    assert stored["pattern"] == "infeasible"  # the file has the row too
    assert stored_summary["criteria"]["spin_rad_s"] == 10.0  # the thresholds it was read by
    typo = tmp_path / "typo"
    bad = runner.invoke(app, [*common, "--seeds", "single_wing,disk", "--out", str(typo)])
    assert bad.exit_code == 2 and "has no seed 'disk'" in bad.output
    assert not typo.exists()  # refused before anything flew


def test_study_fidelity_run_again_keeps_the_seeds_already_flown(tmp_path: Path) -> None:
    out = tmp_path / "fidelity"
    common = ["study", "fidelity", "--library", "builtin", "--grid", "24", "--out", str(out)]
    first = runner.invoke(app, [*common, "--steps", "20", "--seeds", "three_wings", "--json"])
    assert first.exit_code == 0, first.output
    (flown,) = json.loads(first.stdout)["seeds"]
    stamp = (out / "three_wings.npz").stat().st_mtime_ns
    more = ["--steps", "20", "--seeds", "three_wings,five_wings", "--json"]
    again = runner.invoke(app, [*common, *more])
    assert again.exit_code == 0, again.output
    kept, added = json.loads(again.stdout)["seeds"]
    assert kept == flown and added["key"] == "five_wings"
    assert "three_wings: kept from" in again.stderr
    assert (out / "three_wings.npz").stat().st_mtime_ns == stamp  # not flown twice
    assert [s["key"] for s in json.loads((out / "summary.json").read_text())["seeds"]] == [
        "three_wings",
        "five_wings",
    ]
    other = runner.invoke(app, [*common, "--steps", "30", "--seeds", "three_wings", "--json"])
    assert other.exit_code == 0, other.output
    assert "kept from" not in other.stderr  # another lattice: flown again
    assert (out / "three_wings.npz").stat().st_mtime_ns != stamp


def test_study_fidelity_flies_nested_levels_and_refuses_a_block_that_cannot_hold_a_seed(
    tmp_path: Path,
) -> None:
    common = ["study", "fidelity", "--library", "builtin", "--grid", "24", "--steps", "4"]
    argv = [*common, "--levels", "2", "--seeds", "five_wings", "--out", str(tmp_path / "a")]
    tight = runner.invoke(app, [*argv, "--json"])
    assert tight.exit_code == 0, tight.output
    (row,) = json.loads(tight.stdout)["seeds"]
    assert row["pattern"] == "infeasible" and "finest of 2 levels" in row["diverged"]
    roomy = runner.invoke(app, [*argv, "--level-cells", "16", "--json"])
    assert roomy.exit_code == 0, roomy.output
    payload = json.loads(roomy.stdout)
    assert payload["lattice"]["levels"] == 2 and payload["lattice"]["level_cells"] == 16
    assert payload["seeds"][0]["pattern"] != "infeasible"
    bad = runner.invoke(app, [*common, "--levels", "0", "--out", str(tmp_path / "b")])
    assert bad.exit_code == 2 and "levels" in bad.output


def test_simulate_fits_level_cells_to_the_seed_and_says_which(tmp_path: Path) -> None:
    """--level-cells fit: five_wings (5.5 cells from its centre of mass) flies the block of
    16 on 24³ and the JSON says so; paired_wings (8.3 cells, needs 22) fits no block of
    24³ (at most 18) and is refused with the numbers."""
    common = ["simulate", "--library", "builtin", "--grid", "24", "--steps", "2"]
    fit = ["--levels", "2", "--level-cells", "fit", "--out", str(tmp_path / "t.npz")]
    flown = runner.invoke(app, [*common, *fit, "--weights", "five_wings=1", "--json"])
    assert flown.exit_code == 0, flown.output
    payload = json.loads(flown.stdout)
    assert payload["level_cells"] == 16 and payload["level_cells_fit"] is True
    assert payload["diagnostics"]["level_cells"] == 16
    refused = runner.invoke(app, [*common, *fit, "--weights", "paired_wings=1"])
    assert refused.exit_code == 2, refused.output
    assert "at any level_cells" in refused.stderr and "at least 22" in refused.stderr
    assert "at most 18" in refused.stderr
    typo = runner.invoke(app, [*common, *fit[:2], "--level-cells", "fits", *fit[4:]])
    assert typo.exit_code == 2 and "an even number or fit" in typo.stderr, typo.output


def test_study_fidelity_fits_level_cells_to_each_seed_and_keeps_them_run_again(
    tmp_path: Path,
) -> None:
    """One spec, level_cells fit: each seed flies the fewest cells that hold it (its row
    says which), a seed no block holds gets an infeasible row, and a second run with the
    same spec keeps them all."""
    out = tmp_path / "fidelity"
    argv = ["study", "fidelity", "--library", "builtin", "--grid", "24", "--steps", "4"]
    argv += ["--levels", "2", "--level-cells", "fit", "--out", str(out), "--json"]
    argv += ["--seeds", "five_wings,three_wings,paired_wings"]
    first = runner.invoke(app, argv)
    assert first.exit_code == 0, first.output
    payload = json.loads(first.stdout)
    assert payload["lattice"]["level_cells"] == "fit"
    rows = {r["key"]: r for r in payload["seeds"]}
    assert rows["five_wings"]["level_cells"] == 16 and rows["three_wings"]["level_cells"] == 18
    assert rows["paired_wings"]["pattern"] == "infeasible"
    assert rows["paired_wings"]["level_cells"] is None
    assert "at least 22" in rows["paired_wings"]["diverged"]
    assert "level_cells 16" in first.stderr
    stamp = (out / "five_wings.npz").stat().st_mtime_ns
    again = runner.invoke(app, argv)
    assert again.exit_code == 0, again.output
    assert json.loads(again.stdout)["seeds"] == payload["seeds"]
    assert "five_wings: kept from" in again.stderr
    assert (out / "five_wings.npz").stat().st_mtime_ns == stamp


def test_simulate_flies_a_prototypes_masses_from_a_file(tmp_path: Path) -> None:
    mesh = tmp_path / "disk.ply"
    save_mesh(flat_disk(1.2), mesh)
    masses = tmp_path / "prototype.json"
    masses.write_text(json.dumps({"nut_mass": 1e-4, "leaf_density": 0.074}))
    common = ["simulate", "--mesh", str(mesh), "--steps", "10", "--grid", "15"]
    out = ["--out", str(tmp_path / "t.npz")]
    result = runner.invoke(app, [*common, *out, "--prototype", str(masses), "--json"])
    assert result.exit_code == 0, result.output
    model = json.loads(result.stdout)["mass_model"]
    scale = 3.0 * 0.005  # m per template unit at the default lattice
    leaf = 0.074 * flat_disk(1.2).area() * scale**2
    assert model["name"] == "prototype"
    assert model["mass"] == pytest.approx(1e-4 + leaf, rel=1e-6)  # the PLY keeps float32
    broken = tmp_path / "broken.json"
    broken.write_text("{nut_mass: 1")
    for extra, message in (
        (["--prototype", str(broken)], "not valid JSON"),
        (["--prototype", str(tmp_path / "none.json")], "--prototype"),
        (["--prototype", str(masses), "--mass-model", "shell"], "not 'shell'"),
        (["--mass-model", "prototype"], "needs prototype masses"),
    ):
        bad = runner.invoke(app, [*common, *out, *extra])
        assert bad.exit_code == 2 and message in bad.output, (extra, bad.output)
