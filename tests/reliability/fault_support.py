"""A pool of real samara processes for the fault suite: workers, a server, a TCP proxy.

Every pool has its own Postgres database, its own queue prefix in the Redis database kept for
this suite (``FAULT_REDIS_URL``), and writes its processes' logs under the test's tmp_path.
The helpers poll with deadlines: nothing here waits unbounded.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import httpx
import pytest
from service_support import postgres_database, redis_or_skip

from shared.config import Settings
from shared.store import Store, samples, tasks

SAMARA = Path(sys.executable).with_name("samara")
REDIS_SERVER = shutil.which("redis-server")

FAULT_REDIS_URL = "redis://127.0.0.1:6379/12"
"""The Redis database of the fault suite: its flush test empties this database only (a
FLUSHALL would also wipe the queues of other test runs sharing this Redis)."""

T = TypeVar("T")


def wait_for(check: Callable[[], T | None], timeout_s: float, what: str, every: float = 0.1) -> T:
    """Poll ``check`` until it returns something truthy; fail the test after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = check()
        if value:
            return value
        time.sleep(every)
    pytest.fail(f"timed out after {timeout_s:.0f} s waiting for {what}")


def wait_until_serving(root: str, timeout_s: float = 90) -> None:
    """Wait for ``samara serve`` at ``root`` to answer its health check."""

    def healthy() -> bool:
        try:
            return httpx.get(f"{root}/healthz", timeout=2).status_code == 200
        except httpx.HTTPError:
            return False

    wait_for(healthy, timeout_s, "samara serve to answer", every=0.3)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Pool:
    """Environment, store and processes of one fault test."""

    tmp: Path
    database_url: str
    prefix: str
    env: dict[str, str]
    redis_url: str = FAULT_REDIS_URL
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)

    @property
    def settings(self) -> Settings:
        return Settings(
            data_dir=self.tmp,
            database_url=self.env["SAMARA_DATABASE_URL"],
            redis_url=self.redis_url,
            queue_prefix=self.prefix,
            poll_s=0.05,
            lease_s=float(self.env["SAMARA_LEASE_S"]),
            heartbeat_s=float(self.env["SAMARA_HEARTBEAT_S"]),
            job_retries=int(self.env["SAMARA_JOB_RETRIES"]),
            job_kind="noop",
        )

    def store(self) -> Store:
        return Store.from_settings(self.settings)

    def start(self, name: str, *args: str, **env: str) -> subprocess.Popen[bytes]:
        log = (self.tmp / f"{name}.log").open("ab")
        proc = subprocess.Popen(
            [str(SAMARA), *args], env={**self.env, **env}, stdout=log, stderr=subprocess.STDOUT
        )
        self.procs[name] = proc
        return proc

    def worker(self, name: str, **env: str) -> subprocess.Popen[bytes]:
        return self.start(name, "worker", "--processes", "1", "--no-taichi", "--name", name, **env)

    def kill(self, name: str) -> None:
        proc = self.procs.pop(name)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)

    def log(self, name: str) -> str:
        path = self.tmp / f"{name}.log"
        return path.read_text(errors="replace")[-3000:] if path.exists() else ""

    def stop_all(self) -> None:
        for proc in self.procs.values():
            proc.terminate()
        for proc in self.procs.values():
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=5)
        self.procs.clear()

    def token(self, owner: str = "ana") -> str:
        made = subprocess.run(
            [str(SAMARA), "token", "create", "--owner", owner, "--json"],
            env=self.env,
            capture_output=True,
            text=True,
            timeout=60,
            check=True,
        )
        return str(json.loads(made.stdout)["token"])


@contextmanager
def pool(tmp_path: Path, redis_url: str = FAULT_REDIS_URL, **env: str) -> Iterator[Pool]:
    """A fresh Postgres database, queue prefix and environment; stops every process after."""
    redis = redis_or_skip(redis_url)
    prefix = f"rel-{uuid.uuid4().hex[:8]}"
    with postgres_database() as url:
        base = {
            **os.environ,
            "SAMARA_DATA_DIR": str(tmp_path),
            "SAMARA_DATABASE_URL": url,
            "SAMARA_REDIS_URL": redis_url,
            "SAMARA_QUEUE_PREFIX": prefix,
            "SAMARA_JOB_KIND": "noop",
            "SAMARA_POLL_S": "0.05",
            "SAMARA_HEARTBEAT_S": "0.5",
            "SAMARA_LEASE_S": "4",
            "SAMARA_JOB_RETRIES": "2",
            **env,
        }
        p = Pool(tmp=tmp_path, database_url=url, prefix=prefix, env=base, redis_url=redis_url)
        Store.from_settings(p.settings).dispose()  # migrate once, before any process starts
        try:
            yield p
        finally:
            p.stop_all()
    for key in redis.scan_iter(f"*{prefix}*"):
        redis.delete(key)


