"""The store contract, on SQLite and on Postgres: idempotent writes, leases, tokens, tasks."""

from __future__ import annotations

import time

import pytest
from service_support import tiny_spec

from shared.errors import Conflict, NotFound, Unauthorized
from shared.schemas import (
    InitialCondition,
    LossSpec,
    SampleResult,
    SampleSpec,
    ShapeWeights,
    SimulationSpec,
    TrajectorySummary,
)
from shared.store import Store, samples, tasks, tokens, workers
from shared.store.migrations import current_revision
from shared.store.models import ApiTokenRow

MAX_ATTEMPTS = 3


def _task(store: Store, owner: str = "ana") -> str:
    with store.session() as s:
        return tasks.create_task(s, owner=owner, spec=tiny_spec()).id


def _sample(task_id: str | None, key: str, owner: str = "ana") -> samples.NewSample:
    spec = SampleSpec(
        task_id=task_id,
        sample_id=f"{task_id}-{key}",
        weights=ShapeWeights(weights={"a": 0.5, "b": 0.5}, mode="barycentric"),
        alpha=InitialCondition(),
        simulation=SimulationSpec(grid=16, steps=10),
        loss=LossSpec(kind="spin"),
    )
    return samples.NewSample(spec=spec, owner=owner, key=key)


def _result(sample_id: str, loss: float, worker: str = "w1") -> SampleResult:
    return SampleResult(
        sample_id=sample_id,
        status="done",
        loss=loss,
        metrics={"spin": -loss, "bad": float("nan")},
        trajectory=TrajectorySummary(t=[0.0, 1.0], position=[(0, 0, 0), (0, 0, -1)]),
        worker=worker,
    )


def test_migrations_reach_head(store: Store) -> None:
    assert current_revision(store.engine) == "0003"
    store.migrate()  # idempotent
    assert current_revision(store.engine) == "0003"


def test_sample_rows_are_inserted_once(store: Store) -> None:
    task_id = _task(store)
    with store.session() as s:
        assert samples.add_samples(s, [_sample(task_id, "k0"), _sample(task_id, "k1")]) == [
            f"{task_id}-k0",
            f"{task_id}-k1",
        ]
    with store.session() as s:
        assert samples.add_samples(s, [_sample(task_id, "k1"), _sample(task_id, "k2")]) == [
            f"{task_id}-k2"
        ]
    with store.reader() as s:
        rows, total = samples.list_samples(s, task_id)
    assert total == 3 and {r.status for r in rows} == {"queued"}


def test_a_final_result_is_never_overwritten(store: Store) -> None:
    task_id = _task(store)
    sid = f"{task_id}-k0"
    with store.session() as s:
        samples.add_samples(s, [_sample(task_id, "k0")])
    with store.session() as s:
        assert samples.claim(s, sid, "w1", lease_s=60, max_attempts=MAX_ATTEMPTS) == "claimed"
    with store.session() as s:
        assert samples.write_result(s, _result(sid, 1.5)) is True
    with store.session() as s:
        assert samples.write_result(s, _result(sid, 9.0, worker="w2")) is False
        assert samples.claim(s, sid, "w2", lease_s=60, max_attempts=MAX_ATTEMPTS) == "final"
        assert samples.fail(s, sid, "late") is False
    with store.reader() as s:
        row = samples.get_sample(s, sid)
    assert (row.status, row.loss, row.worker, row.attempts) == ("done", 1.5, "w1", 1)
    assert row.metrics == {"spin": -1.5}  # non-finite values are not stored
    assert row.trajectory is not None and row.trajectory["position"][1] == [0, 0, -1]


def test_leases_exclude_other_workers_until_they_expire(store: Store) -> None:
    task_id = _task(store)
    sid = f"{task_id}-k0"
    with store.session() as s:
        samples.add_samples(s, [_sample(task_id, "k0")])
    now = time.time()
    with store.session() as s:
        assert (
            samples.claim(s, sid, "w1", lease_s=10, max_attempts=MAX_ATTEMPTS, now=now) == "claimed"
        )
    with store.session() as s:
        assert (
            samples.claim(s, sid, "w2", lease_s=10, max_attempts=MAX_ATTEMPTS, now=now + 1)
            == "busy"
        )
        assert samples.heartbeat(s, sid, "w1", lease_s=10) is True
        assert samples.heartbeat(s, sid, "w2", lease_s=10) is False
    with store.reader() as s:
        assert samples.expired_leases(s, now + 5) == []
        assert [r.id for r in samples.expired_leases(s, now + 100)] == [sid]
    with store.session() as s:
        assert (
            samples.claim(s, sid, "w2", lease_s=10, max_attempts=MAX_ATTEMPTS, now=now + 100)
            == "claimed"
        )
    with store.reader() as s:
        row = samples.get_sample(s, sid)
    assert (row.worker, row.attempts) == ("w2", 2)


