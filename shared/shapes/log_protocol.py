"""The test protocol of Log*: targets no library seed is a twin of.

Log* must invert Exp* for any shape of the space, not only near a library seed. The
protocol's targets (:func:`protocol_targets`) are

- one seed of every species of a library, fitted with its whole species withheld;
- shapes shot from random smooth momenta with the library's kinetic energy
  (:func:`random_smooth_momentum`), some lifting the disk far out of its plane;
- two of these remeshed to another vertex count (:func:`remesh`: subdivided, simplified),
  as a scan is not the template's mesh.

A fit's distance is measured from the returned momentum's own Exp*: the mean surface
distance both ways over the target's bounding-box diagonal (``FitResult.relative_distance``).
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from shared.errors import InvalidInput
from shared.shapes.kernels import DEFAULT_SIGMA, resolve_backend
from shared.shapes.library import SeedLibrary
from shared.shapes.mesh import TriangleMesh
from shared.shapes.shooting import exp_map

RANDOM_LIFTS = (0.3, 1.0, 1.0, 2.5, 4.0)
"""Out-of-plane factor of each random momentum's z components: the last ones curl the disk
far out of its plane, as natural seeds' wings do."""

RANDOM_BUMPS = 6
"""Gaussian bumps a random momentum is made of."""

BUMP_WIDTH = 0.25
"""Width of a bump, template units (a fraction of the natural template's 0.54 radius)."""

REMESHED = {"random0": "subdivided", "random3": "simplified"}
"""The random targets that are remeshed, and how."""


@dataclass(frozen=True)
class ProtocolTarget:
    """One target: its mesh, where it came from, and the seeds withheld while it is fitted."""

    name: str
    mesh: TriangleMesh
    kind: str
    """``species`` (a library seed), ``random`` or ``remeshed``."""
    withhold: tuple[str, ...] = ()
    species: str = ""


def kinetic_energy(
    template: TriangleMesh, momentum: np.ndarray, sigma: float = DEFAULT_SIGMA
) -> float:
    """½ Σ_ij K(q_i, q_j) p_i·p_j of a momentum (N, 3) on the template."""
    q = np.asarray(template.vertices, dtype=np.float64)
    p = np.asarray(momentum, dtype=np.float64)
    v, _ = resolve_backend("auto").field(q, p, sigma)
    return float(0.5 * (p * v).sum())


def library_energy(library: SeedLibrary) -> float:
    """The median kinetic energy of the library's seeds."""
    return float(np.median([kinetic_energy(library.template, m) for m in library.momenta.values()]))


def random_smooth_momentum(
    template: TriangleMesh, seed: int, energy: float, lift: float = 1.0
) -> np.ndarray:
    """(N, 3) float32: a sum of :data:`RANDOM_BUMPS` Gaussian bumps of random vectors,
    centred on the template, z components times ``lift``, scaled to kinetic ``energy``."""
    if energy <= 0 or lift < 0:
        raise InvalidInput("a random momentum needs a positive energy and a lift >= 0")
    rng = np.random.default_rng(seed)
    q = np.asarray(template.vertices, dtype=np.float64)
    centres = q[rng.choice(len(q), size=RANDOM_BUMPS, replace=False)]
    vectors = rng.normal(size=(RANDOM_BUMPS, 3))
    vectors[:, 2] *= lift
    p = sum(
        v[None] * np.exp(-((q - c) ** 2).sum(1) / BUMP_WIDTH**2)[:, None]
        for c, v in zip(centres, vectors, strict=True)
    )
    p = np.asarray(p)
    p *= np.sqrt(energy / kinetic_energy(template, p))
    return p.astype(np.float32)


def remesh(mesh: TriangleMesh, how: str) -> TriangleMesh:
    """The same surface on another mesh: ``subdivided`` (each triangle into four) or
    ``simplified`` (quadric decimation to half the faces)."""
    import trimesh

    t = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    if how == "subdivided":
        v, f = trimesh.remesh.subdivide(t.vertices, t.faces)
        return TriangleMesh(np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64))
    if how == "simplified":
        s = t.simplify_quadric_decimation(face_count=len(t.faces) // 2)
        return TriangleMesh(np.asarray(s.vertices, dtype=np.float64), np.asarray(s.faces))
    raise InvalidInput(f"remesh: unknown way {how!r} (subdivided or simplified)")


def species_members(library: SeedLibrary, species: str) -> tuple[str, ...]:
    """The keys of a species of the library (its ``species.csv``); InvalidInput if none."""
    members = tuple(k for k in library.keys if library.species.get(k) == species)
    if not members:
        known = sorted(set(library.species.values()))
        raise InvalidInput(
            f"library {library.name!r} has no species {species!r} "
            f"(it has: {', '.join(known) or 'no species.csv'})"
        )
    return members


def shot(template: TriangleMesh, momentum: np.ndarray) -> TriangleMesh:
    """Exp* of a momentum on the template, as a mesh."""
    points = exp_map(template.vertices, momentum).points
    return template.with_vertices(np.asarray(points, dtype=np.float64))


def species_representatives(library: SeedLibrary) -> list[str]:
    """The first seed of every species of the library (every seed without a species.csv)."""
    seen: set[str] = set()
    out = []
    for key in library.keys:
        species = library.species.get(key, key)
        if species not in seen:
            seen.add(species)
            out.append(key)
    return out


def protocol_names(library: SeedLibrary, randoms: int = len(RANDOM_LIFTS)) -> list[str]:
    """The names of :func:`protocol_targets`' targets, in order, without shooting them."""
    return species_representatives(library) + [f"random{i}" for i in range(randoms)]


def protocol_targets(
    library: SeedLibrary, randoms: int = len(RANDOM_LIFTS), names: Collection[str] | None = None
) -> list[ProtocolTarget]:
    """Every target of the protocol, species by species (the first seed of each), then the
    random shapes (``randoms`` of them), with :data:`REMESHED` remeshed; only those in
    ``names`` where given (the others are not shot)."""
    template = library.template
    out: list[ProtocolTarget] = []
    for key in species_representatives(library):
        if names is not None and key not in names:
            continue
        species = library.species.get(key, key)
        members = species_members(library, species) if library.species else (key,)
        out.append(
            ProtocolTarget(key, shot(template, library.momentum(key)), "species", members, species)
        )
    energy = library_energy(library)
    for index, lift in enumerate(RANDOM_LIFTS[:randoms]):
        name = f"random{index}"
        if names is not None and name not in names:
            continue
        mesh = shot(template, random_smooth_momentum(template, index, energy, lift))
        kind = "random"
        if name in REMESHED:
            mesh, kind = remesh(mesh, REMESHED[name]), "remeshed"
        out.append(ProtocolTarget(name, mesh, kind))
    return out
