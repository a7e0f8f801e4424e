"""The coordinator with the inline executor: iterations, restarts, stragglers, sweeps, cancel."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from service_support import StubOptimizers, tiny_spec

from services.coordinator import Coordinator
from services.executors import InlineExecutor
from shared.config import Settings
from shared.queueing import NOOP_JOB
from shared.schemas import FINAL_SAMPLE_STATUSES, SampleResult
from shared.store import Store, samples, tasks


@pytest.fixture
def settings(tmp_path: Path) -> Settings:
    return Settings(
        data_dir=tmp_path,
        database_url=f"sqlite:///{tmp_path / 's.db'}",
        poll_s=0.01,
        job_kind="noop",
    )


@pytest.fixture
def store(settings: Settings) -> Store:
    return Store.from_settings(settings)


def _coordinator(store: Store, settings: Settings) -> Coordinator:
    return Coordinator(
        store,
        InlineExecutor(settings, store),
        settings,
        optimizers=StubOptimizers(),
        job_function=NOOP_JOB,
    )


def _new_task(store: Store, **overrides: object) -> str:
    with store.session() as s:
        return tasks.create_task(s, owner="ana", spec=tiny_spec(**overrides)).id


def test_a_task_runs_to_done_with_every_sample_final(store: Store, settings: Settings) -> None:
    task_id = _new_task(store)
    row = _coordinator(store, settings).run_task(task_id, timeout_s=30)
    assert (row.status, row.iteration) == ("done", 3)
    assert row.best_loss is not None and row.best_sample_id is not None
    with store.reader() as s:
        all_rows = samples.task_samples(s, task_id)
        state = tasks.load_optimizer_state(s, task_id)
    assert len(all_rows) == 3 * 3 and {r.status for r in all_rows} == {"done"}
    assert all(r.attempts == 1 and r.enqueues == 1 for r in all_rows)
    assert state is not None and state.state["iteration"] == 3


def test_a_restarted_coordinator_goes_on_from_the_store(store: Store, settings: Settings) -> None:
    task_id = _new_task(store)
    first = _coordinator(store, settings)
    while True:  # run until one iteration has been told
        first.step()
        with store.reader() as s:
            if tasks.get_task(s, task_id).iteration >= 1:
                break
    with store.reader() as s:
        told_first = {r.id for r in samples.task_samples(s, task_id)}
    second = _coordinator(store, settings)  # a fresh process: nothing in memory
    row = second.run_task(task_id, timeout_s=30)
    assert row.status == "done"
    with store.reader() as s:
        every = samples.task_samples(s, task_id)
    assert len(every) == 9 and told_first <= {r.id for r in every}
    assert all(r.attempts == 1 for r in every)  # nothing ran twice


def test_abandoned_samples_are_re_enqueued_by_the_sweep(store: Store, settings: Settings) -> None:
    task_id = _new_task(store)
    coordinator = _coordinator(store, settings)
    executor = coordinator.executor
    assert isinstance(executor, InlineExecutor)
    run_jobs = executor.pump
    executor.pump = lambda: 0  # type: ignore[method-assign]  # hold the jobs back
    coordinator.step()
    with store.reader() as s:
        victim = samples.task_samples(s, task_id, 0)[0].id
    with store.session() as s:  # a worker takes it and dies: its lease runs out
        assert samples.claim(s, victim, "dead-worker", lease_s=0.01, max_attempts=3) == "claimed"
    time.sleep(0.05)
    assert coordinator.sweep() == 1
    executor.pump = run_jobs  # type: ignore[method-assign]
    row = coordinator.run_task(task_id, timeout_s=30)
    assert row.status == "done"
    with store.reader() as s:
        again = samples.get_sample(s, victim)
    assert (again.status, again.enqueues, again.attempts) == ("done", 2, 2)
    assert again.worker != "dead-worker"


def test_stragglers_are_dropped_past_the_deadline(store: Store, settings: Settings) -> None:
    settings = settings.model_copy(update={"straggler_s": 0.0, "straggler_quorum": 0.5})
    task_id = _new_task(store)
    coordinator = _coordinator(store, settings)
    coordinator.executor.pump = lambda: 0  # type: ignore[method-assign]  # jobs never run
    coordinator.step()
    with store.session() as s:  # two of three samples are in
        for r in samples.task_samples(s, task_id, 0)[:2]:
            samples.write_result(s, SampleResult(sample_id=r.id, status="done", loss=1.0))
    coordinator.step()
    with store.reader() as s:
        row = tasks.get_task(s, task_id)
        statuses = [r.status for r in samples.task_samples(s, task_id, 0)]
    assert row.iteration == 1
    assert sorted(statuses) == ["done", "done", "failed"]


def test_without_quorum_stragglers_get_new_jobs(store: Store, settings: Settings) -> None:
    settings = settings.model_copy(update={"straggler_s": 0.0, "straggler_quorum": 0.9})
    task_id = _new_task(store)
    coordinator = _coordinator(store, settings)
    coordinator.executor.pump = lambda: 0  # type: ignore[method-assign]
    coordinator.step()
    with store.session() as s:  # one sample runs on a slow (live) worker
        slow = samples.task_samples(s, task_id, 0)[0].id
        samples.claim(s, slow, "slow-worker", lease_s=600, max_attempts=3)
    coordinator.step()
    with store.reader() as s:
        row = tasks.get_task(s, task_id)
        rows = {r.id: r for r in samples.task_samples(s, task_id, 0)}
    assert row.iteration == 0  # no quorum: the iteration waits
    assert (rows[slow].status, rows[slow].enqueues) == ("queued", 2)  # a second job for it
    assert all(r.enqueues == 1 for k, r in rows.items() if k != slow)


def test_cancel_fails_unfinished_samples_and_stops(store: Store, settings: Settings) -> None:
    task_id = _new_task(store)
    coordinator = _coordinator(store, settings)
    coordinator.executor.pump = lambda: 0  # type: ignore[method-assign]
    coordinator.step()
    with store.session() as s:
        tasks.apply_action(s, task_id, "ana", "cancel")
    coordinator.step()
    with store.reader() as s:
        rows = samples.task_samples(s, task_id)
        assert tasks.get_task(s, task_id).status == "cancelled"
    assert rows and all(r.status in FINAL_SAMPLE_STATUSES for r in rows)


def test_pause_holds_the_iteration_and_resume_goes_on(store: Store, settings: Settings) -> None:
    task_id = _new_task(store)
    coordinator = _coordinator(store, settings)
    coordinator.step()
    with store.session() as s:
        tasks.apply_action(s, task_id, "ana", "pause")
    for _ in range(3):
        coordinator.step()
    with store.reader() as s:
        paused = tasks.get_task(s, task_id)
    assert paused.status == "paused"
    with store.session() as s:
        tasks.apply_action(s, task_id, "ana", "resume")
    assert coordinator.run_task(task_id, timeout_s=30).status == "done"


def test_a_local_process_pool_runs_the_jobs(store: Store, settings: Settings) -> None:
    task_id = _new_task(store)
    executor = InlineExecutor(settings, store, processes=2)
    try:
        coordinator = Coordinator(
            store, executor, settings, optimizers=StubOptimizers(), job_function=NOOP_JOB
        )
        row = coordinator.run_task(task_id, timeout_s=60)
    finally:
        executor.close()
    assert row.status == "done"
    with store.reader() as s:
        rows = samples.task_samples(s, task_id)
    assert len(rows) == 9 and {r.status for r in rows} == {"done"}
    assert all(r.worker and r.worker != executor._context.name for r in rows)  # other processes


def test_a_pool_process_killed_mid_job_is_replaced_and_its_sample_flown_again(
    store: Store, settings: Settings
) -> None:
    import multiprocessing
    import os
    import signal
    import threading

    task_id = _new_task(store)
    slow = settings.model_copy(update={"noop_seconds": 1.0, "lease_s": 3.0})
    executor = InlineExecutor(slow, store, processes=2)
    coordinator = Coordinator(
        store, executor, slow, optimizers=StubOptimizers(), job_function=NOOP_JOB
    )
    out: dict[str, object] = {}
    runner = threading.Thread(
        target=lambda: out.update(row=coordinator.run_task(task_id, timeout_s=90))
    )
    try:
        runner.start()
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            with store.reader() as s:
                running = [r for r in samples.task_samples(s, task_id) if r.status == "running"]
            if running and multiprocessing.active_children():
                break
            time.sleep(0.05)
        assert running, "no job started"
        os.kill(multiprocessing.active_children()[0].pid, signal.SIGKILL)
        runner.join(120)
    finally:
        executor.close()
    row = out["row"]
    assert row.status == "done", row  # type: ignore[attr-defined]
    with store.reader() as s:
        rows = samples.task_samples(s, task_id)
    assert len(rows) == 9 and {r.status for r in rows} == {"done"}
