"""``samara study paper EXPERIMENT --robustness``: the two arms' tasks, the comparison on
made-up flights through a fake backend, the reduced 9.3 task file, and a tiny comparison end
to end (its samples' launches, a restart, a folder of another budget)."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from services.paper.evaluation import Flight, reflight_alphas, study_designs
from services.paper.experiments import PAPER_TASKS, get_experiment, study_task
from services.paper.robustness import (
    DESIGN_LABELS,
    EXPECTATION,
    NOMINAL,
    arm_tasks,
    nominal_task,
    robustness_designs,
    robustness_table,
    run_robustness,
)
from services.paper.runner import TaskOutcome
from shared.errors import InvalidInput
from shared.evaluations import TaskEvaluation
from shared.schemas import SampleSpec, ShapeWeights, TaskSpec
from shared.shapes.library import BUILTIN_DIR
from shared.tasks import alpha_for, nominal_alpha

TINY_TASK = """\
name: tiny-robustness
kind: distance
library: builtin
bases: [single_wing, ribbon]
mode: arbitrary
weight_sum_max: 3
initial_weights: {single_wing: 1, ribbon: 0}
alpha:
  euler: {low: [-0.3, -0.3, -0.3], high: [0.3, 0.3, 0.3]}
  velocity: {low: [1.0, 0.0, 0.0], high: [1.0, 0.0, 0.0]}
