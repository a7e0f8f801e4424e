"""``samara study paper EXPERIMENT``: one of the paper's experiments, run and evaluated.

The design task of ``examples/paper/EXPERIMENT.yaml`` runs through the job machinery,
embedded (a SQLite store in ``--out``, the coordinator and the inline executor) or, with
``--api``, on a pool; then the paper's evaluation protocol flies the start, every base and
the optimised design under the same fresh α (``services.paper``). Started again on the same
``--out`` after a kill, it continues from what its store (or, on a pool, ``pool.json``) holds.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import typer

from cli.apps import study_app
from cli.output import command_errors, emit, settings
from shared.errors import Conflict, InvalidInput, SamaraError
from shared.schemas import FINAL_SAMPLE_STATUSES, FINAL_TASK_STATUSES, SampleSpec, TaskSpec

POOL_STATE = "pool.json"
"""What a study on a pool remembers in its folder: the task's id and the re-flights' ids."""

POOL_POLL_S = 5.0
"""How often a study on a pool asks how its task and re-flights stand."""


def recommendation(loss: float | None) -> str:
    """A progress line's loss: the optimiser's current recommendation (ZeroGrads' centre, at
    its latest evaluation), which may rise between iterations, unlike a best-so-far."""
    return "no loss yet" if loss is None else f"recommended design's loss {loss:.4g}"


class PoolStudy:
    """A study's jobs on a samara server: the task submitted to it, the re-flights as
    one-off simulations, every id kept in ``pool.json`` so that a restart finds them."""

    def __init__(self, api: str, token: str, out: Path, poll_s: float = POOL_POLL_S) -> None:
        self.base = f"{api.rstrip('/')}/api/v1"
        self.token = token
        self.path = out / POOL_STATE
        self.poll_s = poll_s
        self.state: dict[str, Any] = (
            json.loads(self.path.read_text()) if self.path.is_file() else {"simulations": {}}
        )

    def _http(self, method: str, route: str, body: Any = None) -> Any:
        from cli.service import api_request

        return api_request(method, f"{self.base}{route}", self.token, body)

    def _save(self) -> None:
        self.path.write_text(json.dumps(self.state, indent=1))

    def run_task(self, spec: TaskSpec) -> Any:
        from services.paper.runner import HistoryPoint, TaskOutcome, as_current
        from shared.schemas import ShapeWeights

        wanted = spec.model_dump(mode="json")
        task_id = self.state.get("task_id")
        if task_id is None:
            task_id = self._http("POST", "/tasks", wanted)["task_id"]
            self.state.update(task_id=task_id, spec=wanted)
            self._save()
        elif as_current(self.state.get("spec")) != wanted:
            raise Conflict(
                "the study folder follows a pool task of another spec: give another --out"
            )
        seen = -1
        while True:
            row = self._http("GET", f"/tasks/{task_id}")
            if row["iteration"] != seen:
                seen = row["iteration"]
                typer.echo(
                    f"task {task_id[:8]}: {row['status']}, iteration {seen}/{row['iterations']}, "
                    f"{recommendation(row['best_loss'])}",
                    err=True,
                )
            if row["status"] in FINAL_TASK_STATUSES:
                break
            time.sleep(self.poll_s)
        history = []
        for point in self._http("GET", f"/tasks/{task_id}/history")["iterations"]:
            history.append(HistoryPoint(point["iteration"], "center", point["center_loss"]))
            history += [HistoryPoint(point["iteration"], "probe", x) for x in point["probe_losses"]]
        weights = row.get("best_weights")
        return TaskOutcome(
            task_id=task_id,
            status=row["status"],
            iterations=row["iteration"],
            best_weights=ShapeWeights.model_validate(weights) if weights else None,
            best_loss=row["best_loss"],
            error=row["error"],
            samples=dict(row.get("samples") or {}),
            history=history,
        )

    def fly(self, specs: list[SampleSpec]) -> dict[str, Any]:
        from services.paper.evaluation import Flight

        sims: dict[str, str] = self.state.setdefault("simulations", {})
        for x in specs:
            if x.sample_id not in sims:
                body = {
                    "library": x.library,
                    "weights": x.weights.model_dump(mode="json"),
                    "alpha": x.alpha.model_dump(mode="json"),
                    "simulation": x.simulation.model_dump(mode="json"),
                    "loss": x.loss.model_dump(mode="json"),
                }
                sims[x.sample_id] = self._http("POST", "/simulations", body)["id"]
                self._save()
        out: dict[str, Any] = {}
        while True:
            for x in specs:
                if x.sample_id in out:
                    continue
                row = self._http("GET", f"/simulations/{sims[x.sample_id]}")
                if row["status"] in FINAL_SAMPLE_STATUSES:
                    trajectory = None
                    if row["status"] == "done":
                        route = f"/simulations/{sims[x.sample_id]}/trajectory"
                        trajectory = self._http("GET", route)["trajectory"]
                    out[x.sample_id] = Flight(row["status"], row["loss"], row["error"], trajectory)
            if len(out) == len(specs):
                return out
            typer.echo(f"re-flights: {len(out)}/{len(specs)} final", err=True)
            time.sleep(self.poll_s)

    def publish(self, task_id: str, evaluation: Any) -> None:
        # the study's own report is the record: a server that keeps no evaluation (an
        # older one) is told so on stderr and the study goes on to write it
        try:
            self._http("PUT", f"/tasks/{task_id}/evaluation", evaluation.model_dump(mode="json"))
        except SamaraError as exc:
            typer.echo(f"the server did not keep the evaluation: {exc}", err=True)

    def shape(self, library: str, weights: Any) -> Any:
        import numpy as np

        body = {"library": library, "weights": weights.model_dump(mode="json")}
        mesh = self._http("POST", "/shapes/preview", body)
        return SimpleNamespace(vertices=np.array(mesh["vertices"]), faces=np.array(mesh["faces"]))

    def close(self) -> None:
        pass


def runner_for(config: Any, processes: int = 0) -> Any:
    # The studies' JobRunner, on the study's own store.
    from services.study import JobRunner

    return lambda store: JobRunner(config, store=store, processes=processes)


def _files(report: dict[str, Any]) -> list[str]:
    lines = [f"files in {report['out']}:"]
    lines += [f"  {name}: {path}" for name, path in report["files"].items()]
    lines += [f"  (no {name}: {why})" for name, why in report["missing"].items()]
    return lines


def _human(report: dict[str, Any]) -> str:
    from services.paper.report import evaluation_table

    lines = [
        f"task {report['task_id']}: {report['status']} after {report['iterations']} iterations, "
        f"{report['samples']} samples",
        evaluation_table(report),
    ]
    return "\n".join(lines + _files(report))


def _human_robustness(report: dict[str, Any]) -> str:
    from services.paper.robustness import robustness_table

    lines = [
        f"{arm} arm, task {row['task_id']}: {row['status']} after {row['iterations']} "
        f"iterations, {row['samples']} samples (α {row['alpha']})"
        for arm, row in report["arms"].items()
    ]
    lines.append(robustness_table(report))
    return "\n".join(lines + _files(report))


@dataclass(frozen=True)
class StudyRequest:
    """What ``samara study paper`` was asked to run, as its entry point settled it."""

    experiment: Any
    spec: TaskSpec
    folder: Path
    config: Any
    column: str
    api: str | None
    token: str | None
    reflights: int
    processes: int = 0
    """Worker processes of an embedded study's local pool; 0: its flights run in this
    process, one at a time."""

    def embedded(self, tasks: Sequence[TaskSpec] = ()) -> Any:
        """The study's own store in its folder, its flights run here or by the local pool."""
        from services.paper.runner import EmbeddedStudy

        return EmbeddedStudy(
            self.config,
            self.folder,
            runner_for(self.config, self.processes),
            self.on_iteration,
            tasks,
            processes=self.processes,
        )

    def progress(self, text: str) -> None:
        typer.echo(text, err=True)

    def on_iteration(self, row: Any) -> None:
        """A line on stderr for each iteration of an embedded study's task."""
        self.progress(
            f"{row.name}: iteration {row.iteration}/{row.iterations}, "
            f"{recommendation(row.best_loss)}"
        )

    def pool(self, folder: Path) -> PoolStudy:
        return PoolStudy(str(self.api), str(self.token), folder)

    def finish(
        self,
        report: dict[str, Any],
        files: dict[str, str],
        missing: dict[str, str],
        table: Callable[[dict[str, Any]], str],
    ) -> dict[str, Any]:
        """The report with what ran it, its folder and files, and its text ``table`` written
        to the folder (``robustness.txt`` for a robustness comparison, else
        ``reevaluation.txt``)."""
        report["column"] = self.column
        report["machinery"] = (
            f"pool at {self.api}"
            if self.api is not None
            else "embedded: SQLite store, inline executor"
            + (f", {self.processes} worker processes" if self.processes else "")
        )
        report["out"] = str(self.folder)
        name = "robustness.txt" if report.get("study") == "robustness" else "reevaluation.txt"
        (self.folder / name).write_text(table(report) + "\n")
        files["table"] = str(self.folder / name)
        report["files"], report["missing"] = files, missing
        return report


