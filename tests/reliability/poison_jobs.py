"""A job function whose evaluation always raises, run by real workers of the fault suite.

The worker processes find it by dotted path (``poison_jobs.run_poisoned``) with this folder
on their PYTHONPATH; it goes through the same claim / release / retry path as real jobs.
"""

from __future__ import annotations

from typing import Any

from shared.schemas import SampleResult, SampleSpec
from worker.context import WorkerContext, current
from worker.jobs import process_sample

POISON_JOB = "poison_jobs.run_poisoned"

POISON_MESSAGE = "poisoned sample: this evaluation always raises"


def _raise(spec: SampleSpec, ctx: WorkerContext) -> SampleResult:
    raise RuntimeError(POISON_MESSAGE)


def run_poisoned(payload: dict[str, Any]) -> dict[str, Any]:
    """RQ job: claim the sample, then raise in its evaluation, every time."""
    return process_sample(current(), payload["sample_id"], _raise)