simulation: {grid: 17, dx: 0.015, cells_per_unit: 1.0, steps: 40, record_every: 10}
optimizer: {kind: zerograds, iterations: ITERATIONS, probes: 1, surrogate_steps: 10}
"""


def _tiny(tmp_path: Path, iterations: int = 2) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY_TASK.replace("ITERATIONS", str(iterations)))
    return path


def _spec(tmp_path: Path) -> TaskSpec:
    return study_task(get_experiment("distance"), _tiny(tmp_path))


# -- the arms -------------------------------------------------------------------------------


def test_the_nominal_arm_is_the_same_task_with_alpha_fixed(tmp_path: Path) -> None:
    spec = _spec(tmp_path)
    tasks = arm_tasks(spec)
    assert tasks[EXPECTATION] == spec
    nominal = tasks[NOMINAL]
    assert nominal == nominal_task(spec)
    assert nominal.optimizer.deterministic and not spec.optimizer.deterministic
    assert nominal.name == "tiny-robustness-nominal"
    # the budget, the seed, the bases, the start and p(α) itself are the task's
    same = {"name", "optimizer"}
    assert nominal.model_dump(exclude=same) == spec.model_dump(exclude=same)
    assert nominal.optimizer.model_dump(exclude={"deterministic"}) == spec.optimizer.model_dump(
        exclude={"deterministic"}
    )
    # so the evaluation's fresh α are the same whichever arm's spec draws them
    assert reflight_alphas(nominal, 12) == reflight_alphas(spec, 12)


def test_nothing_to_compare_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput, match="launches from one α"):
        arm_tasks(study_task(get_experiment("boomerang")))
    with pytest.raises(InvalidInput, match="fixes α already"):
        arm_tasks(nominal_task(_spec(tmp_path)))


# -- the comparison on made-up flights ------------------------------------------------------


EXPECTED_W = ShapeWeights(weights={"single_wing": 0.6, "ribbon": 0.4}, mode="arbitrary")
NOMINAL_W = ShapeWeights(weights={"single_wing": 0.9, "ribbon": 0.7}, mode="arbitrary")


class FakeBackend:
    """A backend whose task recommends given weights and whose flights' losses are made up:
    each design has a fixed loss per launch (by the design's weights and the launch's yaw)."""

    def __init__(self, designs: dict[str, ShapeWeights], losses: dict[str, Any]) -> None:
        self.designs = designs
        self.losses = losses
        self.tasks: list[TaskSpec] = []
        self.flown: list[SampleSpec] = []
        self.told: dict[str, TaskEvaluation] = {}

    def run_task(self, spec: TaskSpec) -> TaskOutcome:
        self.tasks.append(spec)
        return TaskOutcome(
            task_id=spec.name,
            status="done",
            iterations=spec.optimizer.iterations,
            best_weights=self.designs[spec.name],
            best_loss=-1.0,
            error=None,
            samples={"done": 4},
        )

    def fly(self, specs: list[SampleSpec]) -> dict[str, Flight]:
        self.flown += specs
        return {
            x.sample_id: Flight("done", self.losses[x.weights.model_dump_json()](x)) for x in specs
        }

    def publish(self, task_id: str, evaluation: TaskEvaluation) -> None:
        self.told[task_id] = evaluation


def _backend(spec: TaskSpec) -> FakeBackend:
    """The nominal design is good at a level launch and falls off as the launch tilts; the
    expectation design is a little worse level and steady; the bases and the start lie
    between."""

    def tilt(x: SampleSpec) -> float:
        return float(np.abs(x.alpha.euler).sum())

    by_weights = {
        EXPECTED_W.model_dump_json(): lambda x: -1.0 + 0.1 * tilt(x),
        NOMINAL_W.model_dump_json(): lambda x: -1.1 + 2.0 * tilt(x),
    }
    for design in study_designs(spec, None):
        by_weights[design.weights.model_dump_json()] = lambda x: -0.5 + 0.5 * tilt(x)
    designs = {spec.name: EXPECTED_W, nominal_task(spec).name: NOMINAL_W}
    return FakeBackend(designs, by_weights)


def test_each_arm_optimises_its_task_and_every_design_flies_the_same_alphas(
    tmp_path: Path,
) -> None:
    spec = _spec(tmp_path)
    backend = _backend(spec)
    report, outcomes, designs, flights = run_robustness(
        get_experiment("distance"), spec, {EXPECTATION: backend, NOMINAL: backend}, reflights=6
    )
    assert backend.tasks == [spec, nominal_task(spec)]
    assert set(outcomes) == {EXPECTATION, NOMINAL}
    # start (= single_wing), two bases, two designs: four distinct shapes × 6 α
    alphas = reflight_alphas(spec, 6)
    assert len(backend.flown) == 4 * 6 == report["reflight_samples"]
    for design in designs:
        mine = [x for x in backend.flown if x.sample_id.startswith(f"reflight-{design.key}-")]
        assert [x.alpha for x in mine] == alphas, design.label
    assert [d.label for d in designs] == [
        "start",
        "base:single_wing",
        "base:ribbon",
        "optimised",
        "optimised-nominal",
    ]
    assert report["arms"][NOMINAL]["alpha"] == "fixed at the nominal launch"
    assert report["arms"][EXPECTATION]["weights"] == EXPECTED_W.coefficients()
    assert report["nominal_alpha"] == nominal_alpha(alpha_for(spec)).model_dump(mode="json")
    assert report["reflight_alphas"] == [a.model_dump(mode="json") for a in alphas]
    assert set(flights) == {x.sample_id for x in backend.flown}


def test_the_design_that_holds_up_under_p_alpha_is_called_better(tmp_path: Path) -> None:
    spec = _spec(tmp_path)
    backend = _backend(spec)
    report, *_ = run_robustness(
        get_experiment("distance"), spec, {EXPECTATION: backend, NOMINAL: backend}, reflights=12
    )
    ev, compared = report["evaluation"], report["comparison"]
    alphas = reflight_alphas(spec, 12)
    tilts = np.array([np.abs(a.euler).sum() for a in alphas])
    expected = -1.0 + 0.1 * tilts
    nominal = -1.1 + 2.0 * tilts
    assert ev["designs"]["optimised"]["per_launch"] == pytest.approx(list(expected))
    assert ev["designs"]["optimised-nominal"]["per_launch"] == pytest.approx(list(nominal))
    head = compared["expectation_vs_nominal"]
    assert head["pairs"] == 12
    assert head["mean_difference"] == pytest.approx(float(np.mean(expected - nominal)))
    assert head["ci95"][1] < 0 and head["verdict"] == "better"
    assert report["holds_up_better"] == EXPECTATION
    # both designs against the one best base of the evaluation (the bases fly alike here)
    assert compared["best_base"] == ev["best_base"] == report["best_base"]
    assert compared[EXPECTATION]["verdict"] == "better"
    assert compared[NOMINAL]["mean_difference"] == pytest.approx(
        float(np.mean(nominal - (-0.5 + 0.5 * tilts)))
    )
    assert compared[EXPECTATION]["start"]["pairs"] == 12
    # each arm's task is told its own design's evaluation, as the dashboard shows it
    for arm, name in ((EXPECTATION, spec.name), (NOMINAL, nominal_task(spec).name)):
        told = backend.told[name]
        labels = [d.label for d in told.designs]
        assert labels == ["start", "base:single_wing", "base:ribbon", "optimised"]
        mean = told.designs[-1].mean
        assert mean == pytest.approx(ev["designs"][DESIGN_LABELS[arm]]["mean"])
        assert told.comparison is not None and told.comparison.verdict == compared[arm]["verdict"]
    # the overview of docs/results.md reads the verdicts from the study's study.json
    from services.doc_tables import render

    (tmp_path / "study.json").write_text(json.dumps({**report, "column": "samara"}))
    (tmp_path / "task.yaml").write_text("optimizer: {iterations: 100}\n")
    entry = {
        "title": "9.3",
        "task_file": "task.yaml",
        "studies": [{"path": "study.json", "anchor": "a"}],
    }
    (tmp_path / "index.json").write_text(json.dumps({"experiments": [entry]}))
    row = render("paper-overview", tmp_path / "index.json", tmp_path).splitlines()[2]
    assert "| 2 of 100 iterations per arm, 12 of 12 re-flights, task `tiny-robustness` |" in row
    assert "| with p(α) vs nominal: **better**, −" in row
    text = robustness_table({**report, "column": "samara"})
    assert "optimised with p(α) vs optimised at the nominal launch, paired over 12" in text
    assert text.splitlines()[-2].endswith(": BETTER")
    low, high = head["ci95_difference"]
    assert text.splitlines()[-1] == (
        "holds up better under p(α): optimised with p(α); loss with p(α) − nominal: "
        f"{head['mean_difference']:+.4g} a launch (95 % interval {low:+.4g} to {high:+.4g})"
    )


def test_a_failed_arm_leaves_its_comparisons_empty(tmp_path: Path) -> None:
    spec = _spec(tmp_path)
    backend = _backend(spec)
    backend.designs[nominal_task(spec).name] = None  # type: ignore[assignment]
    report, _, designs, _ = run_robustness(
        get_experiment("distance"), spec, {EXPECTATION: backend, NOMINAL: backend}, reflights=3
    )
    assert "optimised-nominal" not in [d.label for d in designs]
    assert report["comparison"][NOMINAL] is None
    assert report["comparison"]["expectation_vs_nominal"] is None
    assert report["holds_up_better"] is None
    assert report["comparison"][EXPECTATION] is not None
    assert robustness_designs(spec, {}) == study_designs(spec, None)


# -- the reduced 9.3 task -------------------------------------------------------------------


def test_the_reduced_task_keeps_the_throw_and_the_spread_of_9_3() -> None:
    distance = get_experiment("distance")
    full = study_task(distance)
    reduced = study_task(distance, PAPER_TASKS / "distance-robustness.yaml")
    assert reduced.kind == "distance" and reduced.library == full.library
    assert set(reduced.bases) < set(full.bases)
    assert reduced.alpha == full.alpha  # the throw along +x, the Euler spread
    assert reduced.weight_sum_max == full.weight_sum_max and reduced.mode == full.mode
    assert reduced.initial_weights == {b: full.initial_weights[b] for b in reduced.bases}  # type: ignore[index]
    a, b = reduced.simulation, full.simulation
    assert a is not None and b is not None
    # the same flight, box and seed on a coarser lattice: 0.8 s, 0.2 m, 12.5 mm a unit,
    # and the same lattice velocities (the throw's Mach number)
    assert a.steps * a.dt == pytest.approx(b.steps * b.dt)
    assert (a.grid - 1) * a.dx == pytest.approx((b.grid - 1) * b.dx)
    assert a.dx * a.cells_per_unit == pytest.approx(b.dx * b.cells_per_unit)
    assert a.dt / a.dx == pytest.approx(b.dt / b.dx)
    assert a.steps % a.record_every == 0
    assert a.record_every * a.dt == pytest.approx(b.record_every * b.dt)  # the same samples
    assert reduced.optimizer.iterations < full.optimizer.iterations
    arm_tasks(reduced)  # there is something to compare


# -- end to end -----------------------------------------------------------------------------


def _cli(*args: str) -> Any:
    from cli import _assemble
    from cli.apps import app

    _assemble()
    return CliRunner().invoke(app, ["study", "paper", *args])


def test_robustness_refuses_what_it_cannot_compare(tmp_path: Path) -> None:
    out = str(tmp_path / "r")
    for args, message in (
        (["boomerang"], "launches from one α"),
        (["distance", "--validate", "2"], "--validate is not part of --robustness"),
    ):
        result = _cli(*args, "--robustness", "--out", out, "--json")
        assert result.exit_code == 2, (args, result.output)
        assert message in result.stderr and result.stdout == ""
    assert not (tmp_path / "r").exists()


@pytest.mark.skipif(
    not (BUILTIN_DIR / "momenta.npz").exists(), reason="the built-in library is not built yet"
)
@pytest.mark.slow
def test_tiny_robustness_comparison_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "r"
    task = _tiny(tmp_path)
    args = ("distance", "--robustness", "--task", str(task), "--reflights", "3", "--out", str(out))
    result = _cli(*args, "--json")
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert report["study"] == "robustness" and report["status"] == "done"
    assert report["column"] == "samara" and report["reflights"] == 3
    assert {r["samples"] for r in report["arms"].values()} == {4}  # 2 iterations × 2
    spec = study_task(get_experiment("distance"), task)
    nominal = nominal_alpha(alpha_for(spec)).model_dump(mode="json")
    with sqlite3.connect(out / "study.db") as con:
        tasks = dict(con.execute("SELECT name, id FROM tasks").fetchall())
        assert set(tasks) == {"tiny-robustness", "tiny-robustness-nominal"}

        def launches(task_name: str) -> list[Any]:
            rows = con.execute("SELECT spec FROM samples WHERE task_id = ?", (tasks[task_name],))
            return [json.loads(r[0])["alpha"] for r in rows]

        # the nominal arm flew every sample at the centre of p(α); the other arm did not
        assert launches("tiny-robustness-nominal") == [nominal] * 4
        assert nominal not in launches("tiny-robustness")
        reflown = con.execute("SELECT id, spec FROM samples WHERE id LIKE 'reflight-%'").fetchall()
        kept = {t: json.loads(e) for t, e in con.execute("SELECT name, evaluation FROM tasks")}
    # every re-flight j of every design flew the evaluation's α_j
    alphas = [a.model_dump(mode="json") for a in reflight_alphas(spec, 3)]
    assert reflown and len(reflown) % 3 == 0
    for sample_id, payload in reflown:
        assert json.loads(payload)["alpha"] == alphas[int(sample_id.rsplit("-", 1)[1])]
    ev = report["evaluation"]
    for label in ("start", "optimised", "optimised-nominal"):
        assert ev["designs"][label]["flights"] == 3
    head = report["comparison"]["expectation_vs_nominal"]
    assert head["verdict"] in ("better", "worse", "not distinguishable")
    assert kept["tiny-robustness-nominal"]["comparison"]["reference"] == f"base:{ev['best_base']}"
    for name in ("loss_curve_expectation", "loss_curve_nominal", "launch_losses", "shapes"):
        assert Path(report["files"][name]).is_file(), name
    table = (out / "robustness.txt").read_text()
    assert "optimised with p(α) vs optimised at the nominal launch, paired over" in table
    assert json.loads((out / "study.json").read_text())["evaluation"] == ev
    # started again, it flies nothing and reports the same
    again = _cli(*args, "--json")
    assert again.exit_code == 0, again.output
    assert json.loads(again.stdout)["evaluation"] == ev
    with sqlite3.connect(out / "study.db") as con:
        assert con.execute("SELECT count(*) FROM samples").fetchone()[0] == 8 + len(reflown)
    # the folder holds this comparison: another budget is refused, not started beside it
    other = _cli(*args, "--budget", "3", "--json")
    assert other.exit_code == 2 and "another task" in other.stderr


def test_on_a_pool_each_arm_keeps_its_ids_and_both_are_told_their_evaluation(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The comparison against an in-process server (no-op jobs, the stub catalog's seeds
    ``a`` and ``b``), its HTTP calls routed to it; started again, it follows the same jobs."""
    from fastapi.testclient import TestClient
    from service_support import StubCatalog, bearer, inline_api_settings

    import cli.paper as paper
    import cli.service
    from api.app import create_app
    from shared.errors import Conflict, InvalidInput
    from shared.store import Store

    settings = inline_api_settings(tmp_path / "server")
    store = Store.from_settings(settings)
    store.migrate()
    headers = bearer(store, "ana")
    app = create_app(
        settings, store=store, executor="inline", catalog=StubCatalog(), run_coordinator=True
    )

    def through_client(client: TestClient) -> Any:
        def request(method: str, url: str, token: str | None, body: Any = None, **_: Any) -> Any:
            response = client.request(
                method, url.split("testserver", 1)[1], json=body, headers=headers
            )
            if response.status_code == 409:
                raise Conflict(response.text)
            if response.status_code >= 400:
                raise InvalidInput(f"{response.status_code}: {response.text}")
            return response.json()

        return request

    monkeypatch.setattr(paper.PoolStudy.__init__, "__defaults__", (0.02,))
    task = tmp_path / "pool.yaml"
    task.write_text(
        TINY_TASK.replace("ITERATIONS", "2")
        .replace("[single_wing, ribbon]", "[a, b]")
        .replace("{single_wing: 1, ribbon: 0}", "{a: 1, b: 0}")
    )
    out = tmp_path / "r"
    args = ("distance", "--robustness", "--task", str(task), "--reflights", "3")
    args += ("--api", "http://testserver", "--token", "t", "--out", str(out), "--json")
    with TestClient(app) as client:
        monkeypatch.setattr(cli.service, "api_request", through_client(client))
        result = _cli(*args)
        assert result.exit_code == 0, result.output
        report = json.loads(result.stdout)
        again = json.loads(_cli(*args).stdout)
        kept = {
            row["name"]: client.get(f"/api/v1/tasks/{row['id']}", headers=headers).json()
            for row in client.get("/api/v1/tasks", headers=headers).json()["items"]
        }
    assert report["machinery"] == "pool at http://testserver"
    state = {
        arm: json.loads((out / arm / "pool.json").read_text()) for arm in ("expectation", "nominal")
    }
    assert state["expectation"]["task_id"] == report["arms"]["expectation"]["task_id"]
    assert state["nominal"]["spec"]["optimizer"]["deterministic"] is True
    # the re-flights are the expectation arm's: the start, a, b and the two designs × 3 α
    assert len(state["expectation"]["simulations"]) == report["reflight_samples"]
    assert state["nominal"]["simulations"] == {}
    assert set(kept) == {"tiny-robustness", "tiny-robustness-nominal"}
    for name, arm in (("tiny-robustness", "expectation"), ("tiny-robustness-nominal", "nominal")):
        told = kept[name]["evaluation"]
        assert told["designs"][-1]["label"] == "optimised"
        assert (
            told["designs"][-1]["mean"]
            == report["evaluation"]["designs"][DESIGN_LABELS[arm]]["mean"]
        )
    # started again, the same tasks and re-flights: nothing submitted twice
    assert again["arms"] == report["arms"] and again["evaluation"] == report["evaluation"]
    assert json.loads((out / "expectation" / "pool.json").read_text()) == state["expectation"]
