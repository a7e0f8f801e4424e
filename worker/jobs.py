"""The job functions RQ runs by dotted path, and the one code path they share.

``run_sample`` and ``run_noop`` take the JSON payload, ``{"sample_id": ...}``, and return a
small JSON summary; the result itself goes into the sample's row, written once:

1. claim the sample (a duplicate or stale job finds it final or leased and stops there) and
   read its ``SampleSpec`` from the row, where the coordinator stored it: the queue carries
   the id alone, so the spec travels and is validated once;
2. evaluate it while the heartbeat renews the lease;
3. write the result with a conditional update (a final row is never overwritten).

An evaluation that raises releases the lease and re-raises, so RQ's Retry runs it again;
the claim after the last attempt marks the sample ``failed``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Any, TypeVar

from pydantic import ValidationError
from sqlalchemy.exc import OperationalError

from shared.contract import describe_validation_error
from shared.errors import UnknownKey
from shared.queueing import NOOP_JOB, SAMPLE_JOB, payload_sample_id
from shared.schemas import SampleResult, SampleSpec
from shared.store import samples
from shared.tasks.vocabulary import entry_context
from worker.context import WorkerContext, current
from worker.noop import noop_result

log = logging.getLogger(__name__)

Evaluator = Callable[[SampleSpec, WorkerContext], SampleResult]

WRITE_RETRIES = 6
"""Tries of a result write while the database is unreachable (backoff 0.25 s, doubling)."""

T = TypeVar("T")


def with_retries(write: Callable[[], T], what: str) -> T:
    """Run a store write, retrying with backoff while the database is unreachable.

    A finished simulation is minutes of work: a database restart must not throw it away.
    """
    delay = 0.25
    for attempt in range(1, WRITE_RETRIES + 1):
        try:
            return write()
        except OperationalError:
            if attempt == WRITE_RETRIES:
                raise
            log.warning("%s: database unreachable, retry %d in %.2f s", what, attempt, delay)
            time.sleep(delay)
            delay *= 2
    raise AssertionError("unreachable")


def simulate_sample(spec: SampleSpec, ctx: WorkerContext) -> SampleResult:
    """Shoot, simulate and score the sample (``shared.tasks.evaluate.evaluate_sample``) on
    the worker's threads and kernels, its library from the worker's own (``ctx.library``)."""
    from shared.tasks.evaluate import evaluate_sample

    return evaluate_sample(
        spec, libraries=ctx.library, shape_cache=ctx.shape_cache, options=ctx.run_options()
    )


def noop_sample(spec: SampleSpec, ctx: WorkerContext) -> SampleResult:
    """The no-op evaluation (see ``worker.noop``), taking ``Settings.noop_seconds``."""
    if ctx.settings.noop_seconds > 0:
        time.sleep(ctx.settings.noop_seconds)
    return noop_result(spec)


EVALUATORS: dict[str, Evaluator] = {SAMPLE_JOB: simulate_sample, NOOP_JOB: noop_sample}
"""Job function path -> the evaluation it performs."""


def evaluator_for(job: str) -> Evaluator:
    """The evaluation behind a job function path."""
    try:
        return EVALUATORS[job]
    except KeyError:
        raise UnknownKey(f"unknown job function {job!r}; known: {sorted(EVALUATORS)}") from None


def process_sample(ctx: WorkerContext, sample_id: str, evaluate: Evaluator) -> dict[str, Any]:
    """Claim, evaluate and record one sample; the JSON summary RQ keeps as the job's result."""
    with ctx.store.session() as s:
        outcome = samples.claim(
            s,
            sample_id,
            ctx.name,
            lease_s=ctx.settings.lease_s,
            max_attempts=ctx.max_attempts,
        )
        stored = samples.require(s, sample_id).spec if outcome == samples.Claim.claimed else None
    if outcome != samples.Claim.claimed:
        log.info("sample %s not run: %s", sample_id, outcome.value)
        return {"sample_id": sample_id, "outcome": outcome.value}
    try:
        # a job's payload is where a sample enters the worker: the registries' names too
        spec = SampleSpec.model_validate(stored, context=entry_context())
    except ValidationError as exc:  # no retry reads it better: the sample fails
        with ctx.store.session() as s:
            samples.fail(s, sample_id, f"unreadable sample spec: {describe_validation_error(exc)}")
        return {"sample_id": sample_id, "outcome": "unreadable"}
    ctx.begin(spec.sample_id)
    start = time.perf_counter()
    try:
        result = evaluate(spec, ctx)
    except BaseException as exc:
        # Killed by the job timeout or a bug: give the lease up for the retry, keep the error.
        with ctx.store.session() as s:
            samples.release(s, spec.sample_id, ctx.name, error=f"{type(exc).__name__}: {exc}")
        ctx.end(counted=False)
        raise
    timings = {**result.timings, "job": time.perf_counter() - start}
    result = result.model_copy(update={"worker": ctx.name, "timings": timings})

    def write() -> bool:
        with ctx.store.session() as s:
            return samples.write_result(s, result)

    written = with_retries(write, f"result of {spec.sample_id}")
    if not written:
        log.info("sample %s: result refused, the sample was scored already", spec.sample_id)
    ctx.end(counted=True)
    return {
        "sample_id": spec.sample_id,
        "outcome": "written" if written else "duplicate",
        "status": result.status,
    }


def _run(payload: Any, job: str) -> dict[str, Any]:
    return process_sample(current(), payload_sample_id(payload), evaluator_for(job))


def run_sample(payload: dict[str, Any]) -> dict[str, Any]:
    """RQ job: evaluate one sample by simulation (payload: ``shared.queueing.job_payload``)."""
    return _run(payload, SAMPLE_JOB)


def run_noop(payload: dict[str, Any]) -> dict[str, Any]:
    """RQ job: the same path with the no-op evaluation."""
    return _run(payload, NOOP_JOB)
