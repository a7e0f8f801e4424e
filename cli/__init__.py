"""The ``samara`` command line.

Each topic module registers its commands on the sub-apps of :mod:`cli.apps`;
importing them here assembles the tree. Settings are built here, at the edge, and passed
down; nothing below reads the environment.
"""

from __future__ import annotations

import importlib

from cli.apps import app

_TOPICS = (
    "library",
    "shape",
    "shape_check",
    "simulate",
    "bench_shoot",
    "bench_quality",
    "bench_log_fit",
    "bench_flight",
    "demo",
    "optimize",
    "study",
    "paper",
    "compare",
    "service",
    "tasks",
    "report",
)
"""Modules of this package that add commands."""


def _assemble() -> None:
    for name in _TOPICS:
        importlib.import_module(f"cli.{name}")


def main() -> None:
    """Entry point of the ``samara`` console script."""
    from shared.threads import prefer_passive_waiting

    prefer_passive_waiting()  # before torch or the native kernels load an OpenMP runtime
    _assemble()
    app()
