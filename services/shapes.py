"""Shapes for people: weights → mesh (cached), files in PLY/OBJ/GLB, the cut outline in SVG."""

from __future__ import annotations

import tempfile
import threading
from pathlib import Path
from typing import Any

from services.catalog import Catalog
from shared.errors import InvalidInput
from shared.schemas import ShapeWeights, SimulationSpec

PREVIEW_CACHE_SIZE = 64
"""Shot shapes kept in memory (a design's best shape is asked for every poll)."""

MESH_FORMATS = {"ply": "application/octet-stream", "obj": "text/plain", "glb": "model/gltf-binary"}
"""Download formats of a shape and their media types."""


class ShapeService:
    """Shoots shapes for the API and keeps the last ones (one :class:`ShapeCache`)."""

    def __init__(self, catalog: Catalog) -> None:
        from shared.shapes.seed import ShapeCache

        self.catalog = catalog
        self._cache = ShapeCache(max_entries=PREVIEW_CACHE_SIZE)
        # one shot at a time: the cache is not thread-safe, and a shape that several polls
        # ask for at once is shot once
        self._lock = threading.Lock()

    def shape(self, library: str, weights: ShapeWeights) -> Any:
        """The ``SeedShape`` (mesh and nut) of ``weights`` over ``library``."""
        from shared.shapes.seed import shoot_seed

        lib = self.catalog.library(library)
        unknown = sorted(set(weights.weights) - set(lib.keys))
        if unknown:
            raise InvalidInput(f"unknown seed keys: {', '.join(unknown)}")
        with self._lock:
            return shoot_seed(lib, weights, cache=self._cache)

    def mesh_json(self, library: str, weights: ShapeWeights) -> dict[str, Any]:
        """Vertices, faces and nut as lists, for the dashboard's viewer."""
        shape = self.shape(library, weights)
        return {
            "vertices": shape.mesh.vertices.astype(float).round(6).tolist(),
            "faces": shape.mesh.faces.astype(int).tolist(),
            "nut": [float(v) for v in shape.nut],
        }

    def mesh_file(self, library: str, weights: ShapeWeights, fmt: str) -> bytes:
        """The shape as a file of format ``fmt`` (ply, obj, glb)."""
        if fmt not in MESH_FORMATS:
            raise InvalidInput(f"unknown mesh format {fmt!r}; known: {', '.join(MESH_FORMATS)}")
        from shared.shapes.mesh_io import save_mesh

        shape = self.shape(library, weights)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / f"shape.{fmt}"
            save_mesh(shape.mesh, path)
            return path.read_bytes()

    def outline_svg(
        self, library: str, weights: ShapeWeights, simulation: SimulationSpec | None = None
    ) -> bytes:
        """The printable cut outline of the shape, at the physical size ``simulation`` gives it
        (geometry's ``write_outline_svg``; its default scale without one)."""
        from shared.shapes.outline import default_metres_per_unit, write_outline_svg

        shape = self.shape(library, weights)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "outline.svg"
            write_outline_svg(
                shape.mesh, shape.nut, path, metres_per_unit=default_metres_per_unit(simulation)
            )
            return path.read_bytes()
