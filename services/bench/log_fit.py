"""The Log* protocol behind ``samara bench log-fit``: every target of
:func:`shared.shapes.log_protocol.protocol_targets` fitted from its library (its whole
species withheld for a library seed), with its distance (the returned momentum's own Exp*
against the target, both ways, over the target's diagonal) and its time.

With one worker each fit runs in this process on the threads torch is given
(``torch.get_num_threads``, reported); with several, each worker is a process of one thread
that fits one target at a time, as a pool's workers would, and the targets are shared out
among them. The figures are the fits' own wall-clock seconds either way.
"""

from __future__ import annotations

import os
import platform
import statistics
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from shared.shapes.fit_settings import UNSEEN, FitSettings
from shared.shapes.fitting import fit_momentum
from shared.shapes.library import SeedLibrary
from shared.shapes.log_protocol import ProtocolTarget, protocol_names, protocol_targets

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
        "cpu_seconds": result.cpu_seconds,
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
    workers: int = 1,
) -> dict[str, Any]:
    """Fit the protocol's targets (those in ``names``, or all) in ``workers`` processes; the
    report with its summary, its rows in the protocol's order. ``on_target(name, index,
    total)`` is called as each fit starts (one worker) or ends (several)."""
    import torch

    from shared.errors import InvalidInput

    if workers < 1:
        raise InvalidInput(f"workers must be at least 1, got {workers}")
    if workers > 1 and library.path is None:
        raise InvalidInput("fitting in several workers needs a library loaded from a folder")

    protocol = protocol_names(library)
    if names:
        missing = sorted(set(names) - set(protocol))
        if missing:
            from shared.errors import UnknownKey

            raise UnknownKey(
                f"no protocol target {', '.join(missing)} (targets: {', '.join(sorted(protocol))})"
            )
    targets = protocol_targets(library, names=names or None)
    settings = replace(UNSEEN, backend=backend)
    if workers == 1:
        rows = []
        for index, target in enumerate(targets):
            if on_target is not None:
                on_target(target.name, index, len(targets))
            rows.append(fit_target(library, target, settings))
    else:
        rows = _fit_in_workers(library, targets, settings, workers, on_target)
    return {
        "library": library.name,
        "workers": workers,
        "threads": torch.get_num_threads() if workers == 1 else 1,
        "cpus": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "settings": _settings_json(settings),
        "protocol": protocol,
        "targets": rows,
        "summary": summarise(rows),
    }


_WORKER_LIBRARY: SeedLibrary | None = None
"""The library a worker process of :func:`_fit_in_workers` loaded at its start."""


def _start_worker(folder: str) -> None:
    """A worker process's start: one thread (set before an OpenMP runtime or torch loads, so
    each fit's arithmetic is one thread's), then its own copy of the library."""
    os.environ["OMP_NUM_THREADS"] = "1"
    from shared.shapes.library import load_library
    from shared.threads import limit_torch_threads, prefer_passive_waiting

    prefer_passive_waiting()
    import torch  # noqa: F401  (loaded here so that the cap below reaches it)

    limit_torch_threads(1)
    global _WORKER_LIBRARY
    _WORKER_LIBRARY = load_library(Path(folder))


def _fit_in_worker(target: ProtocolTarget, settings: FitSettings) -> dict[str, Any]:
    """One target's row, fitted in a worker process on the library it loaded."""
    assert _WORKER_LIBRARY is not None  # set by _start_worker
    return fit_target(_WORKER_LIBRARY, target, settings)


