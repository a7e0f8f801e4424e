"""The worker process: an RQ worker that runs jobs in-process, simulator and caches warm.

RQ's default worker forks a fresh child per job, which would ready the simulator and reload
the seed library for every sample; samara's worker runs jobs in its own process
(``SimpleWorker``) so both stay warm. On SIGTERM it finishes the current job, unless that
takes longer than ``Settings.shutdown_grace_s``: then it hands the job back (its lease
expires at once and the coordinator re-enqueues it) and exits. A second SIGTERM hands back
at once.

Losing Redis does not end the process: RQ's work loop quits on a connection error outside
its dequeue, so :func:`run_worker` waits for Redis with backoff and starts a fresh RQ worker
under the same name (a restarted Redis has forgotten the registration and the queues; the
coordinator's sweep refills the queues from the store).
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import threading
from typing import Any

from shared.config import Settings
from shared.errors import ConfigurationError
from shared.queueing import QUEUE_KINDS, StrictJSONSerializer, queue_name
from shared.store import Store
from worker.context import WorkerContext, install

log = logging.getLogger(__name__)

EXIT_HANDED_BACK = 3
"""Exit status of a worker that stopped in the middle of a job and handed it back."""

RECONNECT_FIRST_S = 0.25
"""First wait before asking a lost Redis again; doubled each try up to ``RECONNECT_MAX_S``."""

RECONNECT_MAX_S = 5.0
"""Longest wait between two tries to reach a lost Redis."""

PUBSUB_POLL_S = 1.0
"""How long RQ's command listener blocks on Redis at a time. RQ's 60 s makes a stopping
worker hang that long in teardown, closing a connection the listener still reads."""


def _worker_class() -> type[Any]:
    from rq import SimpleWorker

    class SamaraWorker(SimpleWorker):
        """SimpleWorker whose warm shutdown is bounded by a grace period and whose teardown
        survives a Redis that is gone."""

        context: WorkerContext
        stop_requested: threading.Event
        lost_redis = False
        """Set when teardown could not reach Redis: the loop quit because Redis went."""

        def subscribe(self) -> None:
            self.pubsub = self.connection.pubsub()
            self.pubsub.subscribe(**{self.pubsub_channel_name: self.handle_payload})
            self.pubsub_thread = self.pubsub.run_in_thread(  # type: ignore[assignment]
                sleep_time=PUBSUB_POLL_S,
                daemon=True,
                exception_handler=self._pubsub_exception_handler,
            )

        def teardown(self) -> None:
            # RQ's teardown talks to Redis; with Redis gone it would raise past run_worker's
            # reconnect loop and leave the pubsub thread running.
            from redis.exceptions import RedisError

            if self.scheduler:
                self.stop_scheduler()
            try:
                self.register_death()
            except RedisError as exc:
                self.lost_redis = True
                log.warning("worker %s: could not deregister (%s)", self.name, exc)
            try:
                self.unsubscribe()
            except RedisError as exc:
                log.warning("worker %s: could not unsubscribe (%s)", self.name, exc)

        def _install_signal_handlers(self) -> None:
            super()._install_signal_handlers()
            if self.stop_requested.is_set():  # a stop that came before RQ's handlers did
                self._stop_requested = True

        def request_stop(self, signum: int, frame: Any) -> None:
            self.stop_requested.set()
            grace = self.context.settings.shutdown_grace_s
            timer = threading.Timer(grace, self._give_up, args=("shutdown grace period over",))
            timer.daemon = True
            timer.start()
            super().request_stop(signum, frame)

        def request_force_stop(self, signum: int, frame: Any) -> None:
            self._give_up("second stop signal")
            super().request_force_stop(signum, frame)

        def _give_up(self, reason: str) -> None:
            if self.context.current_sample is None:
                return
            self.context.hand_back(reason)
            self.context.stop_heartbeat()
            try:  # leave no registration behind: a restart under the same name must work
                self.register_death()
            finally:
                os._exit(EXIT_HANDED_BACK)

    return SamaraWorker


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def clear_dead_registration(worker_cls: type[Any], name: str, connection: Any) -> bool:
    """Remove RQ's registration of a worker ``name`` that died on this host without saying so.

    A SIGKILLed worker leaves its registration behind for RQ's worker TTL (minutes), and RQ
    refuses to start another worker under that name, so a supervisor restarting a named
    worker after a crash would fail. Only a registration of this host whose process is gone,
    or is this one (an RQ worker of this process that lost Redis before it could deregister),
    is removed; a live worker of that name still makes the new one refuse to start.
    """
    key = f"{worker_cls.redis_worker_namespace_prefix}{name}"
    if not connection.exists(key):
        return False
    old = worker_cls.find_by_key(key, connection=connection, serializer=StrictJSONSerializer)
    if old is None or old.hostname != socket.gethostname() or old.pid is None:
        return False
    if int(old.pid) != os.getpid() and _pid_alive(int(old.pid)):
        return False
    old.register_death()
    log.warning("removed the registration of dead worker %s (pid %s)", name, old.pid)
    return True


def wait_for_redis(connection: Any, stop: threading.Event) -> bool:
    """Ask Redis with doubling waits until it answers (True) or a stop is requested (False)."""
    from redis.exceptions import RedisError

    delay = RECONNECT_FIRST_S
    while not stop.wait(delay):
        try:
            connection.ping()
        except RedisError as exc:
            log.warning("Redis unreachable (%s); next try in %.2f s", exc, delay)
            delay = min(2 * delay, RECONNECT_MAX_S)
            continue
        return True
    return False


def _stop_on_signals(stop: threading.Event) -> None:
    """Make SIGTERM and SIGINT only set ``stop``, until the next RQ worker installs its own."""

    def handler(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def connect_for_serving(settings: Settings, queues: list[str]) -> Any:
    """Check the queue names and reach Redis: the connection, or ConfigurationError."""
    unknown = sorted(set(queues) - set(QUEUE_KINDS))
    if unknown:
        raise ConfigurationError(f"unknown queues {unknown}; known: {list(QUEUE_KINDS)}")
    from redis import Redis
    from redis.exceptions import RedisError

    connection = Redis.from_url(settings.redis_url)
    try:
        connection.ping()
    except RedisError as exc:
        raise ConfigurationError(f"cannot reach Redis at {settings.redis_url}: {exc}") from None
    return connection


def run_worker(
    settings: Settings,
    *,
    queues: list[str],
    arch: str = "cpu",
    name: str | None = None,
    burst: bool = False,
    taichi: bool = True,
) -> int:
    """Serve jobs from ``queues`` (``cpu``/``gpu``) until stopped; the jobs run."""
    from rq import Queue

    connection = connect_for_serving(settings, queues)
    store = Store.from_settings(settings, migrate=False)
    ctx = WorkerContext(settings=settings, store=store, queues=list(queues), arch=arch)
    if name:
        ctx.name = name
    stop = threading.Event()
    _stop_on_signals(stop)  # a stop during the warm-up ends the worker cleanly
    ctx.warm_up(taichi=taichi)
    install(ctx)
    rq_queues = [
        Queue(
            queue_name(settings.queue_prefix, q),
            connection=connection,
            serializer=StrictJSONSerializer,
        )
        for q in queues
    ]
    worker_cls = _worker_class()
    ctx.report("idle")
    ctx.start_heartbeat()
    from rq.exceptions import StopRequested

    try:
        while True:
            served = _serve(worker_cls, ctx, rq_queues, connection, stop, burst=burst)
            if served or stop.is_set():
                break
            _stop_on_signals(stop)  # RQ's handlers would talk to the Redis that is gone
            if not wait_for_redis(connection, stop):
                break
            log.warning("Redis is back; worker %s starts again", ctx.name)
    except StopRequested:  # a stop signal between two RQ loops, none running to catch it
        pass
    finally:
        ctx.stop_heartbeat()
        store.dispose()
    return ctx.jobs_done


def _serve(
    worker_cls: type[Any],
    ctx: WorkerContext,
    rq_queues: list[Any],
    connection: Any,
    stop: threading.Event,
    *,
    burst: bool,
) -> bool:
    """One RQ worker's life: True when it ended as asked (stop, burst), False if Redis went."""
    from redis.exceptions import ConnectionError as RedisConnectionError
    from redis.exceptions import TimeoutError as RedisTimeoutError

    try:
        clear_dead_registration(worker_cls, ctx.name, connection)
        worker = worker_cls(
            rq_queues, name=ctx.name, connection=connection, serializer=StrictJSONSerializer
        )
        worker.context = ctx
        worker.stop_requested = stop
        log.info("worker %s listening on %s", ctx.name, [q.name for q in rq_queues])
        worker.work(burst=burst, logging_level="WARNING")
    except (RedisConnectionError, RedisTimeoutError) as exc:
        log.warning("worker %s lost Redis: %s", ctx.name, exc)
        return False
    return burst or stop.is_set() or not worker.lost_redis
