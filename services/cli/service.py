"""Service commands: run (embedded), serve, worker, submit, status, token create, bench queue."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import typer

from services.cli.apps import app, bench_app, token_app
from services.cli.output import command_errors, emit, settings
from shared.errors import ConfigurationError, InvalidInput, NotFound, Unauthorized

LOCAL_OWNER = "local"
"""Owner of the tasks ``samara run`` makes in the embedded store."""


def load_task_data(path: Path) -> dict[str, Any]:
    """A task file as TaskSpec JSON, checked for structure here (seed keys and limits are
    checked where the task is submitted: they depend on the server's library and settings)."""
    from shared.tasks.files import load_task_file

    return load_task_file(path).model_dump(mode="json")


@app.command("run")
def run_command(
    task_file: Path = typer.Argument(..., help="task YAML (a TaskSpec)"),
    out: Path = typer.Option(Path("out/run"), "--out", help="folder for the run's files"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Run a design task here (SQLite + inline executor) and write its results into OUT."""
    with command_errors():
        from rich.progress import Progress

        from services.catalog import LibraryCatalog
        from services.coordinator import Coordinator
        from services.executors import InlineExecutor
        from services.report import write_run_folder
        from services.shapes import ShapeService
        from services.submission import submit_task
        from shared.store import Store

        cfg = settings()
        data = load_task_data(task_file)
        store = Store.from_settings(cfg)
        catalog = LibraryCatalog(cfg.library_dirs)
        row = submit_task(store, cfg, catalog, LOCAL_OWNER, data)
        with Progress(console=_stderr_console(), transient=as_json) as progress:
            bar = progress.add_task(f"task {row.id[:8]}", total=row.iterations)

            def on_iteration(task_row: Any) -> None:
                progress.update(
                    bar,
                    completed=task_row.iteration,
                    description=f"task {row.id[:8]} best {_loss_text(task_row.best_loss)}",
                )

            coordinator = Coordinator(
                store, InlineExecutor(cfg, store), cfg, on_iteration=on_iteration
            )
            final = coordinator.run_task(row.id)
            summary = write_run_folder(store, ShapeService(catalog), final.id, out)
        emit(summary, as_json, human=_human_summary(summary, out))
        if final.status != "done":
            raise typer.Exit(1)


def _loss_text(loss: float | None) -> str:
    return "–" if loss is None else f"{loss:.4g}"


def _stderr_console() -> Any:
    from rich.console import Console

    return Console(stderr=True)


def _human_summary(summary: dict[str, Any], out: Path) -> str:
    lines = [
        f"task {summary['task_id']}: {summary['status']} after {summary['iterations']} iterations",
        f"best loss {summary['best_loss']}",
    ]
    reasons = summary["no_loss_reasons"]
    if reasons:
        total = sum(summary["samples"].get(k, 0) for k in ("diverged", "failed"))
        lead = "no sample gave a loss" if summary["best_loss"] is None else "samples without a loss"
        lines.append(f"{lead} ({total}); the most frequent reasons:")
        lines += [f"  {r['samples']} × {r['error']}" for r in reasons]
    if summary["error"]:
        lines.append(f"task error: {summary['error']}")
    lines.append(f"files in {out}:")
    lines += [f"  {name}: {path}" for name, path in summary["files"].items()]
    lines += [f"  (no {name}: {why})" for name, why in summary["missing"].items()]
    return "\n".join(lines)


@app.command("serve")
def serve_command(
    host: str | None = typer.Option(None, help="address to bind (default: settings.api_host)"),
    port: int | None = typer.Option(None, help="port (default: settings.api_port)"),
    executor: str | None = typer.Option(None, help="rq or inline (default: settings.executor)"),
    coordinator: bool = typer.Option(True, help="drive tasks in this process"),
) -> None:
    """Serve the REST API and the dashboard, with the coordinator."""
    with command_errors():
        import uvicorn

        from api.app import create_app

        cfg = settings()
        application = create_app(cfg, executor=executor, run_coordinator=coordinator)
        uvicorn.run(
            application, host=host or cfg.api_host, port=port or cfg.api_port, log_level="info"
        )


@app.command("worker")
def worker_command(
    queues: list[str] = typer.Option(["cpu"], "--queues", help="queues to serve: cpu, gpu"),
    arch: str | None = typer.Option(None, "--arch", help="Taichi arch: cpu or cuda"),
    name: str | None = typer.Option(None, "--name", help="worker name (default host.pid.rand)"),
    burst: bool = typer.Option(False, "--burst", help="exit once the queues are empty"),
    taichi: bool = typer.Option(
        True,
        "--taichi/--no-taichi",
        help="ready the simulator at start (native kernels built, or Taichi initialised)",
    ),
) -> None:
    """Run an RQ worker: simulator warm, results written into the store."""
    with command_errors():
        import logging

        from worker.process import run_worker

        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
        cfg = settings()
        wanted = [q for item in queues for q in item.split(",") if q]
        if arch is not None and arch not in ("cpu", "cuda"):
            raise InvalidInput(f"--arch must be cpu or cuda, not {arch!r}")
        run_worker(
            cfg,
            queues=wanted,
            arch=arch or ("cuda" if cfg.arch == "cuda" else "cpu"),
            name=name,
            burst=burst,
            taichi=taichi,
        )


def _http(method: str, url: str, token: str | None, body: Any = None) -> Any:
    import httpx

    headers = {"Authorization": f"Bearer {token}"} if token else {}
    try:
        response = httpx.request(method, url, json=body, headers=headers, timeout=30)
    except httpx.HTTPError as exc:
        raise ConfigurationError(f"cannot reach {url}: {exc}") from None
    if response.status_code >= 400:
        try:
            detail = response.json().get("detail")
        except ValueError:
            detail = response.text
        message = detail if isinstance(detail, str) else json.dumps(detail)
        if response.status_code == 401:
            raise Unauthorized(message)
        if response.status_code == 404:
            raise NotFound(message)
        raise InvalidInput(f"{response.status_code}: {message}")
    return response.json()


@app.command("submit")
def submit_command(
    task_file: Path = typer.Argument(..., help="task YAML (a TaskSpec)"),
    api: str = typer.Option(..., "--api", help="base URL of a samara server"),
    token: str = typer.Option(..., "--token", envvar="SAMARA_TOKEN", help="API token"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Submit a task to a samara server."""
    with command_errors():
        data = load_task_data(task_file)
        answer = _http("POST", f"{api.rstrip('/')}/api/v1/tasks", token, data)
        emit({"task_id": answer["task_id"], "status": answer["status"]}, as_json)


@app.command("status")
def status_command(
    task_id: str | None = typer.Argument(None, help="a task id (default: list the tasks)"),
    api: str | None = typer.Option(None, "--api", help="a samara server (default: local store)"),
    token: str | None = typer.Option(None, "--token", envvar="SAMARA_TOKEN", help="API token"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """A task's status (or the list of tasks), from a server or from the local store."""
    with command_errors():
        if api is not None:
            base = f"{api.rstrip('/')}/api/v1/tasks"
            answer = _http("GET", f"{base}/{task_id}" if task_id else base, token)
        else:
            answer = _local_status(task_id)
        if task_id is None:
            human = (
                "\n".join(
                    f"{t['id']}  {t['status']:<9}  {t['iteration']}/{t['iterations']}  {t['name']}"
                    for t in answer["items"]
                )
                or "no tasks"
            )
        else:
            human = None
            answer = {k: v for k, v in answer.items() if k != "spec"} if not as_json else answer
        emit(answer, as_json, human=human)


def _local_status(task_id: str | None) -> dict[str, Any]:
    from api.schemas import TaskPublic
    from shared.store import Store, samples, tasks

    store = Store.from_settings(settings())
    with store.reader() as s:
        if task_id is not None:
            row = tasks.get_task(s, task_id)
            return TaskPublic.from_row(row, samples.status_counts(s, task_id)).model_dump()
        rows, total = tasks.list_tasks(s, LOCAL_OWNER, limit=100)
    return {"items": [TaskPublic.from_row(r).model_dump() for r in rows], "total": total}


@token_app.command("create")
def token_create(
    owner: str = typer.Option("default", "--owner", help="whose tasks the token reaches"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Create an API token (shown once; only its hash is stored)."""
    with command_errors():
        from shared.store import Store, tokens

        if not owner.strip() or len(owner) > 200:
            raise InvalidInput("--owner must be 1 to 200 characters")
        store = Store.from_settings(settings())
        with store.session() as s:
            token = tokens.create_token(s, owner)
        emit({"token": token, "owner": owner}, as_json, human=token)


@bench_app.command("queue")
def bench_queue_command(
    jobs: int = typer.Option(300, min=10, help="no-op jobs per run"),
    workers: int = typer.Option(2, min=1, help="worker processes"),
    runs: int = typer.Option(3, min=1, help="runs; medians are reported"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Coordinator + queue overhead per job and throughput, with no-op jobs (needs Redis)."""
    with command_errors():
        from services.bench_queue import bench_queue

        report = bench_queue(settings(), jobs=jobs, workers_n=workers, runs=runs)
        emit(report, as_json)
        sys.stdout.flush()
