"""Libraries by content hash on a machine's own disk: fetched once, checked, reused.

A worker (or a coordinator) that meets a library reference ``sha256:<digest>`` looks in its
cache folder (``<data_dir>/libraries/<digest>/``) first; a folder found there is packed
again and its digest compared before it is used, so a damaged or altered cache is noticed
and fetched afresh. A miss fetches the archive (``fetch(digest) -> bytes``: from the store,
or over the API), checks its SHA-256 against the digest, unpacks it beside the cache and
moves it into place in one rename, so that concurrent processes never see half a library.
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path

from shared.errors import LibraryError
from shared.shapes.archive import content_ref, digest_of, pack_library, unpack_library
from shared.shapes.library import SeedLibrary, load_library

log = logging.getLogger(__name__)

CACHE_FOLDER = "libraries"
"""The cache's folder under a process's data dir."""

Fetch = Callable[[str], bytes]
"""The archive of a digest, from wherever the process can reach (store, API)."""


class LibraryCache:
    """Library archives by digest, unpacked under ``folder``.

    Call order: construct (nothing touched), then :meth:`load` for each digest met. ``load``
    never returns a library whose files do not hash to the digest asked for.
    """

    def __init__(self, folder: Path, fetch: Fetch, max_bytes: int) -> None:
        self.folder = folder
        self.fetch = fetch
        self.max_bytes = max_bytes

    def path(self, digest: str) -> Path:
        """Where the library of ``digest`` lives once cached."""
        return self.folder / digest

    def cached(self, digest: str) -> bool:
        """Whether a checked copy of ``digest`` is on disk."""
        folder = self.path(digest)
        if not folder.is_dir():
            return False
        try:
            return digest_of(pack_library(folder)) == digest
        except (OSError, LibraryError):
            return False

    def load(self, digest: str) -> SeedLibrary:
        """The library of ``digest``: from the cache, else fetched, checked and cached.

        LibraryError when the fetched archive does not hash to ``digest`` or is no library.
        """
        folder = self.path(digest)
        if not self.cached(digest):
            if folder.exists():
                log.warning("library cache %s does not match its digest: fetched again", folder)
                shutil.rmtree(folder, ignore_errors=True)
            self._fetch_into(digest, folder)
        library = load_library(folder)
        return dataclasses.replace(library, name=content_ref(digest))

    def _fetch_into(self, digest: str, folder: Path) -> None:
        data = self.fetch(digest)
        got = digest_of(data)
        if got != digest:
            raise LibraryError(
                f"library {content_ref(digest)}: the archive fetched has sha256 {got}; refused"
            )
        staging = self.folder / f".{digest}.{uuid.uuid4().hex[:8]}"
        try:
            unpack_library(data, staging, self.max_bytes)
            load_library(staging)  # what goes into the cache loads
            try:
                staging.rename(folder)
            except OSError:  # another process cached it first: theirs is the same bytes
                if not self.cached(digest):
                    raise
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        log.info("library %s fetched into %s", content_ref(digest), folder)
