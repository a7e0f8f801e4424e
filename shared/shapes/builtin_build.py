"""Making the built-in library: the procedural targets fitted by Log* onto the disk template.

``samara library build --out DIR`` runs :func:`build_builtin_library`; its output, committed
under ``shared/shapes/builtin/`` (written there only with ``--replace-builtin``), is what lets
samara run with no external data. The build is
deterministic (fixed targets, zero initial momenta, deterministic kernels).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from shared.shapes.fit_settings import FitResult, FitSettings
from shared.shapes.fitting import fit_momentum
from shared.shapes.library import write_library
from shared.shapes.template import disk_template

BUILTIN_TEMPLATE_RADIUS = 0.9
"""Radius of the built-in library's disk template, template units. Wings grow from the rim,
and template points closer than about one kernel width σ = 0.6 move together: at the natural
template's radius 0.54 the five-winged target's rim spacing, 2π·0.54/5 ≈ 0.68 ≈ σ, merged
its fit into three wings (0.75 still gives four). At 0.9 (spacing 1.13 ≈ 1.9σ) all five
separate, and no fit folds where the wider centre is drawn into the nut (a radius of 1.0
did: 27 and 4 intersecting pairs in the single- and paired-wing fits)."""

BUILTIN_TEMPLATE_RINGS = 16
"""Rings of the built-in template (817 vertices, edge ≈ 0.034 ≪ σ)."""

StageFn = Callable[[str, int, int], Any]
"""on_target(name, index, count) -> a progress callback for that target's fit (or None)."""


def build_builtin_library(
    out: Path,
    settings: FitSettings = FitSettings(),
    on_target: StageFn | None = None,
) -> dict[str, FitResult]:
    """Fit every procedural target and write the library folder ``out``; returns the fits."""
    from shared.shapes.procedural import procedural_targets

    template = disk_template(BUILTIN_TEMPLATE_RADIUS, BUILTIN_TEMPLATE_RINGS)
    targets = procedural_targets()
    results: dict[str, FitResult] = {}
    for index, (name, target) in enumerate(targets.items()):
        progress = on_target(name, index, len(targets)) if on_target else None
        results[name] = fit_momentum(template, target, settings, progress=progress)
    species = {name: (i, f"procedural {name}", 0) for i, name in enumerate(results)}
    write_library(out, template, {k: r.momentum for k, r in results.items()}, species)
    return results
