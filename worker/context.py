"""The state a worker process keeps between jobs: store, warm caches, its lease heartbeat.

One ``WorkerContext`` lives per process. The RQ worker installs it at start-up
(:func:`install`) and the job functions find it with :func:`current`; the inline executor
builds one around the coordinator's own store.
"""

from __future__ import annotations

import logging
import os
import socket
import threading
import uuid
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

from shared.config import Settings
from shared.errors import ConfigurationError, LibraryError, SamaraError
from shared.store import Store, samples, workers

if TYPE_CHECKING:
    from shared.schemas import Arch

log = logging.getLogger(__name__)


def default_worker_name() -> str:
    """host.pid.random: unique across machines and restarts."""
    return f"{socket.gethostname()}.{os.getpid()}.{uuid.uuid4().hex[:6]}"


@dataclass
class WorkerContext:
    """Store, settings, identity and caches of one worker process."""

    settings: Settings
    store: Store
    name: str = field(default_factory=default_worker_name)
    queues: list[str] = field(default_factory=list)
    arch: str = "cpu"
    libraries: dict[str, Any] = field(default_factory=dict)
    """Seed libraries loaded so far, by reference: kept warm across jobs."""
    shape_cache: Any = None
    """The Exp* cache handed to ``evaluate_sample`` (keyed by a hash of the momentum)."""
    jobs_done: int = 0
    current_sample: str | None = None
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)
    _stop: threading.Event = field(default_factory=threading.Event, repr=False)
    _beat: threading.Thread | None = field(default=None, repr=False)

    def warm_up(self, *, taichi: bool) -> None:
        """Ready the simulator once for this process (``taichi``: the backend of
        ``Settings.kernels`` prepared for the worker's arch, e.g. the native CPU kernels built
        and loaded, or Taichi initialised), make the Exp* cache and load the built-in
        library, so that the first job pays none of it."""
        if taichi:
            from shared.sim.backends import select_backend

            arch = cast("Arch", self.arch)  # cpu or cuda: the CLI checks it
            backend = select_backend(self.settings.kernels, arch, self.settings.cpu_threads)
            self.arch = backend.arch or self.arch
            self._limit_threads()
        from shared.shapes.library import BUILTIN_NAME, load_library
        from shared.shapes.seed import ShapeCache

        self.shape_cache = ShapeCache()
        if taichi and BUILTIN_NAME not in self.libraries:
            try:  # most tasks use it; others are loaded (and kept) on their first job
                self.libraries[BUILTIN_NAME] = load_library(BUILTIN_NAME)
            except SamaraError as exc:
                log.warning("built-in library not loaded at start: %s", exc)

    def library(self, ref: str) -> Any:
        """The library a job names, kept warm by reference: ``builtin`` or a name from
        ``Settings.library_dirs``; ``sha256:<digest>`` from this machine's cache
        (``<data_dir>/libraries/<digest>``), fetched from the store and checked against the
        digest on a miss (``shared.shapes.library_cache``)."""
        if ref not in self.libraries:
            from shared.shapes.archive import is_content_ref, parse_content_ref

            if is_content_ref(ref):
                from shared.shapes.library_cache import CACHE_FOLDER
                from shared.store.libraries import cache_from_store

                digest = parse_content_ref(ref)
                if digest is None:
                    raise LibraryError(f"library {ref!r}: sha256: and 64 lower-case hex digits")
                cache = cache_from_store(
                    self.store,
                    self.settings.data_dir / CACHE_FOLDER,
                    self.settings.limits.max_library_bytes,
                )
                self.libraries[ref] = cache.load(digest)
            else:
                from shared.shapes.library import load_library

                # Job payloads come from the network: library names only, never paths.
                self.libraries[ref] = load_library(
                    ref, self.settings.library_dirs, allow_paths=False
                )
        return self.libraries[ref]

    def _limit_threads(self) -> None:
        from shared.threads import limit_torch_threads

        limit_torch_threads(self.settings.cpu_threads)

    def run_options(self) -> Any:
        """How this worker's jobs fly (``RunOptions``): the backend of ``Settings.kernels`` on
        ``Settings.cpu_threads`` threads."""
        from shared.sim.simulator import RunOptions

        self._limit_threads()  # torch may have been loaded by the job before
        return RunOptions(threads=self.settings.cpu_threads, kernels=self.settings.kernels)

    @property
    def max_attempts(self) -> int:
        """Claims of one sample before it is given up: the first run plus the retries."""
        return self.settings.job_retries + 1

    def begin(self, sample_id: str) -> None:
        """Mark ``sample_id`` as this worker's current job (the heartbeat renews its lease).

        The worker row is refreshed by the heartbeat, not here: a no-op job would otherwise
        spend most of its time writing the workers panel.
        """
        with self._lock:
            self.current_sample = sample_id

    def end(self, *, counted: bool) -> None:
        """The current job is over (its result written, or handed back)."""
        with self._lock:
            self.current_sample = None
            if counted:
                self.jobs_done += 1

    def hand_back(self, reason: str) -> None:
        """Give the current sample's lease up now, so that another worker runs it at once."""
        with self._lock:
            sample_id = self.current_sample
        if sample_id is None:
            return
        with self.store.session() as s:
            samples.release(s, sample_id, self.name, error=f"handed back: {reason}")
        log.warning("worker %s handed back sample %s (%s)", self.name, sample_id, reason)

    def report(self, state: str) -> None:
        """Write this worker's row (the workers panel); failures only log."""
        try:
            with self.store.session() as s:
                workers.report_worker(
                    s,
                    name=self.name,
                    host=socket.gethostname(),
                    pid=os.getpid(),
                    queues=self.queues,
                    arch=self.arch,
                    state=state,
                    current_sample=self.current_sample,
                    jobs_done=self.jobs_done,
                )
        except Exception:  # a heartbeat must never take the worker down
            log.exception("worker %s could not report itself", self.name)

    def _heartbeat_loop(self) -> None:
        while not self._stop.wait(self.settings.heartbeat_s):
            with self._lock:
                sample_id = self.current_sample
            try:
                if sample_id is not None:
                    with self.store.session() as s:
                        samples.heartbeat(s, sample_id, self.name, lease_s=self.settings.lease_s)
            except Exception:
                log.exception("worker %s could not renew its lease", self.name)
            self.report("busy" if sample_id else "idle")

    def start_heartbeat(self) -> None:
        """Renew the current lease and the worker row every ``heartbeat_s`` seconds."""
        if self._beat is None:
            self._beat = threading.Thread(
                target=self._heartbeat_loop, name=f"heartbeat-{self.name}", daemon=True
            )
            self._beat.start()

    def stop_heartbeat(self) -> None:
        """Stop the heartbeat thread and mark the worker stopped."""
        self._stop.set()
        if self._beat is not None:
            self._beat.join(timeout=5)
            self._beat = None
        self.report("stopped")


_CURRENT: WorkerContext | None = None


def install(ctx: WorkerContext) -> None:
    """Make ``ctx`` the process's worker context (the job functions use it)."""
    global _CURRENT
    _CURRENT = ctx


def current() -> WorkerContext:
    """The process's worker context; ConfigurationError outside a worker process."""
    if _CURRENT is None:
        raise ConfigurationError("no worker context: run jobs through `samara worker`")
    return _CURRENT
