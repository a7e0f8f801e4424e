"""Exp*: the natural library's shapes, precision, determinism, extra points, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from shapes_support import smooth_momentum

from shared.errors import InvalidInput, UnknownKey
from shared.shapes.mesh_io import load_mesh
from shared.shapes.shooting import exp_map

REFERENCE_MEAN_DISTANCE = 0.02
"""Acceptance bound: seed70's Exp* lies within this mean nearest-point distance of the release's."""

REFERENCE_BBOX_SIDE = 0.07
"""Acceptance bound: and its bounding box within this much per side."""

FLOAT64_AGREEMENT = 1e-4
"""Acceptance bound: float32 Exp* agrees with float64 to this (template units, max over vertices)."""


def _natural(seeds_dir: Path, key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    template = load_mesh(seeds_dir / "natural5000" / "template.ply")
    with np.load(seeds_dir / "natural5000" / "momenta.npz") as z:
        momentum = z[key]
    return template.vertices, template.faces, momentum


def test_seed70_matches_the_release_shape(seeds_dir: Path) -> None:
    import trimesh

    q, faces, p = _natural(seeds_dir, "seed70")
    shot = exp_map(q, p).points
    ref = load_mesh(seeds_dir / "reference" / "seed70_shot.ply")
    # nearest points on the surfaces, not vertices: the reference is 13x finer
    ours = trimesh.Trimesh(shot, faces, process=False)
    theirs = trimesh.Trimesh(ref.vertices, ref.faces, process=False)
    _, to_ref, _ = trimesh.proximity.closest_point(theirs, shot)
    _, to_ours, _ = trimesh.proximity.closest_point(ours, ref.vertices[::4])
    assert to_ref.mean() <= REFERENCE_MEAN_DISTANCE
    assert to_ours.mean() <= REFERENCE_MEAN_DISTANCE
    assert np.abs(shot.min(0) - ref.vertices.min(0)).max() <= REFERENCE_BBOX_SIDE
    assert np.abs(shot.max(0) - ref.vertices.max(0)).max() <= REFERENCE_BBOX_SIDE


def test_float32_agrees_with_float64(seeds_dir: Path) -> None:
    q, _, p = _natural(seeds_dir, "seed70")
    single = exp_map(q, p)
    double = exp_map(q, p, dtype=np.float64)
    assert single.points.dtype == np.float32 and double.points.dtype == np.float64
    assert np.abs(single.points - double.points).max() <= FLOAT64_AGREEMENT
    # the shape moved by whole template units: the agreement is not that of a no-op
    assert np.abs(double.points - q).max() > 1.0


def test_native_and_torch_backends_agree(small_template) -> None:
    p = smooth_momentum(small_template, seed=3)
    a = exp_map(small_template.vertices, p, backend="native", dtype=np.float64).points
    b = exp_map(small_template.vertices, p, backend="torch", dtype=np.float64).points
    assert np.abs(a - b).max() < 1e-10
    assert np.abs(a - small_template.vertices).max() > 0.1


def test_shooting_is_deterministic(seeds_dir: Path) -> None:
    q, _, p = _natural(seeds_dir, "seed00")
    first = exp_map(q, p).points
    assert np.array_equal(first, exp_map(q, p).points)


def test_extra_points_follow_the_geodesic(small_template) -> None:
    """Points placed on template vertices must land where those vertices land."""
    p = smooth_momentum(small_template, seed=5)
    picks = np.array([0, 17, 60, 126])
    shot = exp_map(small_template.vertices, p, extra_points=small_template.vertices[picks])
    assert shot.extra_points is not None
    assert np.abs(shot.extra_points - shot.points[picks]).max() < 1e-5
    # and carrying them does not change the shape
    alone = exp_map(small_template.vertices, p).points
    assert np.array_equal(alone, shot.points)


def test_zero_momentum_is_the_identity(small_template) -> None:
    shot = exp_map(small_template.vertices, np.zeros((small_template.n_vertices, 3)))
    assert np.array_equal(shot.points, small_template.vertices.astype(np.float32))


@pytest.mark.parametrize(
    ("momenta", "message"),
    [
        (np.full((127, 3), np.nan), "NaN"),
        (np.full((127, 3), np.inf), "NaN or infinite"),
        (np.zeros((126, 3)), "126"),
        (np.zeros((127, 2)), "shape"),
    ],
)
def test_bad_momenta_are_refused(small_template, momenta: np.ndarray, message: str) -> None:
    with pytest.raises(InvalidInput, match=message):
        exp_map(small_template.vertices, momenta)


def test_unknown_backend_is_refused(small_template) -> None:
    with pytest.raises(UnknownKey, match="unknown kernel backend"):
        exp_map(small_template.vertices, np.zeros((127, 3)), backend="cuda-magic")


def test_the_native_flow_adjoint_is_the_gradient_of_the_flow() -> None:
    import torch

    from shared.shapes.kernels import NativeBackend, TorchBackend

    g = torch.Generator().manual_seed(0)
    x, q, p = (
        torch.randn(n, 3, dtype=torch.float64, generator=g, requires_grad=True)
        for n in (37, 23, 23)
    )
    native = NativeBackend()
    assert torch.autograd.gradcheck(lambda a, b, c: native.flow_torch(a, b, c, 0.9), (x, q, p))
    # and the same gradients as plain torch autograd, on more points than one block
    x, q, p = (
        torch.randn(n, 3, dtype=torch.float64, generator=g, requires_grad=True)
        for n in (700, 300, 300)
    )
    w = torch.randn(700, 3, dtype=torch.float64, generator=g)
    grads = []
    for backend in (native, TorchBackend()):
        (backend.flow_torch(x, q, p, 0.9) * w).sum().backward()
        grads.append([t.grad.clone() for t in (x, q, p)])
        for t in (x, q, p):
            t.grad = None
    for mine, theirs in zip(*grads, strict=True):
        torch.testing.assert_close(mine, theirs, rtol=1e-10, atol=1e-10)


def test_a_momentum_zero_off_control_points_shoots_like_carrying_the_rest(small_template) -> None:
    """Log*'s control points: the vertices without momentum keep none and only ride along."""
    import torch

    from shared.shapes.shooting import exp_map_torch_carrying

    n = small_template.n_vertices
    control = np.arange(0, n, 3)
    passive = np.setdiff1d(np.arange(n), control)
    p = np.zeros((n, 3))
    p[control] = smooth_momentum(small_template, seed=4)[control]
    whole = exp_map(small_template.vertices, p, dtype=np.float64).points
    q = torch.as_tensor(small_template.vertices, dtype=torch.float64)
    qc, xp = exp_map_torch_carrying(
        q[control], torch.as_tensor(p[control]), q[passive], backend="native"
    )
    assert np.abs(qc.numpy() - whole[control]).max() < 1e-10
    assert np.abs(xp.numpy() - whole[passive]).max() < 1e-10
    assert np.abs(whole - small_template.vertices).max() > 0.1
