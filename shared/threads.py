"""CPU threads of one process: how many a simulation uses, and how idle ones wait.

A pool shares a machine's cores between processes: ``samara worker --processes N`` runs one
worker process per core and gives each job one thread, and a machine may run a
``samara simulate`` beside them. Two things decide whether that scales:

- **The thread count reaches the kernels.** A job's simulation runs on exactly the threads
  its worker was given (``Settings.cpu_threads``, passed down as ``RunOptions.threads``);
  ``None`` means every core this process may run on.
- **Idle OpenMP threads sleep.** With OpenMP's default policy a thread that finishes its
  share of a parallel loop spins for a while before it sleeps. Two processes whose teams
  spin against each other on the same cores each wait for the other's spinning threads to
  be descheduled: two 2-thread flights on 2 cores ran at a quarter of their speed. Passive
  waiting gives the core back at once; it costs nothing when a process has the cores to
  itself, since the native kernels' parallel loops are long (a whole lattice pass).
"""

from __future__ import annotations

import os
import sys

WAIT_POLICY_VARIABLE = "OMP_WAIT_POLICY"
"""The OpenMP setting read once, when the runtime library is loaded."""

PASSIVE = "PASSIVE"
"""Threads with no work sleep at once instead of spinning."""


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity mask, else the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def prefer_passive_waiting() -> None:
    """Make OpenMP threads sleep when idle, unless the user chose a policy.

    Must run before an OpenMP runtime is loaded (the native kernels' or torch's): the
    runtime reads the variable once, then.
    """
    os.environ.setdefault(WAIT_POLICY_VARIABLE, PASSIVE)


def limit_torch_threads(threads: int | None) -> None:
    """Cap torch's intra-op threads where torch is already loaded (Exp*, Log* use it);
    ``None``: every available core."""
    threads = available_cores() if threads is None else threads
    torch = sys.modules.get("torch")
    if torch is not None and torch.get_num_threads() != threads:
        torch.set_num_threads(threads)
