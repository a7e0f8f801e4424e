"""The worker: idempotent results, JSON-only payloads, and SIGTERM (finish or hand back)."""

from __future__ import annotations

import os
import pickle
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest
from service_support import REDIS_TEST_URL, one_stored_sample, redis_or_skip

from services.executors import Job, RQExecutor
from shared.config import Settings
from shared.queueing import NOOP_JOB, StrictJSONSerializer
from shared.schemas import SampleSpec
from shared.store import Store, samples
from worker.context import WorkerContext
from worker.jobs import noop_sample, process_sample
from worker.process import EXIT_HANDED_BACK

SAMARA = Path(sys.executable).with_name("samara")


def test_a_duplicate_job_writes_nothing(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, database_url=f"sqlite:///{tmp_path / 'w.db'}")
    store = Store.from_settings(settings)
    spec = one_stored_sample(store)
    ctx = WorkerContext(settings=settings, store=store, name="w1")
    first = process_sample(ctx, spec.sample_id, noop_sample)
    second = process_sample(
        WorkerContext(settings=settings, store=store, name="w2"), spec.sample_id, noop_sample
    )
    assert first["outcome"] == "written" and second["outcome"] == "final"
    with store.reader() as s:
        row = samples.get_sample(s, spec.sample_id)
    assert (row.status, row.worker, row.attempts) == ("done", "w1", 1)
    assert ctx.jobs_done == 1


def test_an_evaluation_that_raises_gives_its_lease_back(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, database_url=f"sqlite:///{tmp_path / 'w.db'}")
    store = Store.from_settings(settings)
    spec = one_stored_sample(store)

    def boom(spec: SampleSpec, ctx: WorkerContext) -> None:
        raise RuntimeError("poisoned")

    with pytest.raises(RuntimeError):
        process_sample(
            WorkerContext(settings=settings, store=store, name="w1"), spec.sample_id, boom
        )  # type: ignore[arg-type]
    with store.reader() as s:
        row = samples.get_sample(s, spec.sample_id)
    assert (
        row.status == "running" and row.lease_expires_at == 0.0 and "poisoned" in (row.error or "")
    )


def test_a_job_carries_the_sample_id_and_the_worker_reads_the_spec_from_the_row(
    tmp_path: Path,
) -> None:
    from shared.errors import InvalidInput
    from shared.queueing import job_payload, payload_sample_id
    from shared.store.models import SampleRow

    settings = Settings(data_dir=tmp_path, database_url=f"sqlite:///{tmp_path / 'w.db'}")
    store = Store.from_settings(settings)
    spec = one_stored_sample(store)
    assert job_payload(spec.sample_id) == {"sample_id": spec.sample_id}
    # a job enqueued with the whole spec, as jobs once were, names its sample too
    assert payload_sample_id(spec.model_dump(mode="json")) == spec.sample_id
    for bad in (["x"], {"sample_id": 3}, None):
        with pytest.raises(InvalidInput, match="sample_id"):
            payload_sample_id(bad)
    with store.session() as s:
        row = s.get(SampleRow, spec.sample_id)
        assert row is not None
        row.spec = {**row.spec, "weights": {"weights": {"a": "heavy"}}}
    ctx = WorkerContext(settings=settings, store=store, name="w1")
    assert process_sample(ctx, spec.sample_id, noop_sample)["outcome"] == "unreadable"
    with store.reader() as s:
        row = samples.get_sample(s, spec.sample_id)
    assert row.status == "failed" and (row.error or "").startswith("unreadable sample spec:")


def test_payloads_are_json_only() -> None:
    assert StrictJSONSerializer.loads(StrictJSONSerializer.dumps({"a": [1, 2]})) == {"a": [1, 2]}
    planted = pickle.dumps({"a": 1})
    with pytest.raises(ValueError):  # UnicodeDecodeError / JSONDecodeError: never unpickled
        StrictJSONSerializer.loads(planted)
    with pytest.raises(ValueError):
        StrictJSONSerializer.dumps({"x": float("nan")})


def _worker_env(tmp_path: Path, prefix: str, **extra: str) -> dict[str, str]:
    return {
        **os.environ,
        "SAMARA_DATA_DIR": str(tmp_path),
        "SAMARA_DATABASE_URL": f"sqlite:///{tmp_path / 'w.db'}",
        "SAMARA_REDIS_URL": REDIS_TEST_URL,
        "SAMARA_QUEUE_PREFIX": prefix,
        "SAMARA_HEARTBEAT_S": "0.2",
        **extra,
    }


def _run_until_busy(
    tmp_path: Path, noop_seconds: float, grace_s: float
) -> tuple[Store, SampleSpec, subprocess.Popen[bytes]]:
    redis_or_skip()
    prefix = f"wt-{uuid.uuid4().hex[:8]}"
    env = _worker_env(
        tmp_path,
        prefix,
        SAMARA_NOOP_SECONDS=str(noop_seconds),
        SAMARA_SHUTDOWN_GRACE_S=str(grace_s),
    )
    settings = Settings(
        data_dir=tmp_path,
        database_url=env["SAMARA_DATABASE_URL"],
        redis_url=REDIS_TEST_URL,
        queue_prefix=prefix,
    )
    store = Store.from_settings(settings)
    spec = one_stored_sample(store)
    RQExecutor(settings).submit([Job(spec=spec, function=NOOP_JOB, enqueue=1)])
    proc = subprocess.Popen(
        [str(SAMARA), "worker", "--processes", "1", "--no-taichi", "--name", f"wt-{prefix}"],
        env=env,
        stdout=(tmp_path / "worker.log").open("wb"),
        stderr=subprocess.STDOUT,
    )
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        with store.reader() as s:
            if samples.get_sample(s, spec.sample_id).status == "running":
                return store, spec, proc
        time.sleep(0.05)
    proc.kill()
    pytest.fail("the worker never started the job")


@pytest.mark.slow
def test_sigterm_lets_a_short_job_finish(tmp_path: Path) -> None:
    store, spec, proc = _run_until_busy(tmp_path, noop_seconds=1.0, grace_s=30.0)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == 0
    with store.reader() as s:
        row = samples.get_sample(s, spec.sample_id)
    assert row.status == "done" and (row.worker or "").startswith("wt-")


@pytest.mark.slow
def test_sigterm_hands_a_long_job_back(tmp_path: Path) -> None:
    store, spec, proc = _run_until_busy(tmp_path, noop_seconds=60.0, grace_s=0.5)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=20) == EXIT_HANDED_BACK
    with store.reader() as s:
        row = samples.get_sample(s, spec.sample_id)
        expired = samples.expired_leases(s)
    assert row.status == "running" and "handed back" in (row.error or "")
    assert [r.id for r in expired] == [spec.sample_id]  # the sweep gives it a new job
