"""The Gaussian kernel of the shape space and the backends that sum it over point pairs.

K(x, y) = exp(-|x - y|² / σ²) times the identity (../shared/seeds/README.md). Every step of
Exp* needs, at the current (q, p), the *field*

    v_i = Σ_j K(q_i, q_j) p_j                         (dq_i/dt)
    f_i = -Σ_j ∇₁K(q_i, q_j) (p_i·p_j)
        = (2/σ²) Σ_j K(q_i, q_j) (p_i·p_j) (q_i - q_j)  (dp_i/dt)

and, for passive points x carried along the geodesic, the *flow* u(x) = Σ_j K(x, q_j) p_j.
All sums are exact (no truncation). A backend provides both on numpy arrays, and a
differentiable ``field_torch`` for Log*:

- ``native``: fused, cache-blocked, AVX-512 C kernels (``shared.shapes.native``), each
  unordered pair once; the fast CPU path. Needs gcc at first use.
- ``keops``: pykeops lazy reductions; the GPU path (also runs on CPU, slower than native).
- ``torch``: plain torch in row chunks; the fallback and an independent reference.

``resolve_backend("auto")`` picks keops where a CUDA GPU is present, else native, else torch.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from shared.errors import ConfigurationError, UnknownKey

if TYPE_CHECKING:
    import torch

DEFAULT_SIGMA = 0.6
"""Kernel width σ of the natural library, in template units."""

BACKEND_NAMES = ("auto", "native", "keops", "torch")
"""Names :func:`resolve_backend` accepts."""

TORCH_CHUNK_PAIRS = 8_000_000
"""Pairs per chunk of the torch backend (bounds its temporary (rows, n, 3) arrays)."""


@runtime_checkable
class KernelBackend(Protocol):
    """Sums of the Gaussian kernel over all pairs; arrays (n, 3), float32 or float64."""

    name: str

    def field(self, q: np.ndarray, p: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
        """(v, f) at (q, p): (n, 3) each, in the input dtype."""
        ...

    def flow(self, x: np.ndarray, q: np.ndarray, p: np.ndarray, sigma: float) -> np.ndarray:
        """u at passive points x (m, 3): (m, 3)."""
        ...

    def field_torch(self, q: torch.Tensor, p: torch.Tensor, sigma: float) -> tuple[Any, Any]:
        """(v, f) on torch tensors (n, 3), differentiable in q and p."""
        ...

    def flow_torch(self, x: torch.Tensor, q: torch.Tensor, p: torch.Tensor, sigma: float) -> Any:
        """u at passive points x (m, 3) on torch tensors, differentiable in x, q and p."""
        ...


def _torch_field(q: torch.Tensor, p: torch.Tensor, sigma: float) -> tuple[Any, Any]:
    """The field in row chunks; differentiable. Uses f_i = c(q_i Σ_j W_ij - Σ_j W_ij q_j)
    with W = K ∘ (P Pᵀ), so no (rows, n, 3) product beyond the distances is formed."""
    import torch

    n = q.shape[0]
    rows = max(1, TORCH_CHUNK_PAIRS // max(n, 1))
    inv_s2, c = 1.0 / sigma**2, 2.0 / sigma**2
    vs, fs = [], []
    for start in range(0, n, rows):
        qb, pb = q[start : start + rows], p[start : start + rows]
        k = torch.exp(-((qb[:, None, :] - q[None, :, :]) ** 2).sum(-1) * inv_s2)
        w = k * (pb @ p.T)
        vs.append(k @ p)
        fs.append(c * (qb * w.sum(1, keepdim=True) - w @ q))
    return torch.cat(vs), torch.cat(fs)


def _torch_flow(x: torch.Tensor, q: torch.Tensor, p: torch.Tensor, sigma: float) -> Any:
    import torch

    rows = max(1, TORCH_CHUNK_PAIRS // max(q.shape[0], 1))
    out = []
    for start in range(0, x.shape[0], rows):
        xb = x[start : start + rows]
        k = torch.exp(-((xb[:, None, :] - q[None, :, :]) ** 2).sum(-1) / sigma**2)
        out.append(k @ p)
    return torch.cat(out)


@dataclass
class TorchBackend:
    """Plain torch, chunked over rows: any device, any float dtype, autograd for free."""

    device: str = "cpu"
    name: str = "torch"

    def _tensors(self, *arrays: np.ndarray) -> list[Any]:
        import torch

        return [torch.as_tensor(np.ascontiguousarray(a), device=self.device) for a in arrays]

    def field(self, q: np.ndarray, p: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
        import torch

        with torch.no_grad():
            qt, pt = self._tensors(q, p)
            v, f = _torch_field(qt, pt, sigma)
        return v.cpu().numpy(), f.cpu().numpy()

    def flow(self, x: np.ndarray, q: np.ndarray, p: np.ndarray, sigma: float) -> np.ndarray:
        import torch

        with torch.no_grad():
            xt, qt, pt = self._tensors(x, q, p)
            u = _torch_flow(xt, qt, pt, sigma)
        return np.asarray(u.cpu().numpy())

    def field_torch(self, q: torch.Tensor, p: torch.Tensor, sigma: float) -> tuple[Any, Any]:
        return _torch_field(q, p, sigma)

    def flow_torch(self, x: torch.Tensor, q: torch.Tensor, p: torch.Tensor, sigma: float) -> Any:
        return _torch_flow(x, q, p, sigma)


_STDOUT_LOCK = threading.RLock()


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send what is written to stdout, by Python or by child processes, to stderr.

    pykeops prints its warnings and build lines (and its compiler's output) on stdout,
    which belongs to the caller's own output (one JSON object for --json commands).
    Re-entrant; the swap of file descriptor 1 is process-wide, hence the lock.
    """
    with _STDOUT_LOCK:
        sys.stdout.flush()
        try:
            saved = os.dup(1)
        except OSError:  # no file descriptor 1 to borrow: Python-level redirection only
            saved = -1
        try:
            if saved >= 0:
                os.dup2(2, 1)
            with contextlib.redirect_stdout(sys.stderr):
                yield
        finally:
            if saved >= 0:
                os.dup2(saved, 1)
                os.close(saved)


