"""``samara bench optimizer``: one JSON object on stdout, clear refusals."""

from __future__ import annotations

from cli_support import cli_json
from typer.testing import CliRunner

from cli import _assemble
from cli.apps import app

_assemble()


def test_bench_prints_one_json_object() -> None:
    report = cli_json(
        "bench optimizer --budget 24 --seeds 2 --optimizers zerograds,zerograds_replay,random"
    )
    assert report["budget"] == 24 and report["seeds"] == 2
    for name in ("zerograds", "zerograds_replay", "random"):
        entry = report["optimizers"][name]
        q1, q3 = entry["iqr"]
        assert q1 <= entry["median"] <= q3
    assert report["replay_vs_plain"]["zerograds"]["runs_reaching"] >= 1


def test_bench_refuses_bad_budgets_and_names() -> None:
    for args, message in (
        (["--budget", "0"], "at least 6"),
        (["--seeds", "0"], "positive"),
        (["--optimizers", "sgd"], "unknown optimiser"),
    ):
        result = CliRunner().invoke(app, ["bench", "optimizer", *args, "--json"])
        assert result.exit_code == 2 and message in result.stderr and result.stdout == ""