def _fit_in_workers(
    library: SeedLibrary,
    targets: list[ProtocolTarget],
    settings: FitSettings,
    workers: int,
    on_target: Callable[[str, int, int], None] | None,
) -> list[dict[str, Any]]:
    """The rows of ``targets`` fitted by ``workers`` processes at a time, a fresh one for each
    target (spawned: a fork would carry this process's threads and torch state; fresh: a
    process that has fitted one target keeps its peak memory, and a remeshed target's fit
    peaks at several GB), in the targets' order."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        workers,
        mp_context=context,
        initializer=_start_worker,
        initargs=(str(library.path),),
        max_tasks_per_child=1,
    ) as pool:
        futures = {pool.submit(_fit_in_worker, t, settings): i for i, t in enumerate(targets)}
        rows: list[dict[str, Any] | None] = [None] * len(targets)
        for done, future in enumerate(as_completed(futures)):
            index = futures[future]
            rows[index] = future.result()
            if on_target is not None:
                on_target(targets[index].name, done, len(targets))
    return [row for row in rows if row is not None]


def _settings_json(settings: FitSettings) -> dict[str, Any]:
    """The settings as they read back from JSON (tuples as lists)."""
    import json

    return dict(
        json.loads(json.dumps({k: v for k, v in settings.__dict__.items() if k != "backend"}))
    )


def merge_reports(old: dict[str, Any], new: dict[str, Any]) -> dict[str, Any]:
    """``old`` with the targets of ``new`` put in (replacing any of the same name), the
    summary recomputed; the two must come from the same library and settings."""
    from shared.errors import InvalidInput

    if old.get("library") != new["library"] or old.get("settings") != new["settings"]:
        raise InvalidInput("the reports to merge come from different libraries or settings")
    rows = {r["name"]: r for r in old["targets"]}
    rows.update({r["name"]: r for r in new["targets"]})
    merged = {**new, "targets": list(rows.values())}
    merged.pop("command", None)
    merged["summary"] = summarise(merged["targets"])
    return merged


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The report's summary of its targets' rows."""
    distances = [r["relative_distance"] for r in rows]
    seconds = [r["seconds"] for r in rows]
    return {
        "count": len(rows),
        "median_relative_distance": statistics.median(distances) if rows else None,
        "max_relative_distance": max(distances, default=None),
        "max_seconds": max(seconds, default=None),
        "max_cpu_seconds": max((r.get("cpu_seconds", float("nan")) for r in rows), default=None),
        "median_goal": MEDIAN_GOAL,
        "worst_goal": WORST_GOAL,
        "seconds_goal": SECONDS_GOAL,
    }


def markdown_page(report: dict[str, Any], command: str) -> str:
    """docs/studies/log-fit.md: the table of every target of a report, and its command."""
    s = report["summary"]
    lines = [
        "# Log* on unseen shapes: the protocol",
        "",
        "Generated from `log-fit.json` beside this page by",
        "",
        f"    {command}",
        "",
        "Targets: one seed of every species of the library, fitted with its whole species",
        "withheld; shapes shot from random smooth momenta with the library's median kinetic",
        "energy, their z components scaled by 0.3, 1, 1, 2.5 and 4 (random1 to random4 move",
        "the disk far out of its plane); random0 subdivided and random3 simplified to another",
        "vertex count. Distance: mean surface distance of the returned momentum's own Exp* to",
        "the target, both ways, over the target's bounding-box diagonal. `seconds` is the",
        "fit's wall-clock time, `cpu s` its processor time over all threads",
        f"({report['threads']} threads, {report['cpus']} CPUs; on a loaded machine the",
        "wall-clock time counts the waits). Each stage's width in `log-fit.json` is the",
        "settings' or twice the distance of the nearest shape so far, whichever is wider;",
        "the answer is the nearest stage's.",
        "",
        "| target | kind | vertices | distance | seconds | cpu s | iterations | blend |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | --- |",
    ]
    rows = report["targets"]
    for r in rows:
        blend = ", ".join(f"{k} {w:.2f}" for k, w in sorted(r["blend"].items())) or "none"
        lines.append(
            f"| {r['name']} | {r['kind']} | {r['target_vertices']} | "
            f"{100 * r['relative_distance']:.2f} % | {r['seconds']:.0f} | "
            f"{r.get('cpu_seconds', float('nan')):.0f} | {r['iterations']} | {blend} |"
        )
    missing = [n for n in report.get("protocol", []) if n not in {r["name"] for r in rows}]
    lines += [
        "",
        f"{s['count']} targets: median {100 * s['median_relative_distance']:.2f} %, worst "
        f"{100 * s['max_relative_distance']:.2f} % (bars: median ≤ "
        f"{100 * s['median_goal']:.0f} %, none above {100 * s['worst_goal']:.0f} %); slowest "
        f"fit {s['max_seconds']:.0f} s wall-clock, {s['max_cpu_seconds']:.0f} s of processor "
        "time.",
        "",
    ]
    if missing:
        lines += [f"Not fitted in this report: {', '.join(missing)}.", ""]
    return "\n".join(lines)
