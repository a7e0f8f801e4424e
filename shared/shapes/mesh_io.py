"""Reading and writing triangle meshes (PLY, OBJ, STL, GLB, OFF) through trimesh.

``load_mesh`` is the one door through which a mesh file enters samara, so it refuses, with
an :class:`~shared.errors.InvalidMesh` naming the file and the problem, everything a later
stage would choke on or silently get wrong: a missing or unreadable file, a file trimesh
cannot parse, no vertices or no faces, polygons other than triangles, NaN or infinite
coordinates, too many vertices.

Polygons are detected *before* trimesh sees them: trimesh triangulates quads and polygons
while loading, which would hide from the user that the file was not what samara expects.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from shared.errors import InvalidInput, InvalidMesh
from shared.shapes.mesh import TriangleMesh

DEFAULT_MAX_VERTICES = 2_000_000
"""Largest vertex count ``load_mesh`` accepts by default (a memory guard, not a policy;
callers handling uploads pass ``Settings.limits.max_vertices``)."""

LOAD_SUFFIXES = (".ply", ".obj", ".stl", ".glb", ".off")
"""File types ``load_mesh`` reads."""

SAVE_SUFFIXES = (".ply", ".obj", ".stl", ".glb")
"""File types ``save_mesh`` writes."""


def load_mesh(path: str | Path, *, max_vertices: int = DEFAULT_MAX_VERTICES) -> TriangleMesh:
    """Read a triangle mesh from ``path``; the format is chosen by the suffix.

    Vertices are kept as stored (no merging, no reordering), except for STL, which stores
    every triangle's corners separately: there exactly coincident corners become one vertex.
    Raises :class:`InvalidMesh` naming the file and the problem.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in LOAD_SUFFIXES:
        raise InvalidMesh(
            f"{path}: unsupported mesh format {suffix or '(no suffix)'!r}; "
            f"expected one of {', '.join(LOAD_SUFFIXES)}"
        )
    data = _read_bytes(path)
    if suffix == ".obj":
        _check_obj_faces(path, data)
    elif suffix == ".off":
        _check_off_polygons(path, data)

    vertices, faces = _parse_with_trimesh(path, suffix, data)
    if faces.ndim != 2 or len(faces) == 0 or len(vertices) == 0:
        raise InvalidMesh(f"{path}: the mesh has no triangles (no faces)")
    if len(vertices) > max_vertices:
        raise InvalidMesh(f"{path}: {len(vertices)} vertices exceed the limit of {max_vertices}")
    if faces.shape[1] != 3:
        raise InvalidMesh(
            f"{path}: faces have {faces.shape[1]} vertices; only triangles are accepted"
        )
    bad = ~np.isfinite(vertices).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise InvalidMesh(
            f"{path}: {int(bad.sum())} vertex(es) with NaN or infinite coordinates "
            f"(first: vertex {first})"
        )
    if suffix == ".stl":
        vertices, faces = _weld_exact(vertices, faces)
    try:
        return TriangleMesh(vertices.astype(np.float64), faces.astype(np.int64))
    except InvalidMesh as exc:
        raise InvalidMesh(f"{path}: {exc}") from None


def save_mesh(mesh: TriangleMesh, path: str | Path) -> Path:
    """Write ``mesh`` to ``path`` in the format its suffix names (.ply .obj .stl .glb).

    Returns the path written. Raises :class:`InvalidInput` for any other suffix.
    """
    import trimesh

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SAVE_SUFFIXES:
        raise InvalidInput(
            f"{path}: cannot write mesh format {suffix or '(no suffix)'!r}; "
            f"expected one of {', '.join(SAVE_SUFFIXES)}"
        )
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    # trimesh would add a header comment and vertex normals it computes; plain geometry
    # keeps the files minimal and the round trip exact.
    if suffix == ".obj":
        blob = trimesh.exchange.obj.export_obj(tm, include_normals=False, digits=10)
        path.write_text(blob)
    elif suffix == ".ply":
        path.write_bytes(
            trimesh.exchange.ply.export_ply(tm, encoding="binary", vertex_normal=False)
        )
    else:
        tm.export(path, file_type=suffix[1:])
    return path


