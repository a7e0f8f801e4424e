"""The queue takes JSON only: a pickled job planted in Redis is refused, never unpickled."""

from __future__ import annotations

import pathlib
import subprocess
from pathlib import Path

import pytest
from fault_support import FAULT_REDIS_URL, SAMARA, pool, task_rows
from service_support import tiny_spec

from services.dispatch import sample_spec
from services.executors import Job, RQExecutor
from shared.optim.base import Sample
from shared.queueing import NOOP_JOB, queue_name
from shared.schemas import InitialCondition, ShapeWeights
from shared.store import samples, tasks


class _Tripwire:
    """Unpickling this creates ``marker``: proof that someone ran ``pickle.loads``."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[pathlib.Path]]:
        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


@pytest.mark.reliability_smoke
def test_a_planted_pickle_is_refused_and_the_worker_goes_on(tmp_path: Path) -> None:
    from redis import Redis
    from rq import Queue

    marker = tmp_path / "unpickled.marker"
    with pool(tmp_path) as p:
        store = p.store()
        spec = tiny_spec()
        with store.session() as s:
            task_id = tasks.create_task(s, owner="ana", spec=spec).id
        weights = ShapeWeights(weights={"a": 0.5, "b": 0.5}, mode="barycentric")
        x = sample_spec(task_id, spec, Sample("it0-c", 0, "center", weights, InitialCondition()))
        with store.session() as s:
            samples.add_samples(s, [samples.NewSample(spec=x, owner="ana", key="it0-c")])
        connection = Redis.from_url(FAULT_REDIS_URL)
        # RQ's default serializer is pickle: this is what an attacker with Redis access plants.
        planted = Queue(queue_name(p.prefix, "cpu"), connection=connection).enqueue(
            NOOP_JOB, _Tripwire(marker), job_id=f"{p.prefix}-planted"
        )
        RQExecutor(p.settings).submit([Job(spec=x, function=NOOP_JOB, enqueue=1)])
        worker = subprocess.run(
            [
                str(SAMARA),
                "worker",
                "--processes",
                "1",
                "--no-taichi",
                "--burst",
                "--name",
                f"{p.prefix}-w",
            ],
            env=p.env,
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        assert not marker.exists(), "the planted payload was unpickled"
        assert worker.returncode == 0, worker.stdout[-2000:] + worker.stderr[-2000:]
        raw = connection.hget(f"rq:job:{planted.id}", "status")
        assert raw == b"failed", raw  # refused by the worker, never run
        rows = task_rows(store, task_id)
        assert [r.status for r in rows] == ["done"]  # the JSON job behind it still ran
