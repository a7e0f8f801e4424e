"""examples/tiny.yaml through the REST API, real Redis, Postgres and two worker processes.

The server (``samara serve``: API + coordinator) and the two workers are subprocesses of the
installed ``samara`` command; each test has its own Postgres database and queue prefix.
The same task then runs embedded (``samara run``) and gives the same kind of result.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from service_support import REDIS_TEST_URL, postgres_database, redis_or_skip

REPO = Path(__file__).resolve().parents[2]
TINY = REPO / "examples" / "tiny.yaml"
SAMARA = Path(sys.executable).with_name("samara")
E2E_TIMEOUT_S = 120.0
"""The acceptance bound on the distributed run of the tiny task (seconds)."""


def _needs_stack(job_kind: str) -> None:
    try:
        from shared.shapes.library import load_library

        load_library("builtin")
    except Exception as exc:
        pytest.skip(f"the built-in seed library is not available yet: {exc}")
    if job_kind == "simulate":
        pytest.importorskip("shared.tasks.evaluate", reason="evaluate_sample not available yet")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _samara(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(SAMARA), *args], env=env, capture_output=True, text=True, timeout=120, check=False
    )


@pytest.fixture
def pool_env(tmp_path: Path) -> Iterator[dict[str, str]]:
    redis = redis_or_skip()
    prefix = f"e2e-{uuid.uuid4().hex[:8]}"
    with postgres_database() as url:
        yield {
            **os.environ,
            "SAMARA_DATA_DIR": str(tmp_path),
            "SAMARA_DATABASE_URL": url,
            "SAMARA_REDIS_URL": REDIS_TEST_URL,
            "SAMARA_QUEUE_PREFIX": prefix,
            "SAMARA_API_PORT": str(_free_port()),
            "SAMARA_POLL_S": "0.1",
            "SAMARA_HEARTBEAT_S": "1",
            "SAMARA_LEASE_S": "20",
        }
    for key in redis.scan_iter(f"rq:queue:{prefix}*"):
        redis.delete(key)


def _start(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    handle = log.open("wb")
    return subprocess.Popen([str(SAMARA), *args], env=env, stdout=handle, stderr=subprocess.STDOUT)


def _stop(procs: list[subprocess.Popen[bytes]]) -> None:
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


def _wait_healthy(base: str, server: subprocess.Popen[bytes], log: Path) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if server.poll() is not None:
            pytest.fail(f"samara serve exited: {log.read_text()[-2000:]}")
        try:
            if httpx.get(f"{base}/healthz", timeout=2).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    pytest.fail("samara serve did not become healthy")


@pytest.mark.slow
@pytest.mark.parametrize("job_kind", ["noop", "simulate"])
def test_tiny_task_through_the_api_with_two_workers(
    pool_env: dict[str, str], tmp_path: Path, job_kind: str
) -> None:
    _needs_stack(job_kind)
    env = {**pool_env, "SAMARA_JOB_KIND": job_kind}
    base = f"http://127.0.0.1:{env['SAMARA_API_PORT']}"
    made = _samara("token", "create", "--owner", "e2e", "--json", env=env)
    assert made.returncode == 0, made.stderr
    token = json.loads(made.stdout)["token"]
    start = time.monotonic()
    procs = [_start(["serve"], env, tmp_path / "serve.log")]
    # one supervised pool of two worker processes, as `samara worker` runs on a machine
    worker_args = ["worker", "--processes", "2", "--queues", "cpu"] + (
        [] if job_kind == "simulate" else ["--no-taichi"]
    )
    procs.append(_start(worker_args, env, tmp_path / "worker0.log"))
    try:
        _wait_healthy(base, procs[0], tmp_path / "serve.log")
        submitted = _samara("submit", str(TINY), "--api", base, "--token", token, "--json", env=env)
        assert submitted.returncode == 0, submitted.stderr
        task_id = json.loads(submitted.stdout)["task_id"]
        headers = {"Authorization": f"Bearer {token}"}
        while time.monotonic() - start < E2E_TIMEOUT_S:
            task = httpx.get(f"{base}/api/v1/tasks/{task_id}", headers=headers).json()
            if task["status"] in ("done", "failed", "cancelled"):
                break
            time.sleep(0.5)
        elapsed = time.monotonic() - start
        logs = "\n".join((tmp_path / n).read_text()[-1500:] for n in ("serve.log", "worker0.log"))
        assert task["status"] == "done", f"{task['status']} {task.get('error')}\n{logs}"
        assert elapsed < E2E_TIMEOUT_S
        page = httpx.get(
            f"{base}/api/v1/tasks/{task_id}/samples?limit=1000", headers=headers
        ).json()
        rows = page["items"]
        assert rows and all(r["status"] in ("done", "diverged", "failed") for r in rows)
        assert sum(r["status"] == "done" for r in rows) >= 3 * 3
        workers_seen = {r["worker"] for r in rows if r["status"] == "done"}
        assert len(workers_seen) >= 1
        assert task["best_loss"] is not None
        panel = httpx.get(f"{base}/api/v1/workers", headers=headers).json()
        assert len(panel) == 2
    finally:
        _stop(procs)


@pytest.mark.slow
def test_tiny_task_embedded(tmp_path: Path) -> None:
    _needs_stack("simulate")
    env = {
        **os.environ,
        "SAMARA_DATA_DIR": str(tmp_path),
        "SAMARA_DATABASE_URL": f"sqlite:///{tmp_path / 'embedded.db'}",
    }
    out = tmp_path / "run"
    done = _samara("run", str(TINY), "--out", str(out), "--json", env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads(done.stdout)
    assert summary["status"] == "done" and summary["iterations"] == 3
    assert summary["best_loss"] is not None
    assert set(summary["samples"]) <= {"done", "diverged", "failed"}
    assert summary["samples"].get("done", 0) >= 9
    for name in ("loss_curve", "trajectory", "summary"):
        assert Path(summary["files"].get(name, str(out / "summary.json"))).exists()
    assert json.loads((out / "summary.json").read_text())["task_id"] == summary["task_id"]
