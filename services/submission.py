"""Taking work in: task specs and one-off simulations, checked before anything is stored.

Both the API and the CLI come through here, so that a spec refused by one is refused by the
other with the same message, and nothing is stored or enqueued for it.
"""

from __future__ import annotations

import re
import uuid
from typing import Any

from pydantic import ValidationError

from services.catalog import Catalog
from services.executors import Executor
from shared.config import Settings
from shared.errors import Conflict, InvalidInput
from shared.queueing import JOB_FUNCTIONS
from shared.schemas import (
    LIBRARY_NAME_PATTERN,
    SampleSpec,
    SimulationSpec,
    TaskSpec,
    describe_validation_error,
    validation_context,
)
from shared.store import Store, samples, tasks
from shared.store.models import SampleRow, TaskRow

LIBRARY_NAME = re.compile(LIBRARY_NAME_PATTERN)
"""What a library reference in a request may look like: TaskSpec.library's own pattern."""


def validate_task_spec(
    data: dict[str, Any] | TaskSpec, settings: Settings, catalog: Catalog
) -> TaskSpec:
    """The spec, checked against its library's seed keys, the limits and its task kind."""
    raw = data.model_dump(mode="json") if isinstance(data, TaskSpec) else data
    try:
        # The structure first: the library name is checked before any library is opened.
        library = TaskSpec.model_validate(raw).library
        spec = TaskSpec.model_validate(
            raw,
            context=validation_context(
                seed_keys=catalog.seed_keys(library), limits=settings.limits
            ),
        )
    except ValidationError as exc:
        raise InvalidInput(describe_validation_error(exc)) from None
    from shared.tasks import check_task_spec, simulation_for

    check_task_spec(spec)
    if spec.optimizer.iterations > settings.limits.max_iterations:
        raise InvalidInput(
            f"optimizer.iterations {spec.optimizer.iterations} exceeds the limit "
            f"{settings.limits.max_iterations}"
        )
    # A kind's default simulation (used when the spec names none) must fit the limits too.
    simulation = simulation_for(spec)
    try:
        SimulationSpec.model_validate(
            simulation.model_dump(mode="json"), context=validation_context(limits=settings.limits)
        )
    except ValidationError as exc:
        raise InvalidInput(f"simulation: {describe_validation_error(exc)}") from None
    return spec


def submit_task(
    store: Store, settings: Settings, catalog: Catalog, owner: str, data: dict[str, Any] | TaskSpec
) -> TaskRow:
    """Validate and store a task (status ``pending``); the coordinator picks it up."""
    spec = validate_task_spec(data, settings, catalog)
    with store.session() as s:
        if tasks.count_unfinished(s, owner) >= settings.limits.max_running_tasks:
            raise Conflict(
                f"owner {owner} already has {settings.limits.max_running_tasks} unfinished "
                "tasks (the per-owner limit)"
            )
        return tasks.create_task(s, owner=owner, spec=spec)


def submit_simulation(
    store: Store,
    executor: Executor,
    settings: Settings,
    catalog: Catalog,
    owner: str,
    data: dict[str, Any],
) -> SampleRow:
    """Validate and enqueue a one-off simulation job; its row is the job's record."""
    payload = {**data, "sample_id": f"sim-{uuid.uuid4().hex}", "task_id": None, "role": "oneoff"}
    try:
        library = SampleSpec.model_validate(payload).library
        if not LIBRARY_NAME.match(library):
            raise InvalidInput(f"library: {library!r} is not a library name")
        spec = SampleSpec.model_validate(
            payload,
            context=validation_context(
                seed_keys=catalog.seed_keys(library), limits=settings.limits
            ),
        )
    except ValidationError as exc:
        raise InvalidInput(describe_validation_error(exc)) from None
    from services.dispatch import enqueue_specs

    with store.session() as s:
        samples.add_samples(s, [samples.NewSample(spec=spec, owner=owner, key="oneoff")])
    enqueue_specs(store, executor, JOB_FUNCTIONS[settings.job_kind], [spec], enqueue=1)
    with store.reader() as s:
        return samples.get_sample(s, spec.sample_id)
