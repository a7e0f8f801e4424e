"""``samara study optimizers``: the variants' tasks, bad input, and a tiny comparison."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from services.comparison import variant_task
from shared.errors import UnknownKey
from shared.schemas import TaskSpec
from shared.shapes.library import BUILTIN_DIR

TINY_TASK = """\
name: tiny-compare
kind: spin
library: builtin
bases: [single_wing, ribbon]
mode: arbitrary
initial_weights: {single_wing: 1, ribbon: 0}
simulation: {grid: 16, dx: 0.015, cells_per_unit: 1.0, steps: 40, record_every: 10}
optimizer: {kind: zerograds, iterations: 1, probes: 1, sigma: 0.2, surrogate_steps: 10}
"""


def _cli(*args: str) -> object:
    from cli import _assemble
    from cli.apps import app

    _assemble()
    return CliRunner().invoke(app, ["study", "optimizers", *args])


def _spec() -> TaskSpec:
    import yaml

    return TaskSpec.model_validate(yaml.safe_load(TINY_TASK))


def test_a_variant_keeps_the_budget_and_its_kinds_options() -> None:
    spec = _spec()
    replay = variant_task(spec, "zerograds_replay", 2)
    assert replay.optimizer.kind == "zerograds" and replay.optimizer.seed == 2
    assert replay.optimizer.options.replay is True  # type: ignore[attr-defined]
    assert replay.optimizer.options.sigma == 0.2  # type: ignore[attr-defined]
    cma = variant_task(spec, "cmaes", 0)
    assert cma.optimizer.kind == "cmaes"
    for other in (replay, cma):
        assert (other.optimizer.iterations, other.optimizer.probes) == (1, 1)
        assert other.bases == spec.bases and other.simulation == spec.simulation
    with pytest.raises(UnknownKey, match="zerograds_replay"):
        variant_task(spec, "adam", 0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--optimizers", "adam"], "unknown optimiser variant 'adam'"),
        (["--seeds", "a,b"], "--seeds"),
        (["--budget", "0"], "--budget"),
        (["--reflights", "0"], "--reflights"),
    ],
)
def test_bad_input_exits_2(tmp_path: Path, args: list[str], message: str) -> None:
    task = tmp_path / "tiny.yaml"
    task.write_text(TINY_TASK)
    result = _cli("--task", str(task), "--out", str(tmp_path / "c"), *args)
    assert result.exit_code == 2, result.output  # type: ignore[attr-defined]
    assert message in result.output  # type: ignore[attr-defined]


@pytest.mark.skipif(
    not (BUILTIN_DIR / "momenta.npz").exists(), reason="the built-in library is not built yet"
)
def test_a_tiny_comparison_reflies_every_runs_design_under_the_same_alphas(
    tmp_path: Path,
) -> None:
    task = tmp_path / "tiny.yaml"
    task.write_text(TINY_TASK)
    out = tmp_path / "c"
    args = ["--task", str(task), "--optimizers", "zerograds,random", "--seeds", "0,1"]
    result = _cli(*args, "--reflights", "2", "--out", str(out), "--json")
    assert result.exit_code == 0, result.output  # type: ignore[attr-defined]
    report = json.loads(result.stdout)  # type: ignore[attr-defined]
    assert set(report["optimizers"]) == {"zerograds", "random"}
    assert len(report["runs"]) == 4 and all(r["samples"] == 2 for r in report["runs"])
    # the tiny flights never diverge: every run's design is re-flown in full
    for run in report["runs"]:
        evaluated = run["evaluation"]
        assert evaluated["flights"] == 2 and evaluated["complete"], run
        assert evaluated["mean"] is not None
    for name, row in report["optimizers"].items():
        means = sorted(r["evaluation"]["mean"] for r in report["runs"] if r["optimizer"] == name)
        assert len(means) == 2 and row["runs_evaluated"] == 2
        assert row["best"] == means[0] and row["worst"] == means[-1]
    assert (out / "comparison.json").is_file() and (out / "comparison.txt").is_file()
    # started again, nothing is flown twice and the report is the same
    result = _cli(*args, "--reflights", "2", "--out", str(out), "--json")
    again = json.loads(result.stdout)  # type: ignore[attr-defined]

    def judged(r: dict) -> dict:
        return {k: {f: v for f, v in row.items() if f != "seconds"} for k, row in r.items()}

    assert judged(again["optimizers"]) == judged(report["optimizers"])
    assert [r["evaluation"] for r in again["runs"]] == [r["evaluation"] for r in report["runs"]]