class PrivateRedis:
    """A ``redis-server`` of the test's own on a free loopback port, that can be restarted.

    Nothing persists (``--save "" --appendonly no``): a restart comes back empty, as after a
    FLUSHALL. Only this server is flushed and shut down, never the shared one.
    """

    def __init__(self, tmp: Path) -> None:
        self.dir = tmp / "redis"
        self.dir.mkdir(exist_ok=True)
        self.port = free_port()
        self.url = f"redis://127.0.0.1:{self.port}/0"
        self.proc: subprocess.Popen[bytes] | None = None

    def start(self) -> None:
        assert REDIS_SERVER is not None  # private_redis skips without it
        log = (self.dir / "redis.log").open("ab")
        self.proc = subprocess.Popen(
            [
                REDIS_SERVER,
                "--port",
                str(self.port),
                "--bind",
                "127.0.0.1",
                "--save",
                "",
                "--appendonly",
                "no",
                "--dir",
                str(self.dir),
            ],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        wait_for(self._answers, 10, f"redis-server on port {self.port}", every=0.05)

    def flushall_and_shutdown(self) -> None:
        """FLUSHALL then SHUTDOWN NOSAVE: the server is gone and will come back empty."""
        from redis import Redis
        from redis.exceptions import ConnectionError as RedisConnectionError

        client = Redis.from_url(self.url)
        client.flushall()
        with contextlib.suppress(RedisConnectionError):  # the server drops us as it stops
            client.shutdown(nosave=True)
        self.wait_stopped()

    def wait_stopped(self) -> None:
        if self.proc is not None:
            self.proc.wait(timeout=10)
            self.proc = None

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5)
            self.proc = None

    def _answers(self) -> bool:
        from redis import Redis
        from redis.exceptions import ConnectionError as RedisConnectionError

        try:
            return bool(Redis.from_url(self.url, socket_timeout=1).ping())
        except RedisConnectionError:
            return False


@contextmanager
def private_redis(tmp: Path) -> Iterator[PrivateRedis]:
    """A private, restartable Redis (skips when ``redis-server`` is not installed)."""
    if REDIS_SERVER is None:
        pytest.skip("redis-server is not installed")
    server = PrivateRedis(tmp)
    server.start()
    try:
        yield server
    finally:
        server.stop()


@contextmanager
def coordinator_thread(store: Store, settings: Settings, **kwargs: Any) -> Iterator[Any]:
    """The coordinator with the RQ executor, driving in a thread of the test process."""
    from services.coordinator import Coordinator
    from services.executors import RQExecutor

    executor = RQExecutor(settings)
    coordinator = Coordinator(store, executor, settings, **kwargs)
    stop = threading.Event()
    thread = threading.Thread(target=coordinator.run, args=(stop,), daemon=True)
    thread.start()
    try:
        yield coordinator
    finally:
        stop.set()
        thread.join(timeout=30)
        executor.close()


def task_rows(store: Store, task_id: str) -> list[Any]:
    with store.reader() as s:
        return list(samples.task_samples(s, task_id))


def task_row(store: Store, task_id: str) -> Any:
    with store.reader() as s:
        return tasks.get_task(s, task_id)


def finished(store: Store, task_id: str) -> Any:
    row = task_row(store, task_id)
    return row if row.status in ("done", "failed", "cancelled") else None


class TcpProxy:
    """A loopback TCP proxy to a server, that can be cut (every connection reset) and restored.

    Cutting it is a database outage as the clients see it: open connections die and new ones
    are refused until :meth:`restore`.
    """

    def __init__(self, target_port: int, target_host: str = "127.0.0.1") -> None:
        self.target = (target_host, target_port)
        self.port = free_port()
        self._listener: socket.socket | None = None
        self._conns: list[socket.socket] = []
        self._lock = threading.Lock()

    def restore(self) -> None:
        listener = socket.socket()
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind(("127.0.0.1", self.port))
        listener.listen(64)
        self._listener = listener
        threading.Thread(target=self._accept, args=(listener,), daemon=True).start()

    def cut(self) -> None:
        if self._listener is not None:
            self._listener.close()
            self._listener = None
        with self._lock:
            conns, self._conns = self._conns, []
        for conn in conns:
            with contextlib.suppress(OSError):
                conn.shutdown(socket.SHUT_RDWR)
            conn.close()

    def _accept(self, listener: socket.socket) -> None:
        while True:
            try:
                client, _ = listener.accept()
            except OSError:
                return
            try:
                server = socket.create_connection(self.target, timeout=5)
            except OSError:
                client.close()
                continue
            server.settimeout(None)
            with self._lock:
                self._conns += [client, server]
            for a, b in ((client, server), (server, client)):
                threading.Thread(target=self._pipe, args=(a, b), daemon=True).start()

    @staticmethod
    def _pipe(src: socket.socket, dst: socket.socket) -> None:
        try:
            while data := src.recv(65536):
                dst.sendall(data)
        except OSError:
            pass
        finally:
            for s in (src, dst):
                with contextlib.suppress(OSError):
                    s.close()
