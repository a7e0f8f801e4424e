"""``samara worker --processes N``: N worker processes on one machine, kept running.

A machine's pool is one worker process per core, each running its jobs on one thread (see
:mod:`shared.threads`): processes share nothing, so N of them run N flights at the speed
of one. The supervisor starts them and looks after them:

- each child is spawned (not forked), readies its own simulator and serves the queues under
  its own name, in a session of its own so that a Ctrl-C in the terminal reaches only the
  supervisor; a child whose supervisor dies gets SIGTERM from the kernel;
- a child that dies without being asked (killed, crashed) is replaced; if children keep
  dying within ``FAST_DEATH_S`` of their start, the replacement waits, doubling up to
  ``RESTART_MAX_S``, so that a broken set-up does not spin;
- SIGTERM or SIGINT is passed on once to every child: each finishes its job (or hands it
  back after ``Settings.shutdown_grace_s``) and exits; a second signal is passed on too,
  and the children hand their jobs back at once;
- in burst mode a child that ends normally (its queues empty) is not replaced.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import multiprocessing
import os
import signal
import time
from dataclasses import dataclass, field
from typing import Any

from shared.config import Settings

log = logging.getLogger(__name__)

RESTART_FIRST_S = 0.5
"""Wait before replacing a child that died soon after it started; doubled while that goes on."""

RESTART_MAX_S = 30.0
"""Longest wait before replacing a child."""

FAST_DEATH_S = 30.0
"""A child that dies this soon after its start makes the next replacement wait longer."""

POLL_S = 0.2
"""How often the supervisor looks at its children."""

_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class WorkerOptions:
    """What every child of the pool serves, and how (the arguments of ``run_worker``)."""

    queues: list[str]
    arch: str = "cpu"
    burst: bool = False
    taichi: bool = True
    name: str | None = None
    """Base name; the children are ``name-0``, ``name-1``, … (None: host.pid.random each)."""


def serve(settings: Settings, options: WorkerOptions, index: int | None = None) -> int:
    """Run one worker in this process until it stops (``index``: its place in a pool, which
    names it ``name-index``); the jobs it did."""
    from worker.process import run_worker

    name = options.name if index is None or options.name is None else f"{options.name}-{index}"
    return run_worker(
        settings,
        queues=options.queues,
        arch=options.arch,
        name=name,
        burst=options.burst,
        taichi=options.taichi,
    )


def _child_main(settings_json: str, options: WorkerOptions, index: int) -> None:
    """Entry point of one child: its own session, SIGTERM if the supervisor dies, then serve."""
    os.setsid()
    with contextlib.suppress(OSError, AttributeError):  # Linux only; elsewhere orphans live on
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    serve(Settings.model_validate_json(settings_json), options, index)


@dataclass
class _Slot:
    index: int
    process: Any = None
    started: float = 0.0
    restart_at: float = 0.0
    backoff: float = RESTART_FIRST_S
    finished: bool = False
    """Ended normally in burst mode: not replaced."""


@dataclass
class Supervisor:
    """N children serving the same queues (see the module docstring)."""

    settings: Settings
    options: WorkerOptions
    processes: int
    _slots: list[_Slot] = field(default_factory=list)
    _stopping: bool = False
    restarts: int = 0
    """Children replaced so far."""

    def __post_init__(self) -> None:
        self._context = multiprocessing.get_context("spawn")
        self._settings_json = self.settings.model_dump_json()
        self._slots = [_Slot(i) for i in range(self.processes)]

    def _start(self, slot: _Slot) -> None:
        slot.process = self._context.Process(
            target=_child_main,
            args=(self._settings_json, self.options, slot.index),
            name=f"samara-worker-{slot.index}",
        )
        slot.process.start()
        slot.started = time.monotonic()
        log.info("worker process %d started (pid %s)", slot.index, slot.process.pid)

    def _on_signal(self, signum: int, frame: Any) -> None:
        self._stopping = True
        for slot in self._slots:  # each child is told once per signal
            if slot.process is not None and slot.process.is_alive():
                with contextlib.suppress(ProcessLookupError):
                    os.kill(slot.process.pid, signal.SIGTERM)

    def _reap(self, slot: _Slot, now: float) -> None:
        """Look at a child that ended: retire it, or schedule its replacement."""
        code = slot.process.exitcode
        slot.process.close()
        slot.process = None
        if self._stopping:
            return
        if self.options.burst and code == 0:
            slot.finished = True
            return
        lived = now - slot.started
        slot.backoff = (
            min(2 * slot.backoff, RESTART_MAX_S) if lived < FAST_DEATH_S else RESTART_FIRST_S
        )
        slot.restart_at = now + (slot.backoff if lived < FAST_DEATH_S else 0.0)
        log.warning(
            "worker process %d exited with %s after %.1f s; replaced in %.1f s",
            slot.index,
            code,
            lived,
            slot.restart_at - now,
        )
        self.restarts += 1

    def run(self) -> int:
        """Start the children and look after them until stopped (or, in burst mode, until
        all have ended); the number of children replaced."""
        previous = {s: signal.signal(s, self._on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            for slot in self._slots:
                self._start(slot)
            while True:
                now = time.monotonic()
                running = 0
                for slot in self._slots:
                    if slot.process is not None and slot.process.exitcode is not None:
                        self._reap(slot, now)
                    if slot.process is not None:
                        running += 1
                    elif not (slot.finished or self._stopping) and now >= slot.restart_at:
                        self._start(slot)
                        running += 1
                waiting = (
                    any(s.process is None and not s.finished for s in self._slots)
                    and not self._stopping
                )
                if running == 0 and not waiting:
                    return self.restarts
                time.sleep(POLL_S)
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)


def run_pool(settings: Settings, options: WorkerOptions, *, processes: int) -> int:
    """Run ``processes`` supervised worker processes (see :class:`Supervisor`)."""
    return Supervisor(settings, options, processes).run()
