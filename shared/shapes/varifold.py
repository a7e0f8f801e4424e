"""The oriented varifold distance between triangle meshes (Kaltenmark et al. 2017).

A mesh is the measure Σ_f a_f δ_(c_f, n_f) over its faces (area a_f, centre c_f, unit
normal n_f). Two such measures are compared through the kernel

    k((x, u), (y, w)) = exp(-|x - y|² / σ_x²) · exp(-|u - w|² / σ_n²)

(a Gaussian in space times an oriented Gaussian on the sphere of normals: flipped normals do
not match), so that ⟨S, T⟩ = Σ_f Σ_g a_f b_g k(...) and the data term of Log* is
e(S, T) = ⟨S, S⟩ - 2⟨S, T⟩ + ⟨T, T⟩ = |μ_S - μ_T|² ≥ 0.

The inner product is a torch autograd function that computes its value and its gradients in
one pass, keeping only O(n) memory: no n_S × n_T graph is ever stored. On CPU tensors it
runs the fused native kernel (``shared.shapes.native.varifold``, ~40× plain torch at 10⁴
faces); elsewhere, or where gcc is missing, plain torch in chunks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from shared.errors import InvalidInput
from shared.shapes.mesh import TriangleMesh

DEFAULT_NORMAL_SIGMA = 0.5
"""σ_n of the orientation kernel (on unit normals: normals 60° apart weigh exp(-4))."""

VARIFOLD_BACKENDS = ("auto", "native", "torch")
"""Names :func:`inner` accepts."""

CHUNK_PAIRS = 4_000_000
"""Face pairs per chunk of the inner product (bounds its temporary matrices)."""


@dataclass(frozen=True)
class VarifoldKernel:
    """Widths of the data term's kernel: ``space`` σ_x (template units), ``normal`` σ_n."""

    space: float
    normal: float = DEFAULT_NORMAL_SIGMA


def face_measure(vertices: Any, faces: Any) -> tuple[Any, Any, Any]:
    """(centres (m, 3), unit normals (m, 3), areas (m,)) of a mesh, torch, differentiable.

    ``vertices`` (n, 3) float, ``faces`` (m, 3) int64. Deterministic: its gradient has the
    same bits on every run.
    """
    import torch

    # index_select per corner, not vertices[faces]: the backward of advanced indexing adds
    # into shared vertices from several threads in no fixed order (different bits from run
    # to run); index_select's backward adds them in index order
    a, b, c = (vertices.index_select(0, faces[:, k]) for k in range(3))
    centres = (a + b + c) / 3.0
    cross = torch.linalg.cross(b - a, c - a, dim=1)
    twice_area = torch.linalg.norm(cross, dim=1).clamp_min(1e-20)
    return centres, cross / twice_area[:, None], 0.5 * twice_area


