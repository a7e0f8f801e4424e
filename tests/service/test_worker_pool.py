"""``samara worker --processes N``: N supervised processes, a dead one replaced, SIGTERM drains,
bad flags refused before anything starts."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
from service_support import REDIS_TEST_URL, one_stored_sample, redis_or_skip

from shared.config import Settings
from shared.store import Store, workers

SAMARA = Path(sys.executable).with_name("samara")


def _env(tmp_path: Path, prefix: str) -> dict[str, str]:
    return {
        **os.environ,
        "SAMARA_DATA_DIR": str(tmp_path),
        "SAMARA_DATABASE_URL": f"sqlite:///{tmp_path / 'pool.db'}",
        "SAMARA_REDIS_URL": REDIS_TEST_URL,
        "SAMARA_QUEUE_PREFIX": prefix,
        "SAMARA_HEARTBEAT_S": "0.2",
    }


def _live_workers(store: Store, name: str) -> dict[str, int]:
    """Worker name -> pid of this pool's workers that report idle or busy."""
    with store.reader() as s:
        rows = workers.list_workers(s)
    return {
        r.name: int(r.pid)
        for r in rows
        if r.name.startswith(name) and r.state in ("idle", "busy") and r.pid is not None
    }


def _wait_for(predicate, timeout: float = 60.0):  # type: ignore[no-untyped-def]
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    pytest.fail("timed out")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.slow
def test_a_pool_replaces_a_killed_process_and_sigterm_drains_it(tmp_path: Path) -> None:
    redis_or_skip()
    prefix = f"wp-{uuid.uuid4().hex[:8]}"
    env = _env(tmp_path, prefix)
    store = Store(env["SAMARA_DATABASE_URL"])
    store.migrate()
    supervisor = subprocess.Popen(
        [str(SAMARA), "worker", "--processes", "2", "--no-taichi", "--name", prefix],
        env=env,
        stdout=(tmp_path / "pool.log").open("wb"),
        stderr=subprocess.STDOUT,
    )
    try:
        first = _wait_for(lambda: (w := _live_workers(store, prefix)) and len(w) == 2 and w)
        assert set(first) == {f"{prefix}-0", f"{prefix}-1"}
        assert supervisor.pid not in first.values()  # the jobs run in the children
        victim = first[f"{prefix}-1"]
        os.kill(victim, signal.SIGKILL)
        replaced = _wait_for(
            lambda: (
                (w := _live_workers(store, prefix)).get(f"{prefix}-1") not in (None, victim) and w
            )
        )
        assert replaced[f"{prefix}-0"] == first[f"{prefix}-0"]  # the other one kept running
        supervisor.send_signal(signal.SIGTERM)
        assert supervisor.wait(timeout=30) == 0
        assert not any(_alive(pid) for pid in replaced.values())
        with store.reader() as s:
            states = {r.name: r.state for r in workers.list_workers(s) if r.name in replaced}
        assert states == {name: "stopped" for name in replaced}
    finally:
        if supervisor.poll() is None:
            supervisor.kill()
        store.dispose()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--processes", "0"], "--processes must be at least 1"),
        (["--threads", "0"], "--threads must be at least 1"),
        (["--processes", "2", "--arch", "cuda"], "cuda"),
    ],
)
def test_bad_pool_flags_are_refused_before_anything_starts(
    tmp_path: Path, args: list[str], message: str
) -> None:
    redis_or_skip()
    env = _env(tmp_path, f"wp-{uuid.uuid4().hex[:8]}")
    done = subprocess.run(
        [str(SAMARA), "worker", *args], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and "Traceback" not in done.stderr


def test_more_threads_than_cores_is_a_warning(tmp_path: Path) -> None:
    redis_or_skip()
    env = _env(tmp_path, f"wp-{uuid.uuid4().hex[:8]}")
    cores = len(os.sched_getaffinity(0))
    # --queues nope stops the worker right after the flags are read (exit 2)
    args = ["--processes", "1", "--threads", str(cores + 1), "--queues", "nope"]
    done = subprocess.run(
        [str(SAMARA), "worker", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert "jobs will take turns" in done.stderr
    assert done.returncode == 2 and "unknown queues" in done.stderr


def test_a_job_flies_on_the_threads_its_worker_was_given(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import shared.sim.simulator as simulator
    from shared.errors import SimulationDiverged
    from worker.context import WorkerContext
    from worker.jobs import simulate_sample

    seen: list[object] = []

    def record(*args: object, options: object = None, **kw: object) -> None:
        seen.append(options)
        raise SimulationDiverged("nan", 1, "stopped by the test")

    monkeypatch.setattr(simulator, "simulate", record)
    store = Store(f"sqlite:///{tmp_path / 'w.db'}")
    store.migrate()
    spec = one_stored_sample(store, {"single_wing": 0.5, "disk_seed": 0.5})
    ctx = WorkerContext(settings=Settings(data_dir=tmp_path, cpu_threads=1), store=store)
    result = simulate_sample(spec, ctx)
    assert result.status == "diverged", result.error
    assert [getattr(o, "threads", None) for o in seen] == [1]
