"""Mass models: how a seed's mass is spread over its shape (``SimulationSpec.mass_model``).

Every model puts ``spec.nut_fraction`` of ``spec.seed_mass`` in the nut, a point given the
inertia of a solid sphere of ``NUT_RADIUS_CELLS`` cells (of the finest level on nested
levels, where the seed's walls are), and spreads the rest over the surface; they differ in
where the nut is and how the rest is spread:

* ``paper``: the paper's public code. The nut at the origin of the shot shape's own
  coordinates (not carried along the geodesic), the rest as equal point masses on the
  vertices (where Exp* crowds vertices the wing is heavier).
* ``shell``: the nut where the shape gives it (carried along Exp* for a shot seed, the
  origin for a bare mesh), the rest spread by area, optionally with a given leading-edge
  vein (``spec.vein_fraction`` of the shell on ``FlightItem.vein``).
* ``natural``: the anatomy of a samara read off the surface (``shared.sim.anatomy``): the
  nut at the centroid of the thick bulb, ``NATURAL_VEIN_SHARE`` of the rest on the thick
  leading edges, the remainder a membrane of uniform areal density. Where no bulb stands
  out (a flat plate) the nut sits at the area centroid and there is no vein.

``prototype`` is the exception: a built model (the paper's Sec. 9.5, its public code's
``fabrication/``) of absolute masses, ``spec.prototype``: a nut of a given mass at a given
point, a wing of a given areal density and a uniform wire between two points. Its mass is
their sum; ``seed_mass`` and ``nut_fraction`` do not apply.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from shared.errors import InvalidInput, InvalidMesh
from shared.registry import lookup
from shared.schemas import SimulationSpec
from shared.shapes.mesh import TriangleMesh
from shared.sim.rigid import NUT_RADIUS_CELLS, MassModel

NATURAL_VEIN_SHARE = 0.3
"""Share of the shell's mass on the leading-edge vein of ``natural`` (the share at
which the built-in wing spins fastest while keeping one sense, docs/studies/autorotation.md), unless
``spec.vein_fraction`` names another."""

Model = Callable[[TriangleMesh, np.ndarray, SimulationSpec, "np.ndarray | None"], MassModel]
"""model(mesh, shot nut (3,), spec, given vein or None) → MassModel (template units in)."""


def shell_model(
    mesh: TriangleMesh, nut: np.ndarray, spec: SimulationSpec, vein: np.ndarray | None = None
) -> MassModel:
    """Area-uniform shell, the nut at ``nut``; with ``spec.vein_fraction`` > 0 that share
    of the shell on the ``vein`` vertices, as equal point masses."""
    scale = _scale(spec)
    v = np.asarray(mesh.vertices, np.float64) * scale
    first, second, _ = _sheet_moments(v, np.asarray(mesh.faces))
    idx = np.zeros(0, np.int64)
    if spec.vein_fraction > 0:
        idx = _vein_indices(vein, len(v))
        first, second = _with_vein(first, second, v[idx], spec.vein_fraction)
    return _assemble(spec, v, first, second, np.asarray(nut, np.float64).reshape(3) * scale, idx)


def paper_model(
    mesh: TriangleMesh, nut: np.ndarray, spec: SimulationSpec, vein: np.ndarray | None = None
) -> MassModel:
    """The public code's: nut at the shape's origin, the shell as equal vertex masses."""
    if spec.vein_fraction > 0:
        raise InvalidInput("the paper mass model has no vein: vein_fraction must be 0")
    v = np.asarray(mesh.vertices, np.float64) * _scale(spec)
    if len(v) == 0:
        raise InvalidMesh("the seed mesh has no vertices")
    first, second = v.mean(axis=0), v.T @ v / len(v)  # per unit of shell mass
    return _assemble(spec, v, first, second, np.zeros(3), np.zeros(0, np.int64))


def natural_model(
    mesh: TriangleMesh, nut: np.ndarray, spec: SimulationSpec, vein: np.ndarray | None = None
) -> MassModel:
    """The nut in the bulb, a leading-edge vein, a uniform membrane (module docstring); a
    ``vein`` given with the seed replaces the one found."""
    from shared.sim.anatomy import find_anatomy

    scale = _scale(spec)
    v = np.asarray(mesh.vertices, np.float64) * scale
    anatomy = find_anatomy(mesh)
    first, second, _ = _sheet_moments(v, np.asarray(mesh.faces))
    idx = anatomy.vein if vein is None else _vein_indices(vein, len(v))
    share = spec.vein_fraction if spec.vein_fraction > 0 else NATURAL_VEIN_SHARE
    if len(idx):
        first, second = _with_vein(first, second, v[idx], share)
    return _assemble(spec, v, first, second, anatomy.nut * scale, idx)


def prototype_model(
    mesh: TriangleMesh, nut: np.ndarray, spec: SimulationSpec, vein: np.ndarray | None = None
) -> MassModel:
    """A clay nut, a paper wing, a steel wire: ``spec.prototype`` (module docstring)."""
    masses = spec.prototype
    if masses is None:
        raise InvalidInput("the prototype mass model needs spec.prototype")
    if spec.vein_fraction > 0 or vein is not None:
        raise InvalidInput("the prototype mass model has its wire, not a vein")
    scale = _scale(spec)
    v = np.asarray(mesh.vertices, np.float64) * scale
    first, second, area = _sheet_moments(v, np.asarray(mesh.faces))
    a, b = np.asarray(masses.wire_from) * scale, np.asarray(masses.wire_to) * scale
    d = b - a
    # a uniform rod from a to b, per unit mass: ∫₀¹ x dt and ∫₀¹ x xᵀ dt along x = a + t d
    rod_first = a + 0.5 * d
    rod_second = np.outer(a, a) + 0.5 * (np.outer(a, d) + np.outer(d, a)) + np.outer(d, d) / 3
    parts = [
        (masses.leaf_density * area, first, second),
        (masses.wire_density * float(np.linalg.norm(d)), rod_first, rod_second),
    ]
    mass = masses.nut_mass + sum(m for m, _, _ in parts)
    return _assemble_parts(spec, v, mass, parts, masses.nut_mass, np.asarray(masses.nut_at) * scale)


MASS_MODELS: dict[str, Model] = {
    "shell": shell_model,
    "paper": paper_model,
    "natural": natural_model,
    "prototype": prototype_model,
}
"""The mass models by name (the one registry; a spec's ``mass_model`` is checked against it
where the spec enters, :mod:`shared.tasks.vocabulary`)."""


def get_mass_model(name: str) -> Model:
    """The model called ``name``, or UnknownKey (an InvalidInput) listing the known ones."""
    return lookup(MASS_MODELS, name, "mass model")


def mass_model(
    mesh: TriangleMesh,
    nut: np.ndarray,
    spec: SimulationSpec,
    vein: np.ndarray | None = None,
) -> MassModel:
    """The mass properties of ``mesh`` (template units, scaled by ``spec.cells_per_unit``
    cells of ``spec.dx`` m per unit) under the model ``spec.mass_model`` names
    (:data:`MASS_MODELS`); ``nut`` (3,) is the shot nut, ``vein`` (k,) int vertex indices
    of a leading-edge vein given with the seed (``spec.vein_fraction``)."""
    return get_mass_model(spec.mass_model)(mesh, nut, spec, vein)


def _scale(spec: SimulationSpec) -> float:
    """Metres per template unit."""
    return spec.cells_per_unit * spec.dx


def _sheet_moments(v: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """(Σ m x, Σ m x xᵀ) per unit mass of a sheet of uniform areal density on the triangles
    (exact triangle moments), and the sheet's area (m², one side)."""
    tri = v[faces]
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    total = float(areas.sum())
    if total <= 0:
        raise InvalidMesh("the seed mesh has zero area")
    # second moments Σ m x xᵀ of each uniform triangle: A/12 (Σ v vᵀ + s sᵀ), s = Σ v
    s = tri.sum(axis=1)
    second = (areas[:, None, None] / 12.0) * (
        np.einsum("tki,tkj->tij", tri, tri) + np.einsum("ti,tj->tij", s, s)
    )
    return (areas[:, None] * s / 3.0).sum(axis=0) / total, second.sum(axis=0) / total, total