def test_released_lease_is_claimable_and_attempts_are_bounded(store: Store) -> None:
    task_id = _task(store)
    sid = f"{task_id}-k0"
    with store.session() as s:
        samples.add_samples(s, [_sample(task_id, "k0")])
    for attempt in range(MAX_ATTEMPTS):
        with store.session() as s:
            assert (
                samples.claim(s, sid, f"w{attempt}", lease_s=60, max_attempts=MAX_ATTEMPTS)
                == "claimed"
            )
        with store.session() as s:
            assert samples.release(s, sid, f"w{attempt}", error="boom") is True
    with store.session() as s:
        assert samples.claim(s, sid, "w9", lease_s=60, max_attempts=MAX_ATTEMPTS) == "exhausted"
    with store.reader() as s:
        row = samples.get_sample(s, sid)
    assert (
        row.status == "failed" and "3 attempts" in (row.error or "") and "boom" in (row.error or "")
    )


def test_requeue_and_lost_candidates(store: Store) -> None:
    task_id = _task(store)
    sid = f"{task_id}-k0"
    with store.session() as s:
        samples.add_samples(s, [_sample(task_id, "k0")])
        samples.mark_enqueued(s, sid, "job-1", "q")
    with store.reader() as s:
        assert samples.queued_since(s, time.time() - 60) == []
        assert [r.id for r in samples.queued_since(s, time.time() + 1)] == [sid]
    with store.session() as s:
        samples.claim(s, sid, "w1", lease_s=60, max_attempts=MAX_ATTEMPTS)
        assert samples.requeue(s, sid) is True
    with store.reader() as s:
        row = samples.get_sample(s, sid)
    assert (row.status, row.worker, row.enqueues, row.job_id) == ("queued", None, 1, "job-1")


def test_tasks_transitions_pages_and_owners(store: Store) -> None:
    ids = [_task(store, "ana") for _ in range(3)] + [_task(store, "bob")]
    with store.reader() as s:
        page, total = tasks.list_tasks(s, "ana", offset=1, limit=1)
        assert total == 3 and len(page) == 1
        with pytest.raises(NotFound):
            tasks.get_task(s, ids[3], "ana")
        assert tasks.count_unfinished(s, "ana") == 3
    with store.session() as s:
        assert tasks.apply_action(s, ids[0], "ana", "pause").status == "paused"
        assert tasks.apply_action(s, ids[0], "ana", "resume").status == "running"
        assert tasks.apply_action(s, ids[0], "ana", "cancel").status == "cancelled"
    with store.session() as s, pytest.raises(Conflict):
        tasks.apply_action(s, ids[0], "ana", "resume")
    with store.session() as s, pytest.raises(NotFound):
        tasks.apply_action(s, ids[3], "ana", "cancel")
    with store.reader() as s:
        assert set(tasks.active_task_ids(s)) == set(ids[1:])


def test_optimizer_state_round_trips(store: Store) -> None:
    task_id = _task(store)
    with store.session() as s:
        tasks.save_optimizer_state(s, task_id, kind="random", iteration=1, state={"x": [1, 2]})
    with store.session() as s:
        tasks.save_optimizer_state(s, task_id, kind="random", iteration=2, state={"x": [3]})
    with store.reader() as s:
        row = tasks.load_optimizer_state(s, task_id)
    assert row is not None and (row.iteration, row.state) == (2, {"x": [3]})


def test_tokens_are_hashed_and_checked(store: Store) -> None:
    with store.session() as s:
        token = tokens.create_token(s, "ana")
    with store.reader() as s:
        assert tokens.verify_token(s, token) == "ana"
        stored = [r.digest for r in s.query(ApiTokenRow).all()]
    secret = token.split("_", 2)[2]  # the secret itself may contain "_" (URL-safe base64)
    assert len(secret) == 43
    assert token not in stored and secret not in "".join(stored)
    tampered = token[:-1] + ("A" if token[-1] != "A" else "B")
    for bad in (tampered, "smr_000000000000_" + "x" * 43, "nonsense", ""):
        with store.reader() as s, pytest.raises(Unauthorized):
            tokens.verify_token(s, bad)
    with store.session() as s:
        assert tokens.revoke_token(s, token.split("_")[1]) is True
    with store.reader() as s, pytest.raises(Unauthorized):
        tokens.verify_token(s, token)


def test_workers_report_themselves(store: Store) -> None:
    with store.session() as s:
        workers.report_worker(
            s, name="w1", host="h", pid=1, queues=["cpu"], arch="cpu", state="idle"
        )
    with store.session() as s:
        workers.report_worker(
            s,
            name="w1",
            host="h",
            pid=1,
            queues=["cpu"],
            arch="cpu",
            state="busy",
            current_sample="x",
            jobs_done=4,
        )
    with store.reader() as s:
        (row,) = workers.list_workers(s)
    assert (row.state, row.current_sample, row.jobs_done) == ("busy", "x", 4)


def test_a_database_that_does_not_answer_is_a_configuration_error() -> None:
    from shared.config import Settings
    from shared.errors import ConfigurationError

    # nothing listens on port 1; the password must not reach the message
    cfg = Settings(database_url="postgresql://nobody:secret@127.0.0.1:1/test")
    with pytest.raises(ConfigurationError, match="cannot open the database") as caught:
        Store.from_settings(cfg)
    assert "secret" not in str(caught.value) and "nobody:***@127.0.0.1:1" in str(caught.value)
