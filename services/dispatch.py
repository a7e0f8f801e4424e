"""From samples to jobs: sample rows' ids and specs, storing them and enqueueing them.

The one path of a sample into the store and onto a queue, for the coordinator (task
samples), one-off simulations submitted to the API, and the design-space study.
"""

from __future__ import annotations

from services.executors import Executor, Job
from shared.optim.base import Sample
from shared.schemas import SampleSpec, TaskSpec
from shared.store import Store, samples


def sample_id_for(task_id: str, key: str) -> str:
    """The row id of an optimiser's sample: stable across restarts, unique in the store."""
    return f"{task_id}-{key}"


def sample_spec(
    task_id: str, spec: TaskSpec, sample: Sample, library: str | None = None
) -> SampleSpec:
    """The job payload of one optimiser sample (task defaults filled in); ``library``: the
    reference its job names (the task row's ``library_ref``; None: the spec's)."""
    from shared.tasks import loss_spec_for, simulation_for

    return SampleSpec(
        task_id=task_id,
        sample_id=sample_id_for(task_id, sample.key),
        iteration=sample.iteration,
        role=sample.role,
        library=library or spec.library,
        weights=sample.weights,
        alpha=sample.alpha,
        simulation=simulation_for(spec),
        loss=loss_spec_for(spec),
    )


def submit_samples(
    store: Store, executor: Executor, job_function: str, news: list[samples.NewSample]
) -> int:
    """Store the samples' rows (idempotent by sample id) and give each row that has had no
    job yet its first one; how many jobs were submitted. A restarted coordinator that finds
    the rows of its batch stored already enqueues only those that never got a job."""
    if not news:
        return 0
    with store.session() as s:
        samples.add_samples(s, news)
        fresh = samples.never_enqueued(s, [n.spec.sample_id for n in news])
    specs = [n.spec for n in news if n.spec.sample_id in fresh]
    return enqueue_specs(store, executor, job_function, specs, enqueue=1)


def enqueue_specs(
    store: Store,
    executor: Executor,
    job_function: str,
    specs: list[SampleSpec],
    *,
    enqueue: int | dict[str, int],
) -> int:
    """Submit a job for each spec and record it on the sample's row.

    ``enqueue`` numbers the job among the sample's jobs (1 for the first), one number for
    all or one per sample id. Returns how many jobs were submitted.
    """
    if not specs:
        return 0
    jobs = [
        Job(
            spec=x,
            function=job_function,
            enqueue=enqueue if isinstance(enqueue, int) else enqueue[x.sample_id],
        )
        for x in specs
    ]
    submitted = executor.submit(jobs)
    with store.session() as s:
        for sub in submitted:
            samples.mark_enqueued(s, sub.sample_id, sub.job_id, sub.queue)
    return len(submitted)