def _vein_indices(vein: np.ndarray | None, n_vertices: int) -> np.ndarray:
    idx = np.asarray(vein if vein is not None else [], np.int64).reshape(-1)
    if len(idx) == 0:
        raise InvalidInput("vein_fraction > 0 needs the seed's vein vertices")
    if idx.min() < 0 or idx.max() >= n_vertices:
        raise InvalidInput(f"vein vertex indices out of range [0, {n_vertices})")
    return idx


def _with_vein(
    first: np.ndarray, second: np.ndarray, points: np.ndarray, fraction: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-unit-mass moments with ``fraction`` moved from the sheet onto equal point
    masses at ``points`` (m)."""
    keep = 1.0 - fraction
    each = fraction / len(points)
    return keep * first + each * points.sum(axis=0), keep * second + each * points.T @ points


def _assemble(
    spec: SimulationSpec,
    v: np.ndarray,
    first: np.ndarray,
    second: np.ndarray,
    nut: np.ndarray,
    vein: np.ndarray,
) -> MassModel:
    """The MassModel of a shell with per-unit-mass moments (``first``, ``second``) and the
    nut, a small sphere at ``nut`` (m, shape frame): ``spec.nut_fraction`` of
    ``spec.seed_mass`` in the nut, the rest in the shell."""
    m_nut = spec.seed_mass * spec.nut_fraction
    parts = [(spec.seed_mass - m_nut, first, second)]
    return _assemble_parts(spec, v, spec.seed_mass, parts, m_nut, nut, vein)


def _assemble_parts(
    spec: SimulationSpec,
    v: np.ndarray,
    mass: float,
    parts: list[tuple[float, np.ndarray, np.ndarray]],
    m_nut: float,
    nut: np.ndarray,
    vein: np.ndarray | None = None,
) -> MassModel:
    """The MassModel of ``parts`` (mass, per-unit-mass Σ x and Σ x xᵀ, m) and a nut of mass
    ``m_nut``, a small sphere at ``nut`` (m, shape frame); ``mass`` is their sum (given, so
    that a total the spec names stays exactly that number)."""
    center = (sum(m * first for m, first, _ in parts) + m_nut * nut) / mass
    outer = sum(m * second for m, _, second in parts) + m_nut * np.outer(nut, nut)
    cov = outer - mass * np.outer(center, center)  # Σ m (x−c)(x−c)ᵀ
    inertia = np.trace(cov) * np.eye(3) - cov
    # the nut's sphere is counted in cells of the level the seed's walls are on: the finest
    # of nested levels (docs/studies/refinement.md §3), so that a nested flight and one on
    # the uniform lattice of that spacing fly the same body
    wall_dx = spec.dx * 0.5 ** (spec.levels - 1)
    inertia += 0.4 * m_nut * (NUT_RADIUS_CELLS * wall_dx) ** 2 * np.eye(3)
    empty = np.zeros(0, np.int64)
    return MassModel(
        mass, center, inertia, v - center, nut - center, empty if vein is None else vein
    )
