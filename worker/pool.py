"""Entry points of the inline executor's local process pool (one warm context per process).

Only JSON text crosses the process boundary: the settings, and each job's sample id (the
process reads the sample's spec from its row, as an RQ worker does).
"""

from __future__ import annotations

from typing import Any

from shared.config import Settings
from shared.store import Store
from worker.context import WorkerContext, current, install
from worker.jobs import evaluator_for, process_sample


def init_pool_process(settings_json: str, database_url: str) -> None:
    """Pool initializer: open the store and install this process's worker context."""
    settings = Settings.model_validate_json(settings_json)
    store = Store(database_url)
    ctx = WorkerContext(settings=settings, store=store, queues=["inline-pool"])
    ctx.warm_up(taichi=settings.job_kind == "simulate")
    install(ctx)
    ctx.start_heartbeat()


def run_in_pool(function: str, sample_id: str) -> dict[str, Any]:
    """Run one job of the pool."""
    return process_sample(current(), sample_id, evaluator_for(function))
