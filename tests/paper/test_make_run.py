"""``make run``: its two task files (the natural library's and the built-in one's), which of
them the Makefile flies, the whole command on a coarse lattice, and (marker ``long``) the
whole command as a newcomer runs it (both task files at once), with the claim it makes: the
optimised seed falls at least 15 % slower than the best base, the paired interval wholly
below zero."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from services.paper.experiments import get_column, get_experiment, study_task
from shared.schemas import WeightMode
from shared.shapes.library import BUILTIN_DIR
from shared.tasks.files import load_task_file

REPO = Path(__file__).resolve().parents[2]

TASKS = {"natural": "run.yaml", "builtin": "run-builtin.yaml"}
"""`make run`'s task file with ../shared/seeds present and with it absent."""

NATURAL_LIBRARY = REPO.parent / "shared" / "seeds" / "natural5000" / "momenta.npz"
"""The file whose presence makes the Makefile fly the natural task file."""

FIGURES = ("loss_curve", "radar", "shapes", "trajectories")
"""What `make run` draws in its folder besides the table and study.json."""

SETTLED_S = 0.49
"""Where the tail of `make run`'s flight starts at the earliest: from there the bases fall at
97.6-99.3 % of their descent over the tail of a 1 s flight (docs/results.md, "`make run`");
a tail from 0.28 s (a 0.4 s flight) lies under two settling times v_t/g and reads seeds
still gathering speed."""

GAIN = -0.15
"""The claim of `make run`: the optimised seed's loss at least 15 % below the best base's."""


@pytest.fixture(params=list(TASKS))
def variant(request: pytest.FixtureRequest) -> str:
    """Each of `make run`'s libraries; the natural one skips (fails under
    SAMARA_REQUIRE_SEEDS=1) without ../shared/seeds."""
    if request.param == "natural":
        request.getfixturevalue("seeds_dir")
    elif not (BUILTIN_DIR / "momenta.npz").exists():
        pytest.skip("the built-in library is not built yet")
    return str(request.param)


@pytest.mark.parametrize("name", TASKS.values())
def test_make_run_task_files_read_a_settled_descent(name: str) -> None:
    spec = study_task(
        get_experiment("descent"), REPO / "examples" / name, column=get_column("samara")
    )
    assert spec.simulation is not None and spec.simulation.grid == 41  # the default lattice
    assert spec.simulation.dx == 0.005 and spec.simulation.dt == 1e-4
    duration = spec.simulation.steps * spec.simulation.dt
    assert 0.7 * duration >= SETTLED_S - 1e-9  # the tail (its last 30 %): the settled fall
    assert spec.loss_form == "steady" and spec.mode is WeightMode.arbitrary
    assert spec.initial_weights is not None and spec.initial_weights[spec.bases[0]] == 1
    # the fewest probes that fit a gradient of the weights
    assert spec.optimizer.probes == len(spec.bases)


FLIGHT_STEPS_MAX = 18 * 7000
"""The most lattice steps on 41³ that `make run` may fly in all, task flights and
re-flights: what the timed runs of both task files fly (docs/results.md, "`make run`", its
time), so a task that flies more is slower than they were."""


def _makefile_default(name: str) -> str:
    """A variable's default (``NAME ?= value``) in the Makefile."""
    (value,) = re.findall(rf"^{name} \?= (.+)$", (REPO / "Makefile").read_text(), re.M)
    return value.strip()


@pytest.mark.parametrize("name", TASKS.values())
def test_make_run_flies_no_more_than_its_measured_budget(name: str) -> None:
    spec = study_task(
        get_experiment("descent"), REPO / "examples" / name, column=get_column("samara")
    )
    assert spec.simulation is not None and spec.initial_weights is not None
    reflights = int(_makefile_default("RUN_REFLIGHTS"))
    task_flights = spec.optimizer.iterations * (1 + spec.optimizer.probes)  # centre, probes
    # the evaluation re-flies each base and the optimised design; a start that is one base
    # alone is that base's flights
    starts_alone = sorted(spec.initial_weights.values()) == [0] * (len(spec.bases) - 1) + [1]
    designs = len(spec.bases) + 1 + (0 if starts_alone else 1)
    flights = task_flights + reflights * designs
    assert flights * spec.simulation.steps <= FLIGHT_STEPS_MAX


