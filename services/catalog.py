"""The seed libraries a service knows, loaded once and kept (they are read-only).

A library is known by name (``builtin``, or a folder in ``Settings.library_dirs`` of this
machine) or by content (``sha256:<digest>``, registered in the store: pushed by a client, or
registered from a name at submission). What leaves this process for a worker names content
only, never a name that means a folder here (:meth:`LibraryCatalog.content_ref`): a worker on
another machine fetches the archive by its digest and checks it.
"""

from __future__ import annotations

import tempfile
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

from shared.errors import InvalidInput, NotFound, TooLarge
from shared.store import Store


class Catalog(Protocol):
    """What the service needs to know of the seed libraries."""

    def seed_keys(self, ref: str) -> list[str]:
        """The seed keys of library ``ref`` (UnknownKey/LibraryError when there is none)."""
        ...

    def describe(self) -> list[dict[str, Any]]:
        """Name, size and keys of each library found."""
        ...

    def library(self, ref: str) -> Any:
        """The loaded ``SeedLibrary``."""
        ...

    def content_ref(self, ref: str) -> str:
        """The reference a job names for library ``ref``: ``builtin`` or ``sha256:<digest>``
        (a library known by name is registered by content first)."""
        ...

    def register(
        self, archive: bytes, *, name: str, owner: str, expected: str | None = None
    ) -> dict[str, Any]:
        """Check and store a library archive once; the fields of ``api.schemas.LibraryRegistered``."""
        ...


