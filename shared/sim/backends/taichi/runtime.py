"""Taichi initialisation, once per process, on first use (never at import)."""

from __future__ import annotations

import contextlib
import sys
import threading

from shared.errors import ConfigurationError
from shared.schemas import Arch

_lock = threading.Lock()
_initialised: tuple[str, int | None] | None = None


def ensure_taichi(arch: Arch = "cpu", threads: int | None = None) -> str:
    """Initialise Taichi for this process if it is not yet, and return the arch in use.

    ``arch``: ``cpu``, ``cuda`` or ``auto`` (cuda where a device answers, else cpu).
    ``threads``: CPU worker threads (None: all cores). Taichi can only be initialised once
    per process here: a second call with another arch or thread count raises
    :class:`ConfigurationError` rather than silently resetting every field (kernels and
    fields of the first initialisation would be lost).
    """
    global _initialised
    with _lock:
        if _initialised is not None:
            if _initialised != (arch, threads) and arch != "auto":
                used_arch, used_threads = _initialised
                if arch != used_arch or (threads is not None and threads != used_threads):
                    raise ConfigurationError(
                        f"Taichi already runs on {used_arch} with {used_threads} threads in "
                        f"this process; cannot switch to {arch} with {threads}"
                    )
            return _initialised[0]
        # Taichi prints its banner (at import) and its arch (in ti.init) on stdout, which
        # belongs to the caller's own output (one JSON object for --json commands).
        with contextlib.redirect_stdout(sys.stderr):
            return _init_taichi(arch, threads)


def _init_taichi(arch: Arch, threads: int | None) -> str:
    """Import and initialise Taichi (the caller holds the lock); return the arch in use."""
    global _initialised
    import taichi as ti

    kwargs: dict[str, object] = {
        "default_fp": ti.f32,
        "offline_cache": True,
        "log_level": ti.WARN,
        "random_seed": 0,
    }
    if threads is not None:
        kwargs["cpu_max_num_threads"] = int(threads)
    want_cuda = arch == "cuda" or (arch == "auto" and _cuda_driver_present())
    if want_cuda:
        try:
            ti.init(arch=ti.cuda, **kwargs)
        except Exception as exc:  # Taichi raises its own RuntimeError types
            raise ConfigurationError(f"Taichi could not start on cuda: {exc}") from exc
        # without a usable device Taichi falls back to the CPU by itself
        used = "cuda" if ti.lang.impl.current_cfg().arch == ti.cuda else "cpu"
        if arch == "cuda" and used != "cuda":
            raise ConfigurationError("arch cuda was asked for but no CUDA device answered")
    else:
        ti.init(arch=ti.cpu, **kwargs)
        used = "cpu"
    _initialised = (used, threads)
    return used


def _cuda_driver_present() -> bool:
    """Whether a CUDA driver library exists (``ti.gpu`` probing without one can crash)."""
    import ctypes.util

    return ctypes.util.find_library("cuda") is not None
