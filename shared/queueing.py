"""The job-queue protocol shared by the coordinator and the workers (no RQ import here).

Jobs are named by dotted path, so the side that enqueues never imports the side that runs
them; payloads are JSON, and the serializer refuses anything else: a pickled payload planted
in Redis fails to decode instead of being unpickled.
"""

from __future__ import annotations

import json
import re
from typing import Any

from shared.errors import InvalidInput
from shared.schemas import SampleSpec

SAMPLE_JOB = "worker.jobs.run_sample"
"""The job that shoots, simulates and scores one sample."""

NOOP_JOB = "worker.jobs.run_noop"
"""The same path through queue and store with a trivial evaluation (benchmarks, load tests)."""

JOB_FUNCTIONS: dict[str, str] = {"simulate": SAMPLE_JOB, "noop": NOOP_JOB}
"""``Settings.job_kind`` -> the job function that evaluates samples."""

QUEUE_KINDS = ("cpu", "gpu")
"""The queues a worker can listen on: flights on the CPU (any backend) or on CUDA."""

_JOB_ID_UNSAFE = re.compile(r"[^A-Za-z0-9_\-]")


def job_payload(sample_id: str) -> dict[str, Any]:
    """A sample job's JSON payload: the sample's id. Its ``SampleSpec`` is on its row, where
    the worker reads it after the claim; the queue does not carry it a second time."""
    return {"sample_id": sample_id}


def payload_sample_id(payload: Any) -> str:
    """The sample id of a job's payload (a full ``SampleSpec``, as once sent, names it too)."""
    sample_id = payload.get("sample_id") if isinstance(payload, dict) else None
    if not isinstance(sample_id, str):
        raise InvalidInput("a job's payload is {'sample_id': <the sample's id>}")
    return sample_id


def queue_name(prefix: str, kind: str) -> str:
    """The RQ queue name of ``kind`` (``cpu``/``gpu``) under ``prefix``."""
    return f"{prefix}-{kind}"


def queue_kind_for(spec: SampleSpec) -> str:
    """Which queue a sample's job goes to: CUDA simulations to ``gpu``, the rest to ``cpu``."""
    return "gpu" if spec.simulation.arch == "cuda" else "cpu"


def job_id_for(sample_id: str, enqueue: int) -> str:
    """A job id for the ``enqueue``-th job of a sample (RQ allows ``[A-Za-z0-9_-]`` only)."""
    return f"{_JOB_ID_UNSAFE.sub('_', sample_id)}-e{enqueue}"


class StrictJSONSerializer:
    """RQ serializer: JSON in and out, nothing else decoded (RQ's own JSON one, made strict)."""

    @staticmethod
    def dumps(obj: Any, /) -> bytes:
        return json.dumps(obj, allow_nan=False, separators=(",", ":")).encode("utf-8")

    @staticmethod
    def loads(data: bytes | str, /) -> Any:
        text = bytes(data).decode("utf-8") if not isinstance(data, str) else data
        return json.loads(text)
