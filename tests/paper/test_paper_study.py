"""``samara study paper``: the experiments' task files, the evaluation protocol, bad input,
a tiny study end to end, and a study killed with SIGKILL and started again."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from services.paper.evaluation import (
    Design,
    Flight,
    check_evaluation,
    evaluation,
    reflight_alphas,
    reflight_id,
    reflight_specs,
    study_designs,
    task_evaluation,
)
from services.paper.experiments import (
    EXPERIMENTS,
    PAPER_TASKS,
    get_column,
    get_experiment,
    study_task,
)
from services.paper.report import verdict_lines
from services.paper.runner import as_current
from shared.errors import InvalidInput, UnknownKey
from shared.optim.batch import spec_fingerprint
from shared.optim.space import WeightSpace
from shared.schemas import ShapeWeights, TaskSpec, WeightMode
from shared.shapes.library import BUILTIN_DIR

REPO = Path(__file__).resolve().parents[2]

needs_builtin = pytest.mark.skipif(
    not (BUILTIN_DIR / "momenta.npz").exists(), reason="the built-in library is not built yet"
)

TINY_TASK = """\
name: tiny-paper-spin
kind: spin
library: builtin
bases: [single_wing, ribbon]
mode: arbitrary
weight_sum_max: 3
initial_weights: {single_wing: 1, ribbon: 0}
simulation: {grid: 17, dx: 0.015, cells_per_unit: 1.0, steps: 40, record_every: 10}
optimizer: {kind: zerograds, iterations: ITERATIONS, probes: 1, surrogate_steps: 10}
"""


def _tiny(tmp_path: Path, iterations: int = 2) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_TASK.replace("ITERATIONS", str(iterations)))
    return path


def _cli(*args: str) -> object:
    from cli import _assemble
    from cli.apps import app

    _assemble()
    return CliRunner().invoke(app, ["study", "paper", *args])


# -- task files and the weight-sum cap ------------------------------------------------------


@pytest.mark.parametrize("name", list(EXPERIMENTS))
def test_every_experiment_has_its_task_file(name: str) -> None:
    experiment = get_experiment(name)
    spec = study_task(experiment)
    assert spec.kind == experiment.kind
    assert (PAPER_TASKS / f"{name}.yaml").is_file()
    # the start lies in the task's weight space
    space = WeightSpace(spec.bases, spec.mode, spec.weight_sum_max)
    assert space.contains(space.start(spec.initial_weights))


def test_paper_caps_of_the_weight_sum() -> None:
    caps = {n: study_task(get_experiment(n)).weight_sum_max for n in EXPERIMENTS}
    assert caps == {"descent": 2, "spin": 2, "distance": 3, "boomerang": 4, "fabrication": 3}


def test_study_task_overrides_and_refusals() -> None:
    spin = get_experiment("spin")
    assert study_task(spin, budget=3).optimizer.iterations == 3
    assert study_task(spin, mode="arbitrary").mode is WeightMode.arbitrary
    boomerang = study_task(get_experiment("boomerang"), mode="barycentric")
    assert boomerang.mode is WeightMode.barycentric and boomerang.weight_sum_max == 2
    with pytest.raises(InvalidInput, match="--budget must be at least 1"):
        study_task(spin, budget=0)
    with pytest.raises(InvalidInput, match="--mode must be"):
        study_task(spin, mode="convex")
    with pytest.raises(UnknownKey, match="known experiments: descent, spin"):
        get_experiment("glide")
    with pytest.raises(InvalidInput, match="needs kind 'spin'"):
        study_task(spin, REPO / "examples" / "descent-quick.yaml")


def test_the_reproduction_column_sets_the_public_codes_masses_and_nothing_else() -> None:
    spin = get_experiment("spin")
    samara = study_task(spin, column=get_column("samara"))
    reproduction = study_task(spin, column=get_column("reproduction"))
    # the samara column flies the steady loss, the reproduction column the paper's
    assert (samara.loss_form, reproduction.loss_form) == ("steady", "instant")
    assert study_task(spin).loss_form == "instant"  # the task file's own
    assert samara.model_dump(exclude={"loss_form"}) == study_task(spin).model_dump(
        exclude={"loss_form"}
    )
    assert reproduction.simulation is not None and samara.simulation is not None
    assert reproduction.simulation.mass_model == "paper"
    rest = reproduction.simulation.model_dump(exclude={"mass_model"})
    assert rest == samara.simulation.model_dump(exclude={"mass_model"})
    assert reproduction.model_dump(exclude={"simulation", "loss_form"}) == samara.model_dump(
        exclude={"simulation", "loss_form"}
    )
    # a task file without a simulation gets its kind's default, in the column's masses
    boomerang = study_task(get_experiment("boomerang"), column=get_column("reproduction"))
    assert boomerang.simulation is not None and boomerang.simulation.mass_model == "paper"
    with pytest.raises(UnknownKey, match="known columns: samara, reproduction"):
        get_column("paper")


def test_a_built_prototype_keeps_its_measured_masses_in_every_column() -> None:
    fabrication = get_experiment("fabrication")
    tasks = [study_task(fabrication, column=get_column(c)) for c in ("samara", "reproduction")]
    for task in tasks:
        assert task.simulation is not None and task.simulation.mass_model == "prototype"
        assert task.simulation.prototype is not None
        assert task.simulation.prototype.nut_mass == 8e-5
    assert tasks[0].model_dump(exclude={"loss_form"}) == tasks[1].model_dump(exclude={"loss_form"})


def test_a_spec_stored_by_an_earlier_version_is_found_again() -> None:
    wanted = study_task(get_experiment("spin")).model_dump(mode="json")
    older = json.loads(json.dumps(wanted))
    del older["simulation"]["mass_model"]  # a field added since: it takes its default
    assert as_current(older) == wanted
    assert as_current({"kind": "glide"}) is None


def test_weight_sum_cap_is_per_task() -> None:
    with pytest.raises(ValueError, match="sum to at most 2"):
        ShapeWeights(weights={"a": 1.0, "b": 1.0, "c": 0.5})
    wide = ShapeWeights(weights={"a": 1.0, "b": 1.0, "c": 0.5}, sum_max=3)
    assert wide.model_dump()["sum_max"] == 3
    # at the default the field is left out of dumps: stored weights read as before
    assert "sum_max" not in ShapeWeights(weights={"a": 1.0}).model_dump(mode="json")
    space = WeightSpace(["a", "b", "c", "d"], WeightMode.arbitrary, 3.0)
    x = space.project(np.array([1.0, 1.0, 1.0, 1.0]))
    assert abs(x.sum() - 3.0) < 1e-9 and space.weights(x).sum_max == 3
    assert not WeightSpace(["a", "b", "c", "d"], WeightMode.arbitrary).contains(x)
    rng = np.random.default_rng(0)
    points = space.sample_uniform(rng, 200)
    assert points.sum(axis=1).max() <= 3 + 1e-9 and points.sum(axis=1).max() > 2
    base = {"kind": "spin", "bases": ["a", "b"], "mode": "arbitrary"}
    # the default cap leaves the fingerprint of stored optimiser states as it was
    assert spec_fingerprint(TaskSpec.model_validate(base)) == spec_fingerprint(
        TaskSpec.model_validate({**base, "weight_sum_max": 2})
    )
    assert spec_fingerprint(TaskSpec.model_validate(base)) != spec_fingerprint(
        TaskSpec.model_validate({**base, "weight_sum_max": 3})
    )
    with pytest.raises(ValueError, match="arbitrary mode only"):
        TaskSpec.model_validate({**base, "mode": "barycentric", "weight_sum_max": 3})
    three = {**base, "bases": ["a", "b", "c"], "initial_weights": {"a": 1, "b": 1, "c": 0.5}}
    with pytest.raises(ValueError, match="sum to at most 2"):
        TaskSpec.model_validate(three)
    assert TaskSpec.model_validate({**three, "weight_sum_max": 3}).initial_weights


# -- the evaluation protocol ----------------------------------------------------------------


def test_reflights_are_seeded_apart_from_the_optimiser() -> None:
    spec = study_task(get_experiment("spin"))
    alphas = reflight_alphas(spec, 12)
    assert len(alphas) == 12 and len(set(alphas)) == 12
    assert reflight_alphas(spec, 12) == alphas  # seeded
    assert all(abs(a) <= 0.005 for alpha in alphas for a in alpha.euler)
    # the optimiser's first draws come from PCG64(seed) alone; the re-flights' do not
    from shared.tasks import alpha_for, sample_alpha

    rng = np.random.Generator(np.random.PCG64(spec.optimizer.seed))
    optimiser = [sample_alpha(alpha_for(spec), rng) for _ in range(12)]
    assert not set(optimiser) & set(alphas)
    # a fixed launch is flown once: every re-flight would be the same flight
    assert len(reflight_alphas(study_task(get_experiment("boomerang")), 12)) == 1
    with pytest.raises(InvalidInput, match="--reflights"):
        check_evaluation(0, None)
    with pytest.raises(InvalidInput, match="--validate takes 1 to 12"):
        check_evaluation(12, 0)
    check_evaluation(12, 12)


def test_designs_share_flights_and_alphas() -> None:
    spec = study_task(get_experiment("spin"))
    optimised = ShapeWeights(weights={"seed30": 0.7, "seed40": 0.3}, mode="barycentric")
    designs = study_designs(spec, optimised)
    assert [d.label for d in designs] == ["start", *[f"base:{b}" for b in spec.bases], "optimised"]
    alphas = reflight_alphas(spec, 3)
    specs = reflight_specs(spec, designs, alphas)
    # the start is seed30 alone: it shares the base's flights
    assert len(specs) == (len(spec.bases) + 1) * 3
    assert designs[0].key == designs[4].key
    by_design: dict[str, list[object]] = {}
    for x in specs:
        by_design.setdefault(x.sample_id.rsplit("-", 1)[0], []).append(x.alpha)
    assert all(a == alphas for a in by_design.values())  # the same α for every design


def _flights(designs: list[Design], losses: dict[str, list]) -> dict[str, Flight]:
    """Re-flights of the designs named in ``losses``: a loss, or None for a diverged one."""
    return {
        reflight_id(d, j): Flight(status="done" if x is not None else "diverged", loss=x)
        for d in designs
        if d.label in losses
        for j, x in enumerate(losses[d.label])
    }


def _start_two_bases_and_optimised() -> list[Design]:
    """The designs of a study with bases a and b, started at a alone."""
    w = ShapeWeights
    return [
        Design("start", w(weights={"a": 1.0}, mode="barycentric")),
        Design("base:a", w(weights={"a": 1.0}, mode="barycentric")),
        Design("base:b", w(weights={"b": 1.0}, mode="barycentric")),
        Design("optimised", w(weights={"a": 0.5, "b": 0.5}, mode="barycentric")),
    ]


def test_evaluation_picks_the_best_base_by_its_mean() -> None:
    designs = _start_two_bases_and_optimised()
    alphas = [None, None]  # only their number matters here
    losses = {"base:a": [-1.0, -3.0], "base:b": [-2.5, -2.5], "optimised": [-3.0, None]}
    ev = evaluation(designs, alphas, _flights(designs, losses))  # type: ignore[arg-type]
    assert ev["best_base"] == "b" and ev["best_base_loss"] == -2.5
    assert ev["start_loss"] == -2.0 and ev["spread"]["start"] == 1.0
    assert ev["optimised_loss"] == -3.0 and ev["designs"]["optimised"]["done"] == 1
    assert ev["relative_change"] == pytest.approx(-0.2)
    # one pair against b (the optimised lost the other launch): nothing to call
    assert ev["comparison"]["pairs"] == 1 and ev["comparison"]["lost"]["design"] == 1
    assert ev["comparison"]["verdict"] == "not distinguishable"


def test_the_evaluation_compares_the_optimised_design_launch_by_launch() -> None:
    designs = _start_two_bases_and_optimised()
    alphas = [None] * 4
    # the launches move every design alike (spreads 0.1); the optimised gains 0.05 on each
    losses = {
        "base:a": [1.0, 1.2, 1.1, 0.95],
        "base:b": [1.3, 1.5, 1.4, 1.25],
        "optimised": [0.95, 1.16, 1.05, 0.9],
    }
    ev = evaluation(designs, alphas, _flights(designs, losses))  # type: ignore[arg-type]
    c = ev["comparison"]
    assert c["best_base"] == "a" and c["pairs"] == 4 and c["verdict"] == "better"
    assert c["mean_difference"] == pytest.approx(-0.0475)
    assert c["ci95"][1] < 0 and c["p_value"] < 0.01
    assert c["start"]["verdict"] == "better"  # the start is a alone
    assert ev["designs"]["optimised"]["per_launch"] == losses["optimised"]
    lines = verdict_lines(c)
    assert lines[0].startswith("optimised vs the best base (a), paired over 4 launches: -4.5 %")
    assert lines[0].endswith(": BETTER")
    # what the study tells the task's server (the dashboard's evaluation panel)
    told = task_evaluation({"reflights": 4, "evaluation": ev})
    assert [d.label for d in told.designs] == ["start", "base:a", "base:b", "optimised"]
    assert told.comparison is not None and told.comparison.reference == "base:a"
    assert told.comparison.verdict == "better" and told.best_base == "a"
    assert told.against_start is not None and told.against_start.reference == "start"


def test_a_base_that_diverged_on_some_launches_is_not_the_best_base() -> None:
    w = ShapeWeights
    designs = [
        Design("start", w(weights={"a": 1.0}, mode="barycentric")),
        Design("base:a", w(weights={"a": 1.0}, mode="barycentric")),
        Design("base:b", w(weights={"b": 1.0}, mode="barycentric")),
    ]
    alphas = [None, None, None]
    # b is faster on the one launch it survived; a finished all three
    losses = {"base:a": [-2.0, -2.0, -2.0], "base:b": [-9.0, None, None]}
    ev = evaluation(designs, alphas, _flights(designs, losses))  # type: ignore[arg-type]
    assert ev["best_base"] == "a" and ev["best_base_complete"] is True
    assert ev["designs"]["base:b"]["complete"] is False and ev["designs"]["base:b"]["done"] == 1


# -- the command ----------------------------------------------------------------------------


def test_bad_input_exits_2_with_a_message(tmp_path: Path) -> None:
    out = str(tmp_path / "study")
    for args, message in (
        (["glide"], "unknown experiment 'glide'"),
        (["spin", "--budget", "0"], "--budget must be at least 1 iteration, not 0"),
        (["spin", "--reflights", "0"], "--reflights must be at least 1"),
        (["spin", "--mode", "convex"], "--mode must be barycentric or arbitrary"),
        (["spin", "--column", "paper"], "unknown column 'paper'"),
        (["spin", "--validate", "13"], "--validate takes 1 to 12 of the evaluation's α, not 13"),
        (["spin", "--validate-at", "nested2"], "--validate-at needs --validate K"),
        (["spin", "--validate", "2", "--validate-at", "fine"], "unknown fidelity 'fine'"),
        (["spin", "--api", "http://127.0.0.1:9"], "--api needs --token"),
        (["spin", "--api", "http://127.0.0.1:9", "--token", "t"], "cannot reach"),
        (["spin", "--processes", "0"], "--processes must be at least 1, not 0"),
        (
            ["spin", "--api", "http://127.0.0.1:9", "--token", "t", "--processes", "2"],
            "--processes is for embedded studies",
        ),
    ):
        result = _cli(*args, "--out", out, "--json")
        assert result.exit_code == 2, (args, result.output)  # type: ignore[attr-defined]
        assert message in result.stderr and result.stdout == ""  # type: ignore[attr-defined]


KEYS = {
    "start_loss",
    "best_base",
    "best_base_loss",
    "optimised_loss",
    "spread",
    "samples",
    "wall_seconds",
}


@needs_builtin
@pytest.mark.slow
def test_tiny_study_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "study"
    args = ("--task", str(_tiny(tmp_path)), "--reflights", "2", "--out", str(out), "--json")
    result = _cli("spin", *args)
    assert result.exit_code == 0, result.output  # type: ignore[attr-defined]
    report = json.loads(result.stdout)  # type: ignore[attr-defined]
    assert set(report) >= KEYS
    assert report["samples"] == 4 and report["reflights"] == 2
    assert report["best_base"] in ("single_wing", "ribbon")
    designs = report["evaluation"]["designs"]
    assert report["best_base_loss"] == min(designs[f"base:{b}"]["mean"] for b in report["bases"])
    assert set(report["spread"]) == {"start", "best_base", "optimised"}
    comparison = report["comparison"]
    assert comparison["best_base"] == report["best_base"] and comparison["pairs"] <= 2
    assert comparison["verdict"] in ("better", "worse", "not distinguishable")
    assert comparison == report["evaluation"]["comparison"]
    for name in ("loss_curve", "radar", "shapes", "trajectories", "table"):
        assert Path(report["files"][name]).is_file(), name
    assert json.loads((out / "study.json").read_text())["task_id"] == report["task_id"]
    # a second start on the finished study flies nothing again and reports the same table
    again = json.loads(_cli("spin", *args).stdout)  # type: ignore[attr-defined]
    assert again["task_id"] == report["task_id"] and again["evaluation"] == report["evaluation"]
    # --validate: the start, the best base and the optimised design on the finer lattice
    checked = json.loads(_cli("spin", *args, "--validate", "1").stdout)  # type: ignore[attr-defined]
    assert checked["evaluation"] == report["evaluation"]
    check = checked["validation"]
    assert check["fidelity"] == "validate" and check["lattice"]["grid"] == 25
    assert check["lattice"]["steps"] == 60 and check["reflights"] == 1
    fine = check["evaluation"]["designs"]
    assert set(fine) == {"start", f"base:{report['best_base']}", "optimised"}
    assert all(v["flights"] == 1 for v in fine.values())
    with sqlite3.connect(out / "study.db") as con:
        ids = [r[0] for r in con.execute("SELECT id FROM samples WHERE id LIKE 'validation-%'")]
    assert 1 <= len(ids) <= 3  # designs of the same shape share their flight
    table = (out / "reevaluation.txt").read_text()
    assert "validation at the 'validate' fidelity (25³, 60 steps)" in table
    assert f"column samara: {get_column('samara').description}" in table
    assert f"optimised vs the best base ({report['best_base']}), paired over" in table
    # --validate-at: the same designs at another fidelity, their flights tagged apart
    nested = json.loads(_cli("spin", *args, "--validate", "1", "--validate-at", "nested2").stdout)  # type: ignore[attr-defined]
    check = nested["validation"]
    assert check["fidelity"] == "nested2" and check["lattice"]["levels"] == 2
    assert set(check["evaluation"]["designs"]) == set(fine)
    with sqlite3.connect(out / "study.db") as con:
        tagged = [
            r[0] for r in con.execute("SELECT id FROM samples WHERE id LIKE 'validation-nested2-%'")
        ]
    assert 1 <= len(tagged) <= 3
    assert (
        "validation at the 'nested2' fidelity (17³ with 1 finer level, 40 steps)"
        in (out / "reevaluation.txt").read_text()
    )
    # the study told its store's task the evaluation (the dashboard's task page reads it)
    with sqlite3.connect(out / "study.db") as con:
        (kept,) = con.execute("SELECT evaluation FROM tasks").fetchone()
    assert json.loads(kept)["comparison"]["verdict"] == comparison["verdict"]


@needs_builtin
@pytest.mark.slow
def test_a_study_on_worker_processes_reports_what_one_process_does(tmp_path: Path) -> None:
    task = str(_tiny(tmp_path))
    reports = {}
    for processes in ("1", "2"):
        out = tmp_path / f"study-{processes}"
        result = _cli(
            "spin", "--task", task, "--reflights", "2", "--out", str(out), "--json",
            "--processes", processes,
        )  # fmt: skip
        assert result.exit_code == 0, result.output  # type: ignore[attr-defined]
        reports[processes] = json.loads(result.stdout)  # type: ignore[attr-defined]
        with sqlite3.connect(out / "study.db") as con:
            workers = {
                r[0] for r in con.execute("SELECT worker FROM samples WHERE task_id IS NOT NULL")
            }
        # a worker's name is host.pid.random: the design task's flights ran in this process
        # or, with --processes 2, in the pool's
        pids = {int(w.split(".")[-2]) for w in workers}
        assert (pids == {os.getpid()}) is (processes == "1"), (processes, workers)
    one, two = reports["1"], reports["2"]
    assert one["evaluation"] == two["evaluation"] and one["samples"] == two["samples"]


def _rows(db: Path) -> dict[str, tuple[str, float | None]]:
    with sqlite3.connect(db) as con:
        return {
            r[0]: (r[1], r[2]) for r in con.execute("SELECT id, status, finished_at FROM samples")
        }


@needs_builtin
@pytest.mark.slow
def test_study_killed_with_sigkill_continues_from_its_store(tmp_path: Path) -> None:
    out = tmp_path / "study"
    command = [
        sys.executable,
        "-m",
        "cli",
        "study",
        "paper",
        "spin",
        "--task",
        str(_tiny(tmp_path, iterations=3)),
        "--reflights",
        "2",
        "--out",
        str(out),
        "--json",
    ]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    first = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    db = out / "study.db"
    deadline = time.monotonic() + 300
    done_before: dict[str, float | None] = {}
    while time.monotonic() < deadline and first.poll() is None:
        try:
            rows = _rows(db)
        except sqlite3.Error:  # not created or mid-migration yet
            rows = {}
        done_before = {k: t for k, (status, t) in rows.items() if status == "done"}
        if len(done_before) >= 2:
            break
        time.sleep(0.1)
    assert first.poll() is None, "the study ended before it could be killed"
    first.send_signal(signal.SIGKILL)
    first.wait()
    done_before = {k: t for k, (status, t) in _rows(db).items() if status == "done"}
    assert done_before
    second = subprocess.run(command, env=env, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stderr
    report = json.loads(second.stdout)
    assert set(report) >= KEYS and report["samples"] == 6  # 3 iterations × (centre + probe)
    with sqlite3.connect(db) as con:
        assert con.execute("SELECT count(*) FROM tasks").fetchone()[0] == 1
    after = _rows(db)
    # the samples done before the kill were not flown again
    assert all(after[k] == ("done", t) for k, t in done_before.items())


@needs_builtin
@pytest.mark.slow
def test_a_reflight_cut_off_by_a_kill_is_flown_when_the_study_starts_again(
    tmp_path: Path,
) -> None:
    out = tmp_path / "study"
    args = ["--task", str(_tiny(tmp_path)), "--reflights", "2", "--out", str(out), "--json"]
    first = _cli("spin", *args)
    assert first.exit_code == 0, first.output  # type: ignore[attr-defined]
    # what a SIGKILL in the middle of a re-flight leaves: its row running, no result, and
    # the study's report not yet written
    db = out / "study.db"
    with sqlite3.connect(db) as con:
        (cut,) = con.execute(
            "SELECT id FROM samples WHERE id LIKE 'reflight-%' ORDER BY id LIMIT 1"
        ).fetchone()
        con.execute(
            "UPDATE samples SET status = 'running', loss = NULL, finished_at = NULL,"
            " trajectory = NULL WHERE id = ?",
            (cut,),
        )
    (out / "study.json").unlink()
    again = _cli("spin", *args)
    assert again.exit_code == 0, again.output  # type: ignore[attr-defined]
    status, finished = _rows(db)[cut]
    assert status == "done" and finished is not None
    with sqlite3.connect(db) as con:
        attempts, enqueues = con.execute(
            "SELECT attempts, enqueues FROM samples WHERE id = ?", (cut,)
        ).fetchone()
    # its first job died with the killed run and one more flew it. (The restarted task's
    # coordinator may give the row a job too, once it has waited past the sweep's grace; that
    # job is dropped with the coordinator's executor, unrun, and counts no attempt.)
    assert attempts == 2 and enqueues >= 2
    report = json.loads((out / "study.json").read_text())
    designs = report["evaluation"]["designs"]
    assert all(d["done"] == d["flights"] == 2 for d in designs.values())


@needs_builtin
def test_a_reflight_whose_job_was_lost_with_its_process_is_flown_again(tmp_path: Path) -> None:
    from services.executors import Job, Submission, job_id_for
    from services.study import JobRunner
    from shared.config import Settings
    from shared.schemas import InitialCondition, LossSpec, SampleSpec, SimulationSpec
    from shared.store import Store
    from shared.store.models import SampleRow

    store = Store(f"sqlite:///{tmp_path / 'study.db'}")
    store.migrate()
    runner = JobRunner(Settings(data_dir=tmp_path), store=store)
    flight = {"grid": 12, "dx": 0.02, "cells_per_unit": 1.0, "steps": 4, "record_every": 2}
    specs = [
        SampleSpec(
            sample_id=f"reflight-lost-{i}",
            role="study",
            weights=ShapeWeights(weights={"single_wing": 1.0}),
            alpha=InitialCondition(),
            simulation=SimulationSpec(**flight),
            loss=LossSpec(kind="descent"),
        )
        for i in range(2)
    ]
    submit = runner.executor.submit
    lost: list[str] = []

    def losing_one(jobs: list[Job]) -> list[Submission]:
        # the first job dies with its process: its row stays claimed under a live lease
        if not lost:
            first = jobs[0]
            lost.append(first.spec.sample_id)
            with store.session() as s:
                row = s.get(SampleRow, lost[0])
                assert row is not None
                row.status, row.worker, row.attempts = "running", "host.1.dead", 1
                row.lease_expires_at = time.time() + 3600
            gone = Submission(lost[0], job_id_for(lost[0], first.enqueue), "inline")
            return [gone, *submit(jobs[1:])]
        return submit(jobs)

    runner.executor.submit = losing_one  # type: ignore[method-assign]
    try:
        rows = runner.run(specs)
    finally:
        runner.close()
    assert lost and {r["status"] for r in rows.values()} == {"done"}, rows
    with store.reader() as s:
        again = s.get(SampleRow, lost[0])
        assert again is not None and again.attempts == 2 and again.enqueues == 2


@needs_builtin
@pytest.mark.slow
def test_a_study_validated_again_from_its_report_flies_what_validate_flew(
    tmp_path: Path,
) -> None:
    from cli import _assemble
    from cli.apps import app

    _assemble()
    task, study = _tiny(tmp_path), tmp_path / "study"
    args = ("--task", str(task), "--reflights", "2", "--out", str(study), "--json")
    own = json.loads(_cli("spin", *args, "--validate", "1").stdout)  # type: ignore[attr-defined]

    def revalidate(*extra: str) -> Any:
        return CliRunner().invoke(
            app, ["study", "revalidate", str(study / "study.json"), "--task", str(task), *extra]
        )

    # the store gone, the same designs under the same α at the same fidelity: the same losses
    (study / "study.db").unlink()
    again = revalidate(
        "--at", "validate", "--validate", "1", "--out", str(tmp_path / "v"), "--json"
    )
    assert again.exit_code == 0, again.output
    got = json.loads(again.stdout)
    assert got["fidelity"] == "validate" and got["lattice"] == own["validation"]["lattice"]
    mine = {k: v["losses"] for k, v in got["evaluation"]["designs"].items()}
    theirs = {k: v["losses"] for k, v in own["validation"]["evaluation"]["designs"].items()}
    assert mine == theirs
    kept = json.loads((tmp_path / "v" / "study.json").read_text())
    assert kept["evaluation"] == own["evaluation"] and kept["validation"]["from"].endswith(
        "study.json"
    )
    nested = revalidate(
        "--at", "nested2", "--validate", "2", "--out", str(tmp_path / "n"), "--json"
    )
    assert nested.exit_code == 0, nested.output
    check = json.loads(nested.stdout)
    assert check["lattice"]["levels"] == 2 and check["reflights"] == 2
    assert (
        "validation at the 'nested2' fidelity" in (tmp_path / "n" / "reevaluation.txt").read_text()
    )
    # bad input: a clear message and exit 2, no folder made
    other = json.loads((study / "study.json").read_text()) | {"task": "another-task"}
    (tmp_path / "other.json").write_text(json.dumps(other))
    (tmp_path / "junk.json").write_text("not json")
    for call, message in (
        (revalidate("--validate", "3"), "--validate takes 1 to 2 of the study's α, not 3"),
        (revalidate("--at", "fine"), "unknown fidelity 'fine'"),
        (
            CliRunner().invoke(app, ["study", "revalidate", str(tmp_path / "other.json"),
                                     "--task", str(task)]),
            "the study's task is 'another-task'",
        ),
        (
            CliRunner().invoke(app, ["study", "revalidate", str(tmp_path / "junk.json")]),
            "not a study's JSON",
        ),
    ):  # fmt: skip
        assert call.exit_code == 2 and message in call.stderr, call.output
    assert not (tmp_path / "out").exists()
