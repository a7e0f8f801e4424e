"""The seed libraries a service knows, loaded once and kept (they are read-only)."""

from __future__ import annotations

import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol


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


class LibraryCatalog:
    """Libraries through ``shared.shapes.library.load_library``, cached by reference."""

    def __init__(self, search_dirs: Sequence[Path]) -> None:
        self.search_dirs = tuple(search_dirs)
        self._loaded: dict[str, Any] = {}
        self._lock = threading.Lock()

    @property
    def loaded(self) -> dict[str, Any]:
        """The libraries loaded so far, by reference: the one cache of a process, which an
        inline executor's jobs fill and read too (``InlineExecutor(libraries=...)``)."""
        return self._loaded

    def library(self, ref: str) -> Any:
        with self._lock:
            if ref not in self._loaded:
                from shared.shapes.library import load_library

                # References come from requests: library names only, never server paths.
                self._loaded[ref] = load_library(ref, self.search_dirs, allow_paths=False)
            return self._loaded[ref]

    def seed_keys(self, ref: str) -> list[str]:
        return list(self.library(ref).keys)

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
        return out
