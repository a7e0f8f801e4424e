"""Service commands: run (embedded), serve, worker, submit, status, token create, bench queue."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import typer

from cli.apps import app, bench_app, token_app
from cli.output import command_errors, emit, progress, settings
from shared.errors import ConfigurationError, InvalidInput, NotFound, TooLarge, Unauthorized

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
        from services.catalog import LibraryCatalog
        from services.coordinator import Coordinator
        from services.executors import InlineExecutor
        from services.report import write_run_folder
        from services.shapes import ShapeService
        from services.submission import submit_task
        from shared.store import Store
        from shared.tasks.files import load_task_file

        cfg = settings()
        spec = load_task_file(task_file)  # the structure; the library and limits at submission
        store = Store.from_settings(cfg)
        catalog = LibraryCatalog(cfg.library_dirs)
        row = submit_task(store, cfg, catalog, LOCAL_OWNER, spec)
        with progress(f"task {row.id[:8]}", transient=as_json) as update:
            update(0, row.iterations)

            def on_iteration(task_row: Any) -> None:
                update(task_row.iteration, row.iterations, f"best {_loss_text(task_row.best_loss)}")

            coordinator = Coordinator(
                store,
                InlineExecutor(cfg, store, libraries=catalog.loaded),
                cfg,
                on_iteration=on_iteration,
            )
            final = coordinator.run_task(row.id)
            summary = write_run_folder(store, ShapeService(catalog), final.id, out)
        emit(summary, as_json, human=_human_summary(summary, out))
        if final.status != "done":
            raise typer.Exit(1)


def _loss_text(loss: float | None) -> str:
    return "–" if loss is None else f"{loss:.4g}"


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
    processes: int | None = typer.Option(
        None, "--processes", help="worker processes to run and supervise [default: the cores]"
    ),
    threads: int = typer.Option(1, "--threads", help="CPU threads of each job's simulation"),
    name: str | None = typer.Option(
        None, "--name", help="worker name (default host.pid.rand; with N processes name-0…)"
    ),
    burst: bool = typer.Option(False, "--burst", help="exit once the queues are empty"),
    taichi: bool = typer.Option(
        True,
        "--taichi/--no-taichi",
        help="ready the simulator at start (native kernels built, or Taichi initialised)",
    ),
) -> None:
    """Run RQ workers (one process per core by default): simulator warm, results stored."""
    with command_errors():
        import logging

        from shared.threads import available_cores
        from worker.process import connect_for_serving
        from worker.supervisor import WorkerOptions, run_pool, serve

        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
        cores = available_cores()
        n = cores if processes is None else processes
        if n < 1:
            raise InvalidInput(f"--processes must be at least 1, not {n}")
        if threads < 1:
            raise InvalidInput(f"--threads must be at least 1, not {threads}")
        if n * threads > cores:
            logging.getLogger("samara.worker").warning(
                "%d processes × %d threads on %d cores: jobs will take turns", n, threads, cores
            )
        if arch is not None and arch not in ("cpu", "cuda"):
            raise InvalidInput(f"--arch must be cpu or cuda, not {arch!r}")
        cfg = settings().model_copy(update={"cpu_threads": threads})
        wanted = [q for item in queues for q in item.split(",") if q]
        options = WorkerOptions(
            queues=wanted,
            arch=arch or ("cuda" if cfg.arch == "cuda" else "cpu"),
            burst=burst,
            taichi=taichi,
            name=name,
        )
        if n == 1:
            serve(cfg, options)
            return
        connect_for_serving(cfg, options.queues).close()  # refuse before any child starts
        if options.arch == "cuda" and taichi:
            from shared.sim.backends import select_backend

            select_backend(cfg.kernels, "cuda")  # no device: ConfigurationError, exit 2
        run_pool(cfg, options, processes=n)


def api_request(
    method: str,
    url: str,
    token: str | None,
    body: Any = None,
    *,
    content: bytes | None = None,
    params: dict[str, str] | None = None,
    timeout_s: float = 30,
) -> Any:
    """The JSON answer of a samara server; its refusals as samara errors (``body``: JSON to
    send, ``content``: raw bytes instead)."""
    import httpx

    headers = {"Authorization": f"Bearer {token}"} if token else {}
    if content is not None:
        headers["Content-Type"] = "application/octet-stream"
    try:
        response = httpx.request(
            method,
            url,
            json=body,
            content=content,
            params=params,
            headers=headers,
            timeout=timeout_s,
        )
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
        if response.status_code == 413:
            raise TooLarge(f"413: {message}")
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
        answer = api_request("POST", f"{api.rstrip('/')}/api/v1/tasks", token, data)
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
            answer = api_request("GET", f"{base}/{task_id}" if task_id else base, token)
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


@token_app.command("revoke")
def token_revoke(
    token: str = typer.Argument(..., help="the token, or its id (the part after smr_)"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Revoke an API token: requests that carry it are refused from now on."""
    with command_errors():
        from shared.store import Store, tokens

        token_id = tokens.token_id(token)
        store = Store.from_settings(settings())
        with store.session() as s:
            if not tokens.revoke_token(s, token_id):
                raise NotFound(f"no API token with id {token_id}")
        emit({"revoked": token_id}, as_json, human=f"revoked {token_id}")


@bench_app.command("queue")
def bench_queue_command(
    optimizer: str = typer.Option("zerograds", help="the task's optimiser"),
    iterations: int = typer.Option(20, min=1, help="iterations per run"),
    probes: int = typer.Option(5, min=1, help="probes per iteration (plus the centre)"),
    workers: int = typer.Option(2, min=1, help="worker processes"),
    runs: int = typer.Option(3, min=1, help="runs; medians are reported"),
    poll: float | None = typer.Option(
        None, min=0.0, help="coordinator poll interval, s [default: the configured poll_s]"
    ),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Coordinator + queue overhead of a design task with no-op jobs (needs Redis)."""
    with command_errors():
        from services.bench.service import bench_queue
        from shared.optim.registry import optimizer_class

        optimizer_class(optimizer)  # an unknown name: exit 2 before anything starts
        report = bench_queue(
            settings(),
            optimizer=optimizer,
            iterations=iterations,
            probes=probes,
            workers_n=workers,
            runs=runs,
            poll_s=poll,
        )
        emit(report, as_json)
        sys.stdout.flush()


@bench_app.command("pool")
def bench_pool_command(
    workers: int = typer.Option(2, min=1, help="worker processes of the pool"),
    samples: int = typer.Option(8, min=2, help="flights through the pool"),
    steps: int = typer.Option(2000, min=1, help="lattice steps of each flight"),
    grid: int = typer.Option(41, min=8, help="lattice edge in cells"),
    threads: int = typer.Option(1, min=1, help="CPU threads of each job"),
    as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
) -> None:
    """Real flights through `samara worker --processes N` against one worker (needs Redis
    and the natural library)."""
    with command_errors():
        from services.bench.service import bench_pool

        report = bench_pool(
            settings(),
            workers_n=workers,
            samples_n=samples,
            steps=steps,
            grid=grid,
            threads=threads,
        )
        emit(report, as_json)
        sys.stdout.flush()
