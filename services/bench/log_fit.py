"""The Log* protocol behind ``samara bench log-fit``: every target of
:func:`shared.shapes.log_protocol.protocol_targets` fitted from its library (its whole
species withheld for a library seed), with its distance (the returned momentum's own Exp*
against the target, both ways, over the target's diagonal) and its time.

Each fit runs in this process on the threads torch is given (``torch.get_num_threads``,
reported); the figures are the fits' own wall-clock seconds.
"""

from __future__ import annotations

import os
import platform
import statistics
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from shared.shapes.fitting import UNSEEN, FitSettings, fit_momentum
from shared.shapes.library import SeedLibrary
from shared.shapes.log_protocol import ProtocolTarget, protocol_targets

MEDIAN_GOAL = 0.01
"""The protocol's bar: the median fit within 1 % of the target's diagonal."""

WORST_GOAL = 0.02
"""... and none beyond 2 %."""

SECONDS_GOAL = 120.0
"""... each in two minutes on two cores."""


def fit_target(
    library: SeedLibrary, target: ProtocolTarget, settings: FitSettings = UNSEEN
) -> dict[str, Any]:
    """Fit one protocol target; its row of the report."""
    from dataclasses import asdict

    momenta = {k: m for k, m in library.momenta.items() if k not in target.withhold}
    result = fit_momentum(library.template, target.mesh, settings, library=momenta)
    return {
        "name": target.name,
        "kind": target.kind,
        "species": target.species,
        "withheld": list(target.withhold),
        "target_vertices": target.mesh.n_vertices,
        "relative_distance": result.relative_distance,
        "seconds": result.seconds,
        "iterations": result.iterations,
        "kinetic_energy": result.kinetic_energy,
        "blend": {k: w for k, w in result.blend.items() if w > 0},
        "stages": [asdict(s) for s in result.stages],
    }


def log_fit_benchmark(
    library: SeedLibrary,
    names: list[str] | None = None,
    backend: str = "auto",
    on_target: Callable[[str, int, int], None] | None = None,
) -> dict[str, Any]:
    """Fit the protocol's targets (those in ``names``, or all); the report with its summary."""
    import torch

    targets = protocol_targets(library)
    if names:
        known = {t.name for t in targets}
        missing = sorted(set(names) - known)
        if missing:
            from shared.errors import UnknownKey

            raise UnknownKey(
                f"no protocol target {', '.join(missing)} (targets: {', '.join(sorted(known))})"
            )
        targets = [t for t in targets if t.name in names]
    settings = replace(UNSEEN, backend=backend)
    rows = []
    for index, target in enumerate(targets):
        if on_target is not None:
            on_target(target.name, index, len(targets))
        rows.append(fit_target(library, target, settings))
    distances = [r["relative_distance"] for r in rows]
    seconds = [r["seconds"] for r in rows]
    return {
        "library": library.name,
        "threads": torch.get_num_threads(),
        "cpus": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "settings": {k: v for k, v in settings.__dict__.items() if k != "backend"},
        "targets": rows,
        "summary": {
            "count": len(rows),
            "median_relative_distance": statistics.median(distances) if rows else None,
            "max_relative_distance": max(distances, default=None),
            "max_seconds": max(seconds, default=None),
            "median_goal": MEDIAN_GOAL,
            "worst_goal": WORST_GOAL,
            "seconds_goal": SECONDS_GOAL,
        },
    }
