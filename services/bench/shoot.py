"""The Exp* benchmark (``samara bench shoot``): median seconds of shooting seed70 of the
natural templates (the built-in library's first seed without them), timed by
:func:`shared.shapes.benchmark.shoot_benchmark`."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def shoot_cases_benchmark(library_dirs: list[Path], repeats: int, backend: str) -> dict[str, Any]:
    """The benchmark's JSON payload; ``repeats`` timed runs of each 5000-vertex case."""
    from shared.errors import LibraryError
    from shared.shapes.benchmark import ShootCase, shoot_benchmark
    from shared.shapes.library import load_library

    cases = []
    for name, runs in (("natural5000", repeats), ("natural19768", max(1, repeats // 2 + 1))):
        try:
            lib = load_library(name, library_dirs)
        except LibraryError:
            continue
        seed = "seed70" if "seed70" in lib.momenta else lib.keys[0]
        cases.append(ShootCase(lib, seed, runs))
    if not cases:
        lib = load_library("builtin")
        cases.append(ShootCase(lib, lib.keys[0], repeats))
    return shoot_benchmark(cases, backend)