def _read_bytes(path: Path) -> bytes:
    if not path.exists():
        raise InvalidMesh(f"{path}: no such file")
    if not path.is_file():
        raise InvalidMesh(f"{path}: not a regular file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InvalidMesh(f"{path}: cannot be read ({exc.strerror})") from None
    if not data.strip():
        raise InvalidMesh(f"{path}: the file is empty")
    return data


def _parse_with_trimesh(path: Path, suffix: str, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) float vertices and (m, k) int faces as the file stores them."""
    import trimesh

    if suffix == ".ply":
        return _parse_ply(path, data)
    try:
        loaded = trimesh.load(io.BytesIO(data), file_type=suffix[1:], process=False, force="mesh")
    except Exception as exc:  # trimesh raises anything from ValueError to struct.error
        raise InvalidMesh(f"{path}: malformed {suffix[1:].upper()} file ({_brief(exc)})") from None
    if not isinstance(loaded, trimesh.Trimesh):
        raise InvalidMesh(f"{path}: holds no triangle surface (got {type(loaded).__name__})")
    return np.asarray(loaded.vertices), np.asarray(loaded.faces)


def _parse_ply(path: Path, data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """PLY through trimesh's element parser, before its loader triangulates polygons."""
    import trimesh

    encoding, counts, properties = _ply_header(path, data)
    if encoding == "ascii":
        _check_ascii_ply_length(path, data, counts, properties)
    try:
        kwargs = trimesh.exchange.ply.load_ply(io.BytesIO(data), skip_materials=True)
        vertices = np.asarray(kwargs.get("vertices", np.zeros((0, 3))), dtype=np.float64)
        faces = kwargs.get("faces")
        faces = None if faces is None else np.asarray(faces)
    except Exception as exc:
        if "unexpected length" in str(exc):
            raise InvalidMesh(
                f"{path}: truncated or padded PLY file: its {encoding} data does not have the "
                f"length its header declares ({_declared(counts)})"
            ) from None
        raise InvalidMesh(f"{path}: malformed PLY file ({_brief(exc)})") from None
    if faces is None:
        return vertices, np.zeros((0, 3), dtype=np.int64)
    declared = counts.get("face", len(faces))
    if faces.ndim == 2 and faces.shape[1] != 3:
        raise InvalidMesh(
            f"{path}: faces have {faces.shape[1]} vertices; only triangles are accepted"
        )
    if len(faces) != declared:
        # trimesh split mixed polygons into more triangles than the file declares faces
        raise InvalidMesh(
            f"{path}: the file declares {declared} faces that are not all triangles "
            f"(they split into {len(faces)}); only triangles are accepted"
        )
    return vertices, faces


def _ply_header(path: Path, data: bytes) -> tuple[str, dict[str, int], dict[str, int]]:
    """(encoding, element name -> declared count, element name -> property count)."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise InvalidMesh(f"{path}: malformed PLY file (no ply ... end_header header)")
    encoding = ""
    counts: dict[str, int] = {}
    properties: dict[str, int] = {}
    element = ""
    for line in data[:end].decode("ascii", errors="replace").splitlines():
        tokens = line.split()
        if len(tokens) >= 2 and tokens[0] == "format":
            encoding = tokens[1]
        elif len(tokens) == 3 and tokens[0] == "element":
            element = tokens[1]
            properties[element] = 0
            try:
                counts[element] = int(tokens[2])
            except ValueError:
                raise InvalidMesh(
                    f"{path}: malformed PLY file (element {element} has count {tokens[2]!r})"
                ) from None
        elif tokens and tokens[0] == "property" and element:
            properties[element] += 1
    return encoding, counts, properties


def _check_ascii_ply_length(
    path: Path, data: bytes, counts: dict[str, int], properties: dict[str, int]
) -> None:
    """An ASCII PLY stores one element per line: fewer lines than declared, or a last face
    line shorter than its own corner count, is a cut file (trimesh would misread it)."""
    body = data[data.find(b"end_header") :].split(b"\n", 1)
    rows = [line.split() for line in body[1].splitlines()] if len(body) > 1 else []
    rows = [r for r in rows if r]
    if len(rows) < sum(counts.values()):
        raise InvalidMesh(
            f"{path}: truncated PLY file: its header declares {_declared(counts)} but it holds "
            f"{len(rows)} data lines"
        )
    last = rows[-1] if rows else []
    names = list(counts)
    # with faces last and holding only their index list, the last line is one face
    if names and names[-1] == "face" and properties.get("face") == 1 and last:
        try:
            corners = int(last[0])
        except ValueError:
            return
        if len(last) < corners + 1:
            raise InvalidMesh(
                f"{path}: truncated PLY file: its last face lists {len(last) - 1} of its "
                f"{corners} vertex indices"
            )


def _declared(counts: dict[str, int]) -> str:
    """The header's element lines, e.g. ``element vertex 61, element face 96``."""
    return ", ".join(f"element {name} {n}" for name, n in counts.items())


def _check_obj_faces(path: Path, data: bytes) -> None:
    """Every face a triangle whose corners name existing vertices.

    OBJ counts vertices from 1; a negative index counts back from the last vertex read.
    Index 0, or one past either end, names no vertex (trimesh would quietly wrap or drop it).
    """
    text = data.decode("utf-8", errors="replace")
    rows = [line.split("#", 1)[0].split() for line in text.splitlines()]
    total = sum(1 for tokens in rows if tokens and tokens[0] == "v")
    seen = 0
    for lineno, tokens in enumerate(rows, start=1):
        if not tokens:
            continue
        if tokens[0] == "v":
            seen += 1
        elif tokens[0] == "f":
            corners = len(tokens) - 1
            if corners != 3:
                raise InvalidMesh(
                    f"{path}: line {lineno}: a face with {corners} vertices; "
                    "only triangles are accepted"
                )
            for corner in tokens[1:]:
                _check_obj_index(path, lineno, corner.split("/", 1)[0], seen, total)


def _check_obj_index(path: Path, lineno: int, token: str, seen: int, total: int) -> None:
    try:
        index = int(token)
    except ValueError:
        raise InvalidMesh(
            f"{path}: line {lineno}: face vertex {token!r} is not an integer index"
        ) from None
    if index == 0 or index > total or index < -seen:
        raise InvalidMesh(
            f"{path}: line {lineno}: face vertex index {index} names no vertex (OBJ counts "
            f"from 1 to {total}, or back from -1 to -{seen} at that line)"
        )


def _check_off_polygons(path: Path, data: bytes) -> None:
    lines = [
        ln.split("#", 1)[0].split() for ln in data.decode("utf-8", errors="replace").splitlines()
    ]
    tokens = [t for t in lines if t]
    if not tokens or not tokens[0][0].upper().endswith("OFF"):
        raise InvalidMesh(f"{path}: malformed OFF file (no OFF header)")
    head = tokens[0][1:] if len(tokens[0]) > 1 else (tokens[1] if len(tokens) > 1 else [])
    body_start = 1 if len(tokens[0]) > 1 else 2
    try:
        n_vertices, n_faces = int(head[0]), int(head[1])
    except (IndexError, ValueError):
        raise InvalidMesh(f"{path}: malformed OFF file (bad vertex/face counts)") from None
    face_rows = tokens[body_start + n_vertices : body_start + n_vertices + n_faces]
    if len(face_rows) < n_faces:
        raise InvalidMesh(f"{path}: malformed OFF file ({n_faces} faces declared, fewer found)")
    for k, row in enumerate(face_rows):
        if row[0] != "3":
            raise InvalidMesh(
                f"{path}: face {k} has {row[0]} vertices; only triangles are accepted"
            )


def _weld_exact(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge bit-identical vertices (STL stores each triangle's corners separately)."""
    if len(vertices) == 0 or faces.ndim != 2:
        return vertices, faces
    unique, first, inverse = np.unique(vertices, axis=0, return_index=True, return_inverse=True)
    # keep the order in which vertices first appear, so a saved mesh reloads identically
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return unique[order], rank[inverse.reshape(-1)][faces]


def _brief(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:160]}" if text else type(exc).__name__
