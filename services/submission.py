"""Taking work in: task specs and one-off simulations, checked before anything is stored.

Both the API and the CLI come through here, so that a spec refused by one is refused by the
other with the same message, and nothing is stored or enqueued for it.
"""

from __future__ import annotations

import uuid

from services.catalog import Catalog
from services.executors import Executor
from shared.config import Settings
from shared.errors import Conflict, InvalidInput
from shared.queueing import JOB_FUNCTIONS
from shared.schemas import OneOffSimulation, SampleSpec, TaskSpec
from shared.store import Store, samples, tasks
from shared.store.models import SampleRow, TaskRow


def validate_task_spec(spec: TaskSpec, settings: Settings, catalog: Catalog) -> TaskSpec:
    """Check a spec its entry point validated against its library's seed keys, the limits
    and its task kind; the spec itself is not validated again."""
    from shared.tasks import check_task_spec, simulation_for

    spec.check_library(catalog.seed_keys(spec.library))
    check_task_spec(spec)
    if spec.optimizer.iterations > settings.limits.max_iterations:
        raise InvalidInput(
            f"optimizer.iterations {spec.optimizer.iterations} exceeds the limit "
            f"{settings.limits.max_iterations}"
        )
    # the spec's simulation, or its kind's default when it names none
    try:
        simulation_for(spec).check_limits(settings.limits)
    except InvalidInput as exc:
        raise InvalidInput(f"simulation: {exc}") from None
    return spec


def submit_task(
    store: Store, settings: Settings, catalog: Catalog, owner: str, spec: TaskSpec
) -> TaskRow:
    """Check and store a task (status ``pending``); the coordinator picks it up. Its samples
    will name its library by content (``Catalog.content_ref``), never by a folder here."""
    validate_task_spec(spec, settings, catalog)
    library_ref = catalog.content_ref(spec.library)
    with store.session() as s:
        if tasks.count_unfinished(s, owner) >= settings.limits.max_running_tasks:
            raise Conflict(
                f"owner {owner} already has {settings.limits.max_running_tasks} unfinished "
                "tasks (the per-owner limit)"
            )
        return tasks.create_task(s, owner=owner, spec=spec, library_ref=library_ref)


def submit_simulation(
    store: Store,
    executor: Executor,
    settings: Settings,
    catalog: Catalog,
    owner: str,
    request: OneOffSimulation,
) -> SampleRow:
    """Check and enqueue a one-off simulation job; its row is the job's record."""
    request.weights.check_keys(catalog.seed_keys(request.library))
    try:
        request.simulation.check_limits(settings.limits)
    except InvalidInput as exc:
        raise InvalidInput(f"simulation: {exc}") from None
    spec = SampleSpec(
        sample_id=f"sim-{uuid.uuid4().hex}",
        task_id=None,
        role="oneoff",
        library=catalog.content_ref(request.library),
        weights=request.weights,
        alpha=request.alpha,
        simulation=request.simulation,
        loss=request.loss,
    )
    from services.dispatch import submit_samples

    news = [samples.NewSample(spec=spec, owner=owner, key="oneoff")]
    submit_samples(store, executor, JOB_FUNCTIONS[settings.job_kind], news)
    with store.reader() as s:
        return samples.get_sample(s, spec.sample_id)