@pytest.mark.skipif(shutil.which("make") is None, reason="no make on this machine")
@pytest.mark.parametrize(("present", "variant"), [(True, "natural"), (False, "builtin")])
def test_make_run_flies_the_natural_library_only_where_it_lies_beside_the_checkout(
    tmp_path: Path, present: bool, variant: str
) -> None:
    checkout = tmp_path / "samara"
    checkout.mkdir()
    for name in ("Makefile", "pyproject.toml"):
        shutil.copy(REPO / name, checkout / name)
    if present:
        library = tmp_path / "shared" / "seeds" / "natural5000"
        library.mkdir(parents=True)
        (library / "momenta.npz").write_bytes(b"")
    plan = subprocess.run(
        ["make", "--dry-run", "run"], cwd=checkout, capture_output=True, text=True, check=True
    ).stdout
    (command,) = [line for line in plan.splitlines() if "study paper descent" in line]
    assert f"--task examples/{TASKS[variant]} " in command and "--out out/run" in command


SHORT_RUN = {"grid": 17, "dx": 0.015, "cells_per_unit": 1.0, "steps": 60, "record_every": 10}
"""`make run`'s task on a coarse lattice for a few steps: the whole command, in seconds."""


@pytest.mark.slow
def test_the_short_form_of_make_run_designs_evaluates_and_prints_the_verdicts(
    tmp_path: Path, variant: str
) -> None:
    from cli import _assemble
    from cli.apps import app

    spec = load_task_file(REPO / "examples" / TASKS[variant])
    data = spec.model_dump(mode="json")
    data["simulation"].update(SHORT_RUN)
    data["optimizer"].update(iterations=1, probes=1)
    data["optimizer"]["options"]["surrogate_steps"] = 10
    task = tmp_path / "task.yaml"
    task.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    _assemble()
    args = ["study", "paper", "descent", "--task", str(task), "--reflights", "2", "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    report = json.loads((out / "study.json").read_text())
    assert report["samples"] == 2  # the centre and its probe
    assert report["reflight_samples"] == 2 * (1 + len(spec.bases))  # the bases, the optimised
    assert report["comparison"]["verdict"].upper() in result.stdout
    assert f"optimised vs the best base ({report['best_base']})" in result.stdout
    for figure in FIGURES:
        assert (out / f"{figure}.png").is_file(), figure


@pytest.fixture(scope="module")
def started_make_runs(
    tmp_path_factory: pytest.TempPathFactory,
) -> Iterator[dict[str, tuple[subprocess.Popen[str], Path]]]:
    """`make run` with each task file, both started at once (a machine of the pool runs two
    flights at a time; here it costs each run only time), each in a folder of its own with
    its stdout and stderr; a test waits for its own. The natural one starts only where the
    library lies beside the checkout."""
    runs: dict[str, tuple[subprocess.Popen[str], Path]] = {}
    for variant, name in TASKS.items():
        if variant == "natural" and not NATURAL_LIBRARY.exists():
            continue
        folder = tmp_path_factory.mktemp(f"make-run-{variant}")
        with (folder / "stdout.txt").open("w") as out, (folder / "stderr.txt").open("w") as err:
            runs[variant] = (
                subprocess.Popen(
                    ["make", "run", f"RUN_TASK=examples/{name}", f"RUN_OUT={folder / 'run'}"],
                    cwd=REPO,
                    stdout=out,
                    stderr=err,
                    text=True,
                ),
                folder,
            )
    yield runs
    for process, _ in runs.values():
        if process.poll() is None:
            process.kill()
            process.wait()


@pytest.mark.long
def test_make_run_designs_a_seed_that_falls_at_least_15_percent_slower_than_the_best_base(
    variant: str, started_make_runs: dict[str, tuple[subprocess.Popen[str], Path]]
) -> None:
    """The whole `make run` (minutes: 18 flights of 0.7 s on 41³), each task file."""
    process, folder = started_make_runs[variant]
    process.wait()
    stdout = (folder / "stdout.txt").read_text()
    assert process.returncode == 0, (folder / "stderr.txt").read_text()[-4000:]
    out = folder / "run"
    report = json.loads((out / "study.json").read_text())
    assert report["status"] == "done" and report["task"] == Path(TASKS[variant]).stem
    comparison = report["comparison"]
    assert report["relative_change"] <= GAIN and comparison["relative_change"] <= GAIN
    assert comparison["ci95"][1] < 0 and comparison["verdict"] == "better"
    assert "BETTER" in stdout and "95 % interval" in stdout
    for figure in FIGURES:
        assert (out / f"{figure}.png").is_file(), figure
