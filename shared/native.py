"""C kernel libraries that ship as source, built with the machine's gcc on first use, cached.

A :class:`NativeLibrary` names C sources and the headers they include. The first
:meth:`~NativeLibrary.load` compiles it (``-O3 -march=native -fopenmp`` plus the library's own
flags, about a second) into a shared object in a cache folder keyed by a hash of the
sources, the flags, the compiler and the CPU, then loads it through ctypes. Later processes
find the cached file and load it in milliseconds. Concurrent first builds (several workers
starting together) are safe: each compiles into a temporary file and renames it into place.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from shared.errors import ConfigurationError

DEFAULT_CACHE_DIR = Path.home() / ".cache" / "samara" / "native"
"""Where compiled kernels are kept between processes."""

BASE_FLAGS: tuple[str, ...] = (
    "-O3",
    "-march=native",
    "-mprefer-vector-width=512",
    "-fopenmp",
    "-fPIC",
    "-shared",
)
"""gcc flags every library is built with; a library adds its own numerical ones."""


def _cpu_signature() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor()
    for line in text.splitlines():
        if line.startswith("flags"):
            return line
    return platform.processor()


class NativeLibrary:
    """C sources (``sources``, including ``headers``) in ``source_dir``: one shared object.

    ``declare(lib)`` sets the ctypes signatures once the object is loaded. A failed build is
    remembered: later calls raise the same :class:`ConfigurationError` without recompiling.
    """

    def __init__(
        self,
        name: str,
        source_dir: Path,
        sources: Sequence[str],
        headers: Sequence[str],
        flags: Sequence[str],
        declare: Callable[[ctypes.CDLL], None],
    ) -> None:
        self.name, self.source_dir, self.sources = name, source_dir, tuple(sources)
        self.headers, self.flags, self.declare = tuple(headers), (*BASE_FLAGS, *flags), declare
        self._lock = threading.Lock()
        self._library: ctypes.CDLL | None = None
        self._failure: str | None = None

    def _build_key(self, compiler: str) -> str:
        h = hashlib.sha256()
        for name in (*self.sources, *self.headers):
            h.update((self.source_dir / name).read_bytes())
        h.update(" ".join(self.flags).encode())
        version = subprocess.run(
            [compiler, "--version"], capture_output=True, text=True, check=False
        ).stdout
        h.update(version.encode())
        h.update(_cpu_signature().encode())
        return h.hexdigest()[:16]

    def build(self, cache_dir: Path = DEFAULT_CACHE_DIR) -> Path:
        """Compile the library (if not cached yet) and return the shared object's path."""
        compiler = shutil.which("gcc") or shutil.which("cc")
        if compiler is None:
            raise ConfigurationError(f"the native {self.name} kernels need gcc; none was found")
        target = cache_dir / f"{self.name}-{self._build_key(compiler)}.so"
        if target.exists():
            return target
        cache_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=cache_dir)
        os.close(fd)
        cmd = [compiler, *self.flags, "-o", tmp, *(str(self.source_dir / f) for f in self.sources)]
        cmd.append("-lm")
        result = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            Path(tmp).unlink(missing_ok=True)
            raise ConfigurationError(
                f"compiling the native {self.name} kernels failed: {result.stderr[-2000:]}"
            )
        os.replace(tmp, target)
        return target

    def load(self, cache_dir: Path = DEFAULT_CACHE_DIR) -> ctypes.CDLL:
        """The loaded library (built on the first call); raises ConfigurationError."""
        with self._lock:
            if self._library is not None:
                return self._library
            if self._failure is not None:
                raise ConfigurationError(self._failure)
            from shared.threads import prefer_passive_waiting

            prefer_passive_waiting()  # the kernels' OpenMP runtime reads it when it loads
            try:
                lib = ctypes.CDLL(str(self.build(cache_dir)))
                self.declare(lib)
            except (ConfigurationError, OSError) as exc:
                self._failure = str(exc)
                raise ConfigurationError(self._failure) from None
            self._library = lib
            return lib

    def available(self) -> bool:
        """Whether the library can be built and loaded here."""
        try:
            self.load()
        except ConfigurationError:
            return False
        return True