def _inner_and_grads(
    c1: Any, n1: Any, a1: Any, c2: Any, n2: Any, a2: Any, kernel: VarifoldKernel, need2: bool
) -> tuple[Any, ...]:
    import torch

    inv_x, inv_n = 1.0 / kernel.space**2, 1.0 / kernel.normal**2
    rows = max(1, CHUNK_PAIRS // max(len(c2), 1))
    total = torch.zeros((), dtype=torch.float64, device=c1.device)
    g_c1, g_n1, g_a1 = torch.empty_like(c1), torch.empty_like(n1), torch.empty_like(a1)
    g_c2, g_n2, g_a2 = torch.zeros_like(c2), torch.zeros_like(n2), torch.zeros_like(a2)
    sq2 = (c2 * c2).sum(1)
    for s in range(0, len(c1), rows):
        cb, nb, ab = c1[s : s + rows], n1[s : s + rows], a1[s : s + rows]
        d2 = ((cb * cb).sum(1)[:, None] + sq2[None, :] - 2.0 * cb @ c2.T).clamp_min(0.0)
        # |u - w|² = 2 - 2 u·w on unit normals
        ko = torch.exp(-d2 * inv_x + (2.0 * (nb @ n2.T) - 2.0) * inv_n)
        w = ab[:, None] * ko * a2[None, :]
        total += w.sum(dtype=torch.float64)
        g_a1[s : s + rows] = ko @ a2
        rs = w.sum(1, keepdim=True)
        g_c1[s : s + rows] = -2.0 * inv_x * (cb * rs - w @ c2)
        g_n1[s : s + rows] = 2.0 * inv_n * (w @ n2)
        if need2:
            g_a2 += ko.T @ ab
            cs = w.sum(0)[:, None]
            g_c2 += -2.0 * inv_x * (c2 * cs - w.T @ cb)
            g_n2 += 2.0 * inv_n * (w.T @ nb)
    return total, g_c1, g_n1, g_a1, g_c2, g_n2, g_a2


def _native_inner_and_grads(
    c1: Any, n1: Any, a1: Any, c2: Any, n2: Any, a2: Any, kernel: VarifoldKernel, need2: bool
) -> tuple[Any, ...]:
    """As :func:`_inner_and_grads`, by the native kernel (CPU tensors of one dtype)."""
    import torch

    from shared.shapes import native

    def side(s: tuple[Any, ...], t: tuple[Any, ...]) -> tuple[Any, ...]:
        arrays = [tuple(x.detach().numpy() for x in m) for m in (s, t)]
        total, *grads = native.varifold(arrays[0], arrays[1], kernel.space, kernel.normal)
        return (torch.tensor(total, dtype=torch.float64), *map(torch.from_numpy, grads))

    s, t = (c1, n1, a1), (c2, n2, a2)
    total, *g1 = side(s, t)
    if not need2:
        g2 = [torch.zeros_like(x) for x in t]
    elif all(x is y for x, y in zip(s, t, strict=True)):
        # ⟨S, S⟩: by symmetry the second side's gradient is the first's
        g2 = g1
    else:
        g2 = list(side(t, s)[1:])
    return (total, *g1, *g2)


def _use_native(tensors: tuple[Any, ...]) -> bool:
    import torch

    from shared.shapes import native

    dtypes = {x.dtype for x in tensors}
    cpu = all(x.device.type == "cpu" for x in tensors)
    real = dtypes <= {torch.float32} or dtypes <= {torch.float64}
    return cpu and real and native.available()


def _make_function() -> Any:
    import torch

    class _Inner(torch.autograd.Function):
        @staticmethod
        def forward(ctx: Any, c1, n1, a1, c2, n2, a2, kernel, use_native):
            need2 = any(t.requires_grad for t in (c2, n2, a2))
            compute = _native_inner_and_grads if use_native else _inner_and_grads
            with torch.no_grad():
                out = compute(c1, n1, a1, c2, n2, a2, kernel, need2)
            ctx.save_for_backward(*out[1:])
            return out[0].to(c1.dtype)

        @staticmethod
        def backward(ctx: Any, grad: Any):
            grads = [grad * g for g in ctx.saved_tensors]
            return (*grads, None, None)

    return _Inner


_INNER: Any = None


def inner(
    s: tuple[Any, Any, Any],
    t: tuple[Any, Any, Any],
    kernel: VarifoldKernel,
    backend: str = "auto",
) -> Any:
    """⟨μ_s, μ_t⟩ for face measures ``(centres, normals, areas)``; differentiable scalar.

    ``backend``: "native", "torch", or "auto" (native on CPU tensors where it builds).
    """
    global _INNER
    if _INNER is None:
        _INNER = _make_function()
    if backend not in VARIFOLD_BACKENDS:
        raise InvalidInput(f"varifold backend must be one of {VARIFOLD_BACKENDS}, not {backend!r}")
    use_native = backend == "native" or (backend == "auto" and _use_native((*s, *t)))
    return _INNER.apply(*s, *t, kernel, use_native)


def varifold_distance(
    s: tuple[Any, Any, Any],
    t: tuple[Any, Any, Any],
    kernel: VarifoldKernel,
    t_self: Any = None,
    backend: str = "auto",
) -> Any:
    """e = ⟨s, s⟩ - 2⟨s, t⟩ + ⟨t, t⟩ (pass ``t_self`` = ⟨t, t⟩ when it is already known)."""
    tt = inner(t, t, kernel, backend) if t_self is None else t_self
    return inner(s, s, kernel, backend) - 2.0 * inner(s, t, kernel, backend) + tt


def mesh_measure(mesh: TriangleMesh, dtype: Any = None) -> tuple[Any, Any, Any]:
    """The face measure of a TriangleMesh as torch tensors (float32 by default)."""
    import torch

    v = torch.as_tensor(np.asarray(mesh.vertices), dtype=dtype or torch.float32)
    f = torch.as_tensor(mesh.faces)
    return face_measure(v, f)


def farthest_point_sample(points: np.ndarray, count: int) -> np.ndarray:
    """(K,) sorted indices of a farthest-point sample of ``count`` of ``points`` (n, 3), from
    the point nearest their centroid; all of them where ``count`` >= n. Deterministic, and
    nested: the sample of K points is part of every larger one."""
    points = np.asarray(points, dtype=np.float64)
    if count >= len(points):
        return np.arange(len(points))
    first = int(np.argmin(np.linalg.norm(points - points.mean(axis=0), axis=1)))
    chosen = [first]
    gap = np.linalg.norm(points - points[first], axis=1)
    for _ in range(count - 1):
        nxt = int(np.argmax(gap))
        chosen.append(nxt)
        gap = np.minimum(gap, np.linalg.norm(points - points[nxt], axis=1))
    return np.array(sorted(chosen))


@dataclass(frozen=True)
class FaceClusters:
    """Faces grouped into ``count`` clusters (each face to its nearest farthest-point sample
    of the face centres): ``order`` (m,) sorts the faces by cluster, ``ends`` (K,) where each
    cluster's run ends in that order."""

    order: np.ndarray
    ends: np.ndarray

    @property
    def count(self) -> int:
        return len(self.ends)


def face_clusters(centres: np.ndarray, count: int) -> FaceClusters:
    """:class:`FaceClusters` of ``count`` clusters of faces with these centres (m, 3)."""
    from scipy.spatial import cKDTree

    centres = np.asarray(centres, dtype=np.float64)
    sample = farthest_point_sample(centres, count)
    labels = np.asarray(cKDTree(centres[sample]).query(centres)[1])
    order = np.argsort(labels, kind="stable")
    ends = np.cumsum(np.bincount(labels, minlength=len(sample)))
    return FaceClusters(order=order, ends=ends)


def compress_measure(measure: tuple[Any, Any, Any], clusters: FaceClusters) -> tuple[Any, Any, Any]:
    """A face measure with each cluster of faces merged into one: its area the cluster's,
    its centre the area-weighted mean, its normal the area-weighted mean direction.

    At a kernel width several times a cluster's size the inner products barely change, at a
    fraction of the pairs. Differentiable; the sums run in a fixed order (float64 prefix
    sums), so the gradient has the same bits on every run.
    """
    import torch

    centres, normals, areas = measure
    order = torch.as_tensor(clusters.order, device=areas.device)
    ends = torch.as_tensor(clusters.ends - 1, device=areas.device)

    def sums(x: Any) -> Any:
        run = torch.cumsum(x.index_select(0, order).double(), dim=0).index_select(0, ends)
        return torch.diff(run, dim=0, prepend=torch.zeros_like(run[:1])).to(x.dtype)

    a = sums(areas[:, None])[:, 0]
    c = sums(centres * areas[:, None]) / a.clamp_min(1e-30)[:, None]
    n = sums(normals * areas[:, None])
    n = n / torch.linalg.norm(n, dim=1).clamp_min(1e-30)[:, None]
    return c, n, a
