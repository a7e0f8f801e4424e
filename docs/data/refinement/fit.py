"""``level_cells`` fit for natural seeds (docs/studies/refinement.md §3.3): the fewest even
cells of level 0 whose finer block holds each of natural5000's first 14 specimens (seed00,
seed10, …, seed130) on 41³ at 2 levels, under the ``shell``, ``paper`` and ``natural``
mass models (the centre of mass, and so the seed's reach about it, moves with the mass).
The fit alone, as the simulator does it before the fluid is built (``check_fit``, the
grid's rule, then ``fit_level_cells``): no flight. A seed refused says by what: ``grid``
(it does not fit 41³ even on one level) or ``block`` (it fits the grid but no finer block
of it: the largest, 34 cells, leaves 15 level-0 cells with the margin). One JSON object:

    PYTHONPATH=. .venv/bin/python docs/data/refinement/fit.py > docs/data/refinement/fit.json

The library is looked for at ``../shared/seeds/natural5000``, as the tests look for it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from shared.errors import InfeasibleDesign
from shared.nesting import most_level_cells, nest
from shared.schemas import ShapeWeights, SimulationSpec
from shared.shapes.library import load_library
from shared.shapes.seed import shoot_seed
from shared.sim.checks import check_fit, fit_level_cells
from shared.sim.masses import mass_model

LIBRARY = Path("../shared/seeds/natural5000")
KEYS = tuple(f"seed{k}0" for k in range(14))
MASS_MODELS = ("shell", "paper", "natural")
GRID, LEVELS = 41, 2


def main() -> None:
    library = load_library(str(LIBRARY), search_dirs=[])
    default = nest(GRID, LEVELS).cells[-1]
    rows: list[dict[str, Any]] = []
    for key in KEYS:
        seed = shoot_seed(library, ShapeWeights(weights={key: 1.0}))
        row: dict[str, Any] = {"key": key}
        for name in MASS_MODELS:
            spec = SimulationSpec(grid=GRID, levels=LEVELS, level_cells="fit", mass_model=name)
            radius = float(mass_model(seed.mesh, seed.nut, spec).radius)
            cell: dict[str, Any] = {"radius_cells": radius / spec.dx}
            try:
                check_fit(radius, spec)
            except InfeasibleDesign as exc:
                cell |= {"level_cells": None, "refused_by": "grid", "refused": str(exc)}
            else:
                try:
                    cell["level_cells"] = fit_level_cells(radius, spec).level_cells
                except InfeasibleDesign as exc:
                    cell |= {"level_cells": None, "refused_by": "block", "refused": str(exc)}
            row[name] = cell
        rows.append(row)
    fitted = [r[m]["level_cells"] for r in rows for m in MASS_MODELS]
    ok = [k for k in fitted if k is not None]
    print(
        json.dumps(
            {
                "library": "natural5000",
                "grid": GRID,
                "levels": LEVELS,
                "mass_models": list(MASS_MODELS),
                "default_level_cells": default,
                "most_level_cells": most_level_cells(GRID),
                "fitted_range": [min(ok), max(ok)] if ok else None,
                "refused": len(fitted) - len(ok),
                "seeds": rows,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