@dataclass
class KeOpsBackend:
    """pykeops lazy reductions (compiled per formula on first use, cached by KeOps)."""

    device: str = "cuda"
    name: str = "keops"

    def _field(self, q: Any, p: Any, sigma: float) -> tuple[Any, Any]:
        from pykeops.torch import LazyTensor

        qi, qj = LazyTensor(q[:, None, :]), LazyTensor(q[None, :, :])
        pi, pj = LazyTensor(p[:, None, :]), LazyTensor(p[None, :, :])
        dq = qi - qj
        k = (-(dq**2).sum(-1) / sigma**2).exp()
        v = (k * pj).sum(dim=1)
        f = ((2.0 / sigma**2) * k * (pi * pj).sum(-1) * dq).sum(dim=1)
        return v, f

    def _tensors(self, *arrays: np.ndarray) -> list[Any]:
        import torch

        return [torch.as_tensor(np.ascontiguousarray(a), device=self.device) for a in arrays]

    def field(self, q: np.ndarray, p: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
        import torch

        with torch.no_grad(), stdout_to_stderr():
            qt, pt = self._tensors(q, p)
            v, f = self._field(qt, pt, sigma)
        return v.cpu().numpy(), f.cpu().numpy()

    def flow(self, x: np.ndarray, q: np.ndarray, p: np.ndarray, sigma: float) -> np.ndarray:
        import torch

        with torch.no_grad(), stdout_to_stderr():
            xt, qt, pt = self._tensors(x, q, p)
            u = self._flow(xt, qt, pt, sigma)
        return np.asarray(u.cpu().numpy())

    def _flow(self, x: Any, q: Any, p: Any, sigma: float) -> Any:
        from pykeops.torch import LazyTensor

        xi, qj = LazyTensor(x[:, None, :]), LazyTensor(q[None, :, :])
        k = (-((xi - qj) ** 2).sum(-1) / sigma**2).exp()
        return (k * LazyTensor(p[None, :, :])).sum(dim=1)

    def field_torch(self, q: torch.Tensor, p: torch.Tensor, sigma: float) -> tuple[Any, Any]:
        with stdout_to_stderr():
            return self._field(q, p, sigma)

    def flow_torch(self, x: torch.Tensor, q: torch.Tensor, p: torch.Tensor, sigma: float) -> Any:
        with stdout_to_stderr():
            return self._flow(x, q, p, sigma)


@dataclass
class NativeBackend:
    """The fused C kernels on the CPU; ``field_torch`` and ``flow_torch`` use their hand-written
    adjoints."""

    cache_dir: Path | None = None
    name: str = "native"

    def __post_init__(self) -> None:
        from shared.shapes import native

        if self.cache_dir is not None:
            native.load(self.cache_dir)
        else:
            native.load()

    def field(self, q: np.ndarray, p: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
        from shared.shapes import native

        return native.field(q, p, sigma)

    def flow(self, x: np.ndarray, q: np.ndarray, p: np.ndarray, sigma: float) -> np.ndarray:
        from shared.shapes import native

        return native.flow(x, q, p, sigma)

    def field_torch(self, q: torch.Tensor, p: torch.Tensor, sigma: float) -> tuple[Any, Any]:
        from shared.shapes.native_autograd import native_field

        return native_field(q, p, sigma)

    def flow_torch(self, x: torch.Tensor, q: torch.Tensor, p: torch.Tensor, sigma: float) -> Any:
        from shared.shapes.native_autograd import native_flow

        return native_flow(x, q, p, sigma)


def _cuda_present() -> bool:
    """A cheap look for an NVIDIA device, without importing torch."""
    return Path("/dev/nvidiactl").exists()


def resolve_backend(backend: str | KernelBackend = "auto") -> KernelBackend:
    """A backend from its name (``auto``, ``native``, ``keops``, ``torch``) or as given.

    Raises UnknownKey for another name, ConfigurationError where the named one cannot run.
    """
    if not isinstance(backend, str):
        if not isinstance(backend, KernelBackend):
            raise ConfigurationError(f"{backend!r} is not a kernel backend")
        return backend
    if backend not in BACKEND_NAMES:
        raise UnknownKey(
            f"unknown kernel backend {backend!r}; choose one of {', '.join(BACKEND_NAMES)}"
        )
    if backend == "native":
        return NativeBackend()
    if backend == "torch":
        return TorchBackend()
    if backend == "keops":
        return KeOpsBackend(device="cuda" if _cuda_present() else "cpu")
    if _cuda_present():
        try:
            import pykeops  # noqa: F401
            import torch

            if torch.cuda.is_available():
                return KeOpsBackend(device="cuda")
        except ImportError:
            pass
    try:
        return NativeBackend()
    except ConfigurationError:
        return TorchBackend()