def _study_settings(processes: int) -> Any:
    """The settings, with the cores shared out among ``processes`` worker processes where
    SAMARA_CPU_THREADS does not say how many threads each flight takes."""
    config = settings()
    if processes == 1 or config.cpu_threads is not None:
        return config
    from shared.threads import available_cores

    return config.model_copy(update={"cpu_threads": max(1, available_cores() // processes)})


def _paper_study(
    request: StudyRequest, validate: int | None, validate_at: str | None = None
) -> dict[str, Any]:
    """The design task and the evaluation (and the validation), the figures and the table;
    the report."""
    from services.paper.figures import write_figures
    from services.paper.report import evaluation_table
    from services.paper.runner import run_study

    spec = request.spec
    backend: Any = request.pool(request.folder) if request.api is not None else request.embedded()
    try:
        report, outcome, designs, flights = run_study(
            request.experiment,
            spec,
            backend,
            reflights=request.reflights,
            validation=validate,
            validation_fidelity=validate_at,
            progress=request.progress,
        )
        files, missing = write_figures(
            spec,
            report,
            outcome.history,
            flights,
            designs,
            lambda w: backend.shape(spec.library, w),
            request.folder,
        )
    finally:
        backend.close()
    return request.finish(report, files, missing, evaluation_table)


def _robustness_study(request: StudyRequest) -> dict[str, Any]:
    """Sec. 9.3's comparison: the task optimised with its p(α) and at the nominal launch,
    both designs evaluated under the same fresh α; the figures and the table; the report.
    Embedded, both tasks and the re-flights share the folder's store; on a pool each arm
    keeps its ids in its own sub-folder (``expectation/``, ``nominal/``)."""
    from services.paper.figures import write_robustness_figures
    from services.paper.robustness import (
        ARMS,
        EXPECTATION,
        arm_tasks,
        robustness_table,
        run_robustness,
    )

    spec, folder = request.spec, request.folder
    backends: dict[str, Any] = {}
    if request.api is not None:
        for arm in ARMS:
            (folder / arm).mkdir(parents=True, exist_ok=True)
            backends[arm] = request.pool(folder / arm)
    else:
        backends = dict.fromkeys(ARMS, request.embedded(list(arm_tasks(spec).values())))
    try:
        report, outcomes, designs, flights = run_robustness(
            request.experiment,
            spec,
            backends,
            reflights=request.reflights,
            progress=request.progress,
        )
        files, missing = write_robustness_figures(
            report,
            {arm: outcome.history for arm, outcome in outcomes.items()},
            flights,
            designs,
            lambda w: backends[EXPECTATION].shape(spec.library, w),
            folder,
        )
    finally:
        for backend in {id(b): b for b in backends.values()}.values():
            backend.close()
    return request.finish(report, files, missing, robustness_table)


@study_app.command("paper")
def study_paper(
    experiment: str = typer.Argument(
        ..., help="descent, spin, distance, boomerang or fabrication (paper Sec. 9.1–9.5)"
    ),
    mode: str | None = typer.Option(
        None, "--mode", help="weight mode: barycentric or arbitrary [default: the task file's]"
    ),
    out: Path | None = typer.Option(
        None,
        "--out",
        help="the study's folder: store, figures, report [default: out/paper-NAME, "
        "out/paper-NAME-COLUMN outside the samara column, …-robustness with --robustness]",
    ),
    budget: int | None = typer.Option(
        None, "--budget", help="optimiser iterations [default: the task file's]"
    ),
    reflights: int = typer.Option(12, "--reflights", help="fresh α per design in the evaluation"),
    validate: int | None = typer.Option(
        None,
        "--validate",
        help="then fly the start, the best base and the optimised design again under the "
        "first K of those α on the validate fidelity (a 1.5× finer lattice, about 5× a flight)",
        metavar="K",
    ),
    validate_at: str | None = typer.Option(
        None,
        "--validate-at",
        help="the fidelity --validate flies: validate (the default), nested2 or nested3 "
        "(finer levels about the seed; shared.sim.fidelities)",
    ),
    robustness: bool = typer.Option(
        False,
        "--robustness",
        help="Sec. 9.3's comparison: optimise the task with its p(α) and again with α fixed "
        "at the nominal launch (the same budget), then fly both designs, the start and every "
        "base under the same fresh α from p(α) and compare them launch by launch",
    ),
    column: str | None = typer.Option(
        None,
        "--column",
        help="samara (the default flight) or reproduction (the paper's own configuration) "
        "[default: samara]",
    ),
    task_file: Path | None = typer.Option(
        None, "--task", help="a task file instead of examples/paper/EXPERIMENT.yaml"
    ),
    api: str | None = typer.Option(None, "--api", help="a samara server: run on its pool"),
    token: str | None = typer.Option(None, "--token", envvar="SAMARA_TOKEN", help="API token"),
    processes: int = typer.Option(
        1,
        "--processes",
        help="flights at once, each in a worker process of its own (embedded studies; "
        "SAMARA_CPU_THREADS threads each, or the cores shared out) [default: 1, in this "
        "process]",
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Run one of the paper's experiments and re-fly its designs under fresh α."""
    with command_errors():
        from services.paper.evaluation import check_evaluation
        from services.paper.experiments import (
            DEFAULT_COLUMN,
            get_column,
            get_experiment,
            study_task,
        )
        from services.paper.robustness import arm_tasks
        from services.paper.runner import study_lock

        started = time.perf_counter()
        chosen = get_experiment(experiment)
        configuration = get_column(column or DEFAULT_COLUMN)
        spec = study_task(chosen, task_file, mode=mode, budget=budget, column=configuration)
        check_evaluation(reflights, validate)
        if validate_at is not None:
            from shared.sim.fidelities import get_fidelity

            if validate is None:
                raise InvalidInput("--validate-at needs --validate K")
            get_fidelity(validate_at)  # an unknown name is refused before any folder exists
        if robustness:
            if validate is not None:
                raise InvalidInput("--validate is not part of --robustness")
            arm_tasks(spec)  # refused before any folder exists
        if api is not None and not token:
            raise InvalidInput("--api needs --token (or SAMARA_TOKEN)")
        if processes < 1:
            raise InvalidInput(f"--processes must be at least 1, not {processes}")
        if api is not None and processes > 1:
            raise InvalidInput("--processes is for embedded studies; a pool's workers fly --api's")
        suffix = "" if configuration.name == DEFAULT_COLUMN else f"-{configuration.name}"
        suffix += "-robustness" if robustness else ""
        folder = out if out is not None else Path("out") / f"paper-{chosen.name}{suffix}"
        request = StudyRequest(
            chosen,
            spec,
            folder,
            _study_settings(processes),
            configuration.name,
            api,
            token,
            reflights,
            0 if processes == 1 else processes,
        )
        with study_lock(folder):
            report = (
                _robustness_study(request)
                if robustness
                else _paper_study(request, validate, validate_at)
            )
            report["wall_seconds"] = time.perf_counter() - started
            (folder / "study.json").write_text(json.dumps(report, indent=2))
        emit(report, as_json, _human_robustness(report) if robustness else _human(report))
        if report["status"] != "done":
            raise typer.Exit(1)


@study_app.command("revalidate")
def study_revalidate(
    report_path: Path = typer.Argument(..., help="a finished study's study.json"),
    at: str = typer.Option(
        "nested2", "--at", help="the fidelity: validate, nested2 or nested3 (shared.sim.fidelities)"
    ),
    validate: int = typer.Option(
        12, "--validate", help="how many of the study's fresh α, the first K", metavar="K"
    ),
    task_file: Path | None = typer.Option(
        None, "--task", help="the task file the study ran [default: examples/paper/EXPERIMENT.yaml]"
    ),
    out: Path | None = typer.Option(
        None, "--out", help="the folder: store, study.json, table [default: out/revalidate-TASK-F]"
    ),
    processes: int = typer.Option(1, "--processes", help="flights at once (as study paper's)"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Fly a finished study's start, best base and optimised design again at another fidelity
    under the first K of its own fresh α: --validate for a study whose store is gone."""
    with command_errors():
        from services.paper.experiments import get_column, get_experiment, study_task
        from services.paper.report import evaluation_table
        from services.paper.revalidation import check_report, revalidate
        from services.paper.runner import study_lock
        from shared.sim.fidelities import get_fidelity

        try:
            report = json.loads(report_path.read_text())
        except (OSError, ValueError) as exc:
            raise InvalidInput(f"{report_path}: not a study's JSON ({exc})") from None
        if not isinstance(report, dict) or "experiment" not in report:
            raise InvalidInput(f"{report_path}: not a study's JSON (no experiment)")
        fidelity = get_fidelity(at).name
        if processes < 1:
            raise InvalidInput(f"--processes must be at least 1, not {processes}")
        experiment = get_experiment(report["experiment"])
        column = get_column(report.get("column") or "samara")
        spec = study_task(experiment, task_file, mode=report.get("mode"), column=column)
        check_report(report, spec, validate)  # refused before any folder exists
        folder = out or Path("out") / f"revalidate-{report['task']}-{fidelity}"
        config = _study_settings(processes)
        workers = 0 if processes == 1 else processes
        started = time.perf_counter()
        with study_lock(folder):
            from services.paper.runner import EmbeddedStudy

            backend = EmbeddedStudy(config, folder, runner_for(config, workers), processes=workers)
            try:
                checked = revalidate(
                    report,
                    spec,
                    backend,
                    validation=validate,
                    fidelity=fidelity,
                    progress=lambda text: typer.echo(text, err=True),
                )
            finally:
                backend.close()
            checked["validation"]["wall_seconds"] = time.perf_counter() - started
            checked["validation"]["from"] = str(report_path)
            (folder / "study.json").write_text(json.dumps(checked, indent=2))
            (folder / "reevaluation.txt").write_text(evaluation_table(checked) + "\n")
        emit(checked["validation"], as_json, evaluation_table(checked))