class LibraryCatalog:
    """Libraries through ``shared.shapes.library.load_library`` and, with a ``store``, by
    content (archives cached under ``cache_dir``), cached by reference.

    Without a store (a catalog of this machine alone) :meth:`content_ref` leaves names as
    they are: the jobs run where the folders are.
    """

    def __init__(
        self,
        search_dirs: Sequence[Path],
        *,
        store: Store | None = None,
        cache_dir: Path | None = None,
        max_library_bytes: int = 64 * 2**20,
    ) -> None:
        self.search_dirs = tuple(search_dirs)
        self.store = store
        self.cache_dir = cache_dir
        self.max_library_bytes = max_library_bytes
        self._loaded: dict[str, Any] = {}
        self._lock = threading.RLock()

    @classmethod
    def from_settings(cls, settings: Any, store: Store | None = None) -> LibraryCatalog:
        """The catalog of a process with ``settings`` (and, for a service, its store)."""
        from shared.shapes.library_cache import CACHE_FOLDER

        return cls(
            settings.library_dirs,
            store=store,
            cache_dir=settings.data_dir / CACHE_FOLDER,
            max_library_bytes=settings.limits.max_library_bytes,
        )

    @property
    def loaded(self) -> dict[str, Any]:
        """The libraries loaded so far, by reference: the one cache of a process, which an
        inline executor's jobs fill and read too (``InlineExecutor(libraries=...)``)."""
        return self._loaded

    def library(self, ref: str) -> Any:
        from shared.shapes.archive import is_content_ref, parse_content_ref

        with self._lock:
            if ref not in self._loaded:
                if is_content_ref(ref):
                    digest = parse_content_ref(ref)
                    if digest is None:
                        raise InvalidInput(f"library {ref!r}: sha256: and 64 lower-case hex digits")
                    self._loaded[ref] = self._by_content(digest)
                else:
                    from shared.shapes.library import load_library

                    # References come from requests: names only, never server paths.
                    self._loaded[ref] = load_library(ref, self.search_dirs, allow_paths=False)
            return self._loaded[ref]

    def _by_content(self, digest: str) -> Any:
        from shared.shapes.archive import content_ref
        from shared.store import libraries

        if self.store is None or self.cache_dir is None:
            raise InvalidInput(
                f"library {content_ref(digest)}: libraries by content need a service's store"
            )
        cache = libraries.cache_from_store(self.store, self.cache_dir, self.max_library_bytes)
        try:
            return cache.load(digest)
        except NotFound as exc:
            raise InvalidInput(f"{exc}: push it first (samara library push)") from None

    def seed_keys(self, ref: str) -> list[str]:
        return list(self.library(ref).keys)

    def content_ref(self, ref: str) -> str:
        from shared.shapes.archive import is_content_ref
        from shared.shapes.library import BUILTIN_NAME

        if ref == BUILTIN_NAME or self.store is None:
            return ref
        if is_content_ref(ref):
            self.library(ref)  # registered, and its archive sound
            return ref
        library = self.library(ref)
        if library.path is None:
            raise InvalidInput(f"library {ref!r} has no folder to register")
        from shared.shapes.archive import pack_library

        with self._lock:
            info = self.register(pack_library(library.path), name=ref, owner="coordinator")
            self._loaded.setdefault(info["library"], library)
        return str(info["library"])

    def register(
        self, archive: bytes, *, name: str, owner: str, expected: str | None = None
    ) -> dict[str, Any]:
        """Check and store a library archive (``shared.shapes.archive``) once.

        Refuses an archive past the size limit (TooLarge), one whose SHA-256 is not
        ``expected`` (the digest the sender named: damaged on the way), one that is not the canonical
        archive of a library that loads (LibraryError, naming the file at fault). Returns
        the reference, digest, name, seeds, vertices, size, and whether it was ``stored``
        now (False: it was registered already, and nothing was written).
        """
        from shared.shapes.archive import content_ref, digest_of, pack_library, unpack_library
        from shared.shapes.library import load_library
        from shared.store import libraries

        if self.store is None:
            raise InvalidInput("registering a library needs a service's store")
        if len(archive) > self.max_library_bytes:
            raise TooLarge(
                f"library archive of {len(archive)} bytes exceeds the limit "
                f"{self.max_library_bytes} (SAMARA_LIMIT_MAX_LIBRARY_BYTES)"
            )
        digest = digest_of(archive)
        if expected is not None and digest != expected:
            raise InvalidInput(
                f"library archive has sha256 {digest}, not the {expected} it was sent as: "
                "damaged on the way, or not that library"
            )
        with self.store.reader() as s:
            known = libraries.library_info(s, digest)
        if known is None:
            with tempfile.TemporaryDirectory(prefix="samara-library-") as tmp:
                folder = Path(tmp) / "library"
                unpack_library(archive, folder, self.max_library_bytes)
                library = load_library(folder)
                if pack_library(folder) != archive:
                    raise InvalidInput(
                        "library archive is not in canonical form (fixed headers, files in "
                        "the order template.ply, momenta.npz, species.csv): make it with "
                        "samara library push"
                    )
            with self.store.session() as s:
                stored = libraries.put_library(
                    s,
                    digest=digest,
                    archive=archive,
                    name=name,
                    seeds=len(library.keys),
                    vertices=library.template.n_vertices,
                    owner=owner,
                )
            seeds, vertices = len(library.keys), library.template.n_vertices
        else:
            stored, seeds, vertices, name = False, known.seeds, known.vertices, known.name
        return {
            "library": content_ref(digest),
            "digest": digest,
            "name": name,
            "seeds": seeds,
            "vertices": vertices,
            "size": len(archive),
            "stored": stored,
        }

    def describe(self) -> list[dict[str, Any]]:
        refs = [
            "builtin",
            *sorted(
                p.name
                for d in self.search_dirs
                if d.is_dir()
                for p in d.iterdir()
                if p.is_dir() and not p.name.startswith(".")
            ),
        ]
        out = []
        for ref in refs:
            try:
                lib = self.library(ref)
            except Exception:  # a folder beside the libraries that is not one
                continue
            keys = list(lib.keys)
            out.append({"name": ref, "seeds": len(keys), "keys": keys[:200]})
        if self.store is not None:
            from shared.shapes.archive import content_ref
            from shared.store import libraries

            with self.store.reader() as s:
                rows = libraries.list_libraries(s)
            for row in rows:
                ref = content_ref(row.digest)
                try:
                    keys = self.seed_keys(ref)
                except Exception:  # described, not loaded, when its archive is unsound
                    keys = []
                out.append({"name": ref, "label": row.name, "seeds": row.seeds, "keys": keys[:200]})
        return out
