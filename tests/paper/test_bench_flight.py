"""``samara bench flight``: one flight of a task as its study flies it, timed."""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_support import cli_json
from typer.testing import CliRunner

from services.paper.evaluation import Design, reflight_alphas, reflight_specs, start_weights
from shared.shapes.library import BUILTIN_DIR
from shared.sim.simulator import RunOptions
from shared.tasks.evaluate import evaluate_sample
from shared.tasks.files import load_task_file

TASK = """\
name: tiny-bench
kind: distance
library: builtin
bases: [single_wing, ribbon]
mode: arbitrary
initial_weights: {single_wing: 0.5, ribbon: 0.5}
alpha:
  euler: {low: [-0.3, -0.3, -0.3], high: [0.3, 0.3, 0.3]}
  velocity: {low: [1.0, 0.0, 0.0], high: [1.0, 0.0, 0.0]}
simulation: {grid: 17, dx: 0.015, cells_per_unit: 1.0, steps: 40, record_every: 10}
optimizer: {kind: zerograds, iterations: 1, probes: 1}
"""


@pytest.mark.skipif(
    not (BUILTIN_DIR / "momenta.npz").exists(), reason="the built-in library is not built yet"
)
def test_the_timed_flight_is_the_evaluations_flight(tmp_path: Path) -> None:
    path = tmp_path / "task.yaml"
    path.write_text(TASK)
    report = cli_json("bench flight --launch 2 --task", str(path))
    assert report["status"] == "done" and report["design"] == "start"
    assert report["lattice"]["grid"] == 17 and report["lattice"]["steps"] == 40
    assert report["cpu_seconds"] > 0 and report["wall_seconds"] > 0
    assert len(report["load_average_before"]) == 3 and report["cores"] >= 1
    # the start under the evaluation's third fresh α, as the study's re-flight flies it
    spec = load_task_file(path)
    alphas = reflight_alphas(spec, 3)
    assert report["alpha"] == alphas[2].model_dump(mode="json")
    flight = reflight_specs(spec, [Design("start", start_weights(spec))], alphas)[2]
    threads = report["threads"]
    again = evaluate_sample(flight, options=RunOptions(threads=threads))
    assert again.loss == report["loss"]
    base = cli_json("bench flight --design ribbon --task", str(path))
    assert base["weights"] == {"ribbon": 1.0} and base["launch"] == 0


def test_a_design_that_is_not_the_tasks_is_refused(tmp_path: Path) -> None:
    from cli.apps import app

    path = tmp_path / "task.yaml"
    path.write_text(TASK)
    result = CliRunner().invoke(app, ["bench", "flight", "--task", str(path), "--design", "seed00"])
    assert result.exit_code == 2
    assert (
        "--design must be start or one of the task's bases (single_wing, ribbon)" in result.stderr
    )
