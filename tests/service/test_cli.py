"""The service commands: token create and revoke, status, submit errors, run's refusals (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from cli import _assemble
from cli.apps import app
from shared.store import Store, tokens

_assemble()
runner = CliRunner()


@pytest.fixture
def env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    db = tmp_path / "cli.db"
    monkeypatch.setenv("SAMARA_DATABASE_URL", f"sqlite:///{db}")
    monkeypatch.setenv("SAMARA_DATA_DIR", str(tmp_path))
    return db


def test_token_create_prints_one_json_object_and_stores_a_hash(env: Path) -> None:
    result = runner.invoke(app, ["token", "create", "--owner", "ana", "--json"])
    assert result.exit_code == 0, result.output
    answer = json.loads(result.stdout)
    assert answer["owner"] == "ana" and answer["token"].startswith("smr_")
    store = Store(f"sqlite:///{env}")
    with store.reader() as s:
        assert tokens.verify_token(s, answer["token"]) == "ana"


def test_token_revoke_refuses_the_token_from_then_on(env: Path) -> None:
    from shared.errors import Unauthorized

    token = json.loads(runner.invoke(app, ["token", "create", "--json"]).stdout)["token"]
    revoked = runner.invoke(app, ["token", "revoke", token, "--json"])
    assert revoked.exit_code == 0, revoked.output
    assert json.loads(revoked.stdout) == {"revoked": token.split("_")[1]}
    store = Store(f"sqlite:///{env}")
    with store.reader() as s, pytest.raises(Unauthorized):
        tokens.verify_token(s, token)
    for bad, message in (("smr_000000000000", "not an API token"), ("0" * 12, "no API token")):
        result = runner.invoke(app, ["token", "revoke", bad])
        assert result.exit_code == 2 and message in result.stderr


def test_status_of_an_unknown_task_exits_2(env: Path) -> None:
    result = runner.invoke(app, ["status", "nope", "--json"])
    assert result.exit_code == 2 and "not found" in result.stderr
    listing = runner.invoke(app, ["status", "--json"])
    assert listing.exit_code == 0 and json.loads(listing.stdout)["total"] == 0


def test_bad_task_files_exit_2_with_a_message(env: Path, tmp_path: Path) -> None:
    missing = runner.invoke(app, ["run", str(tmp_path / "none.yaml")])
    assert missing.exit_code == 2 and "none.yaml" in missing.stderr
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    assert runner.invoke(app, ["run", str(tmp_path / "list.yaml")]).exit_code == 2
    (tmp_path / "bad.yaml").write_text("kind: levitate\nbases: [a]\n")
    refused = runner.invoke(
        app, ["submit", str(tmp_path / "bad.yaml"), "--api", "http://127.0.0.1:9", "--token", "t"]
    )
    assert refused.exit_code == 2 and "error:" in refused.stderr


def test_submit_to_an_unreachable_server_exits_2(env: Path, tmp_path: Path) -> None:
    (tmp_path / "t.yaml").write_text("kind: spin\nbases: [seed00]\n")
    result = runner.invoke(
        app,
        [
            "submit",
            str(tmp_path / "t.yaml"),
            "--api",
            "http://127.0.0.1:9",
            "--token",
            "t",
            "--json",
        ],
    )
    assert result.exit_code == 2 and result.stdout == "" and "cannot reach" in result.stderr


def test_a_run_whose_samples_all_fail_says_why(env: Path, tmp_path: Path) -> None:
    """Every design is too big for 12³: each sample is refused as infeasible, which is no
    failure of the task (max_failures 0 holds), and the console names the reason."""
    task = tmp_path / "too-small.yaml"
    task.write_text(
        "kind: spin\nlibrary: builtin\nbases: [single_wing, ribbon]\nmax_failures: 0\n"
        "simulation: {grid: 12, steps: 20, record_every: 10}\n"
        "optimizer: {kind: random, iterations: 2, probes: 2}\n"
    )
    result = runner.invoke(app, ["run", str(task), "--out", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["status"] == "done" and set(summary["samples"]) == {"failed"}
    failed = summary["samples"]["failed"]
    assert [r["samples"] for r in summary["no_loss_reasons"]] == [failed]
    assert "best loss None" in result.stdout
    assert f"no sample gave a loss ({failed})" in result.stdout
    assert f"{failed} × InfeasibleDesign: the seed does not fit the lattice" in result.stdout
