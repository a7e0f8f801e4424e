"""A seed library as one archive of bytes, named by its content hash.

A library travels between machines (pushed to a coordinator, fetched by workers) as a
canonical tar of its files, ``template.ply``, ``momenta.npz`` and ``species.csv`` where it
has one, in that order, with every header field that is not the file's name, size and bytes
fixed (mtime 0, mode 0444, no owner). The same folder therefore always packs to the same
bytes, and the SHA-256 of those bytes names the library wherever it is: a task or sample
refers to it as ``sha256:<64 hex digits>`` (:func:`content_ref`), never by a path.

:func:`unpack_library` accepts only such an archive: regular files of those three names,
each at most once, within a size limit; anything else is refused with a
:class:`~shared.errors.LibraryError` naming what is wrong.
"""

from __future__ import annotations

import hashlib
import io
import re
import tarfile
from pathlib import Path

from shared.errors import LibraryError
from shared.shapes.library import MOMENTA_FILE, SPECIES_FILE, TEMPLATE_FILE

MEMBERS = (TEMPLATE_FILE, MOMENTA_FILE, SPECIES_FILE)
"""The files of a library archive, in their order; the species table is optional."""

REQUIRED = frozenset({TEMPLATE_FILE, MOMENTA_FILE})

CONTENT_PREFIX = "sha256:"
"""How a reference by content begins."""

CONTENT_REF = re.compile(r"^sha256:([0-9a-f]{64})$")
"""``sha256:`` and the archive's digest in lower-case hex."""


def digest_of(data: bytes) -> str:
    """The SHA-256 of ``data``, lower-case hex."""
    return hashlib.sha256(data).hexdigest()


def content_ref(digest: str) -> str:
    """The reference of the archive of ``digest``: ``sha256:<digest>``."""
    return f"{CONTENT_PREFIX}{digest}"


def parse_content_ref(ref: str) -> str | None:
    """The digest a ``sha256:`` reference names; None for any other reference (a name)."""
    match = CONTENT_REF.match(ref)
    return match.group(1) if match else None


def is_content_ref(ref: str) -> bool:
    """Whether ``ref`` names a library by content (``sha256:…``) rather than by name."""
    return ref.startswith(CONTENT_PREFIX)


def pack_library(folder: Path) -> bytes:
    """The canonical archive of the library folder ``folder`` (its files as they are; load
    it first to check them)."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w", format=tarfile.USTAR_FORMAT) as tar:
        for name in MEMBERS:
            path = folder / name
            if not path.is_file():
                if name in REQUIRED:
                    raise LibraryError(f"{path}: the library has no {name}")
                continue
            data = path.read_bytes()
            info = tarfile.TarInfo(name)
            info.size = len(data)
            info.mtime = 0
            info.mode = 0o444
            info.uid = info.gid = 0
            info.uname = info.gname = ""
            tar.addfile(info, io.BytesIO(data))
    return buffer.getvalue()


def unpack_library(data: bytes, folder: Path, max_bytes: int) -> None:
    """Write the files of the library archive ``data`` into ``folder`` (created).

    Refuses (LibraryError) an archive over ``max_bytes``, one that is not a tar, members
    that are not regular files of the names in :data:`MEMBERS`, a name twice, and a missing
    template or momenta. The files are not checked as a library here: load the folder.
    """
    if len(data) > max_bytes:
        raise LibraryError(f"library archive of {len(data)} bytes exceeds the limit {max_bytes}")
    folder.mkdir(parents=True, exist_ok=True)
    try:
        with tarfile.open(fileobj=io.BytesIO(data), mode="r:") as tar:
            seen = _extract(tar, folder)
    except tarfile.TarError as exc:
        raise LibraryError(f"not a library archive (an uncompressed tar): {exc}") from None
    missing = sorted(REQUIRED - seen)
    if missing:
        raise LibraryError(f"library archive lacks {', '.join(missing)}")


def _extract(tar: tarfile.TarFile, folder: Path) -> set[str]:
    """Write the members of ``tar`` into ``folder``, each checked; the names written."""
    seen: set[str] = set()
    for info in tar:
        if info.name not in MEMBERS:
            raise LibraryError(
                f"library archive: unexpected member {info.name!r} "
                f"(a library holds {', '.join(MEMBERS)})"
            )
        if not info.isreg():
            raise LibraryError(f"library archive: {info.name} is not a regular file")
        if info.name in seen:
            raise LibraryError(f"library archive: {info.name} appears more than once")
        seen.add(info.name)
        source = tar.extractfile(info)
        assert source is not None  # a regular file
        (folder / info.name).write_bytes(source.read())
    return seen
