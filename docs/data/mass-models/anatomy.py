"""The anatomy of the seven single-winged species of natural5000 (docs/studies/mass-models.md):
for each seed shot by Exp* alone (as `samara study fidelity` shoots it), what
`shared.sim.anatomy` finds on its surface (whether a bulb stands out, the vein's size) and,
under each of the `shell`, `paper` and `natural` mass models at the default spec, where the
nut and the centre of mass lie along the span. Nothing flies. One JSON object on stdout:

    PYTHONPATH=. nice -n 10 .venv/bin/python docs/data/mass-models/anatomy.py \
        > docs/data/mass-models/anatomy.json

The span: the longest principal axis of the shot mesh's vertices, from its end nearer the
origin of the shot shape's own coordinates (0: the root, where `paper` puts the nut) to the
far tip (1); a point's place on it is its projection. So the natural nut's own place says
where along the wing the bulb was found.
"""

from __future__ import annotations

import json
import sys
from typing import Any

import numpy as np

from shared.config import Settings
from shared.schemas import ShapeWeights, SimulationSpec
from shared.shapes.library import load_library
from shared.shapes.seed import shoot_seed
from shared.sim.anatomy import find_anatomy
from shared.sim.masses import mass_model

LIBRARY = "natural5000"
SEEDS = ("seed70", "seed80", "seed90", "seed100", "seed110", "seed120", "seed130")
"""The single-winged species: specimen 0 of species 7 to 13."""
MODELS = ("shell", "paper", "natural")


def span_axis(vertices: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The unit span direction (pointing away from the root, the end nearer the origin)
    and the projections of the root and the tip on it."""
    centred = vertices - vertices.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    along = vertices @ axis
    if 0.5 * (along.min() + along.max()) < 0.0:  # the origin (at 0) lies nearer the far end
        axis, along = -axis, -along
    return axis, float(along.min()), float(along.max())


def seed_row(key: str, shape: Any) -> dict[str, Any]:
    vertices = np.asarray(shape.mesh.vertices, np.float64)
    anatomy = find_anatomy(shape.mesh)
    axis, near, far = span_axis(vertices)

    def place(point: np.ndarray) -> float:
        return round((float(np.asarray(point) @ axis) - near) / (far - near), 4)

    models: dict[str, Any] = {}
    base = SimulationSpec()
    scale = base.cells_per_unit * base.dx
    for name in MODELS:
        model = mass_model(shape.mesh, shape.nut, base.model_copy(update={"mass_model": name}))
        com = model.center / scale
        nut = (model.nut + model.center) / scale
        models[name] = {
            "nut": [round(float(x), 4) for x in nut],
            "center_of_mass": [round(float(x), 4) for x in com],
            "nut_along_span": place(nut),
            "com_along_span": place(com),
            "vein_vertices": len(model.vein),
        }
    return {
        "key": key,
        "vertices": len(vertices),
        "span_units": round(far - near, 4),
        "nut_found": anatomy.nut_found,
        "vein_vertices": len(anatomy.vein),
        "vein_sense": anatomy.sense,
        "models": models,
    }


def main() -> None:
    library = load_library(LIBRARY, Settings().library_dirs)
    rows = [seed_row(k, shoot_seed(library, ShapeWeights(weights={k: 1.0}))) for k in SEEDS]
    spec = SimulationSpec()
    payload = {
        "library": LIBRARY,
        "command": "PYTHONPATH=. .venv/bin/python docs/data/mass-models/anatomy.py",
        "seed_mass": spec.seed_mass,
        "nut_fraction": spec.nut_fraction,
        "seeds": rows,
    }
    json.dump(payload, sys.stdout, indent=2)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
