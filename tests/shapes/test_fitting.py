"""Log*: recovering a shape shot from a known momentum; the varifold data term."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from shapes_support import smooth_momentum

from shared.errors import InvalidInput
from shared.shapes.fit_settings import FitSettings
from shared.shapes.fitting import fit_momentum
from shared.shapes.shooting import exp_map
from shared.shapes.varifold import VarifoldKernel, face_measure, mesh_measure, varifold_distance

RECOVERY_TOLERANCE = 0.01
"""Acceptance bound: Log* recovers the shape to a mean distance of 1 % of the target's diagonal."""


@pytest.mark.slow
def test_log_recovers_a_shot_shape(small_template) -> None:
    p_true = smooth_momentum(small_template, seed=1)
    target = small_template.with_vertices(
        exp_map(small_template.vertices, p_true).points.astype(np.float64)
    )
    diagonal = float(np.linalg.norm(np.ptp(target.vertices, axis=0)))
    assert diagonal > 3.0  # a real deformation of the 1.08-wide disk, not a near-identity
    seen: list[int] = []
    result = fit_momentum(small_template, target, progress=lambda i, n, f: seen.append(i))
    assert result.mean_distance <= RECOVERY_TOLERANCE * diagonal
    assert result.iterations == len(seen) > 0
    assert result.momentum.shape == (small_template.n_vertices, 3)
    assert result.momentum.dtype == np.float32
    # the answer is a geodesic: shooting the returned momentum gives the returned shape
    shot = exp_map(small_template.vertices, result.momentum).points
    assert np.abs(shot - result.shape.vertices).max() < 1e-4


def test_varifold_distance_is_zero_on_itself_and_sees_orientation(small_template) -> None:
    import torch

    kernel = VarifoldKernel(space=0.2)
    same = mesh_measure(small_template, torch.float64)
    flipped = type(small_template)(small_template.vertices, small_template.faces[:, ::-1].copy())
    assert abs(float(varifold_distance(same, same, kernel))) < 1e-9
    e_flip = float(varifold_distance(same, mesh_measure(flipped, torch.float64), kernel))
    shifted = small_template.with_vertices(small_template.vertices + np.array([0.05, 0.0, 0.0]))
    e_shift = float(varifold_distance(same, mesh_measure(shifted, torch.float64), kernel))
    assert e_flip > e_shift > 0


def test_fit_settings_must_match_stage_for_stage(small_template) -> None:
    with pytest.raises(InvalidInput, match="one entry per stage"):
        fit_momentum(small_template, small_template, FitSettings(widths=(0.1,), iterations=(1, 2)))


@pytest.mark.parametrize("dtype_name, tolerance", [("float64", 1e-10), ("float32", 1e-4)])
def test_native_varifold_matches_torch_in_value_and_gradient(
    small_template, dtype_name: str, tolerance: float
) -> None:
    import torch

    from shared.shapes import native

    if not native.available():
        pytest.skip("the native kernels need gcc")
    dtype = getattr(torch, dtype_name)
    faces = torch.as_tensor(small_template.faces)
    bent = small_template.with_vertices(
        small_template.vertices + 0.2 * np.sin(3 * small_template.vertices[:, [1, 2, 0]])
    )
    target = mesh_measure(bent, dtype)
    kernel = VarifoldKernel(space=0.15)
    answers = []
    for backend in ("torch", "native"):
        q = torch.tensor(small_template.vertices * 1.3, dtype=dtype, requires_grad=True)
        e = varifold_distance(face_measure(q, faces), target, kernel, backend=backend)
        e.backward()
        answers.append((float(e.detach()), q.grad.detach().numpy()))
    (e_torch, g_torch), (e_native, g_native) = answers
    assert e_torch > 0.01
    assert abs(e_native - e_torch) <= tolerance * e_torch
    assert np.abs(g_native - g_torch).max() <= tolerance * np.abs(g_torch).max()


def test_coarse_steps_and_control_points_must_be_positive(small_template) -> None:
    with pytest.raises(InvalidInput, match="coarse_steps"):
        fit_momentum(small_template, small_template, FitSettings(coarse_steps=0))
    with pytest.raises(InvalidInput, match="control_points"):
        fit_momentum(small_template, small_template, FitSettings(control_points=0))


def test_the_face_measure_gradient_has_the_same_bits_every_time() -> None:
    import torch

    from shared.shapes.template import disk_template

    # big enough for torch to spread the gradient's scatter over threads
    template = disk_template(rings=40)
    faces = torch.as_tensor(template.faces)
    weights = torch.randn(len(faces), 7, generator=torch.Generator().manual_seed(0))
    grads = []
    for _ in range(8):
        q = torch.tensor(template.vertices, dtype=torch.float32, requires_grad=True)
        centres, normals, areas = face_measure(q, faces)
        out = torch.cat([centres, normals, areas[:, None]], dim=1)
        (out * weights).sum().backward()
        grads.append(q.grad.numpy().copy())
    assert all(np.array_equal(grads[0], g) for g in grads[1:])


def test_log_starts_from_the_nearest_library_blend(small_template) -> None:
    library = {f"s{k}": smooth_momentum(small_template, seed=10 + k) for k in range(4)}
    truth = 0.7 * library["s1"] + 0.4 * library["s2"]
    target = small_template.with_vertices(
        exp_map(small_template.vertices, truth).points.astype(np.float64)
    )
    # no full-momentum stage: the answer is the blend itself
    only_blend = FitSettings(widths=(), iterations=(), blend_candidates=3, blend_iterations=30)
    result = fit_momentum(small_template, target, only_blend, library=library)
    assert set(result.blend) <= set(library) and len(result.blend) == 3
    assert all(0.0 <= w <= 1.0 for w in result.blend.values())
    expected = sum(w * library[k] for k, w in result.blend.items())
    np.testing.assert_allclose(result.momentum, expected, atol=1e-6)
    again = fit_momentum(small_template, target, only_blend, library=library)
    assert again.blend == result.blend
    zero = fit_momentum(small_template, target, FitSettings(widths=(), iterations=()))
    assert result.relative_distance < 0.5 * zero.relative_distance


@pytest.mark.long  # two whole fits of a 5000-vertex seed: minutes on 2 cores
def test_log_fits_a_withheld_natural_seed_the_same_twice(seeds_dir) -> None:
    from shared.shapes.fit_settings import FROM_LIBRARY
    from shared.shapes.library import load_library

    lib = load_library("natural5000", [seeds_dir])
    t = lib.template
    target = t.with_vertices(exp_map(t.vertices, lib.momentum("seed71")).points.astype(float))
    others = {k: m for k, m in lib.momenta.items() if k != "seed71"}
    first = fit_momentum(t, target, FROM_LIBRARY, library=others)
    assert "seed71" not in first.blend
    assert first.relative_distance <= RECOVERY_TOLERANCE
    again = fit_momentum(t, target, FROM_LIBRARY, library=others)
    np.testing.assert_array_equal(again.momentum, first.momentum)


def test_log_on_control_points_answers_a_momentum_zero_off_them(small_template) -> None:
    from shared.shapes.fitting import control_owners, control_point_indices, lump_momentum

    control = control_point_indices(small_template, 40)
    assert len(control) == 40 == len(set(control.tolist()))
    assert np.array_equal(control, control_point_indices(small_template, 40))
    everything = control_point_indices(small_template, 10**6)
    assert np.array_equal(everything, np.arange(small_template.n_vertices))
    library = {f"s{k}": smooth_momentum(small_template, seed=20 + k) for k in range(3)}
    lumped = lump_momentum(control_owners(small_template, control), 40, library["s0"])
    np.testing.assert_allclose(lumped.sum(axis=0), library["s0"].sum(axis=0), rtol=1e-5, atol=1e-6)
    target = small_template.with_vertices(
        exp_map(small_template.vertices, 0.6 * library["s1"]).points.astype(np.float64)
    )
    settings = FitSettings(
        widths=(0.1, 0.04), iterations=(10, 10), control_points=40, blend_candidates=2
    )
    result = fit_momentum(small_template, target, settings, library=library)
    off = np.setdiff1d(np.arange(small_template.n_vertices), control)
    assert not result.momentum[off].any() and result.momentum[control].any()
    # the reported shape is the momentum's own Exp* on the whole template
    shot = exp_map(small_template.vertices, result.momentum).points
    np.testing.assert_allclose(result.shape.vertices, shot, atol=1e-6)
    start = fit_momentum(
        small_template, target, FitSettings(widths=(), iterations=()), library=library
    )
    assert result.relative_distance < start.relative_distance


def test_a_first_step_of_its_reach_moves_the_fastest_control_point_that_far(
    small_template,
) -> None:
    from shared.shapes.fitting import step_reach
    from shared.shapes.kernels import DEFAULT_SIGMA, resolve_backend

    backend = resolve_backend("auto")
    q = np.asarray(small_template.vertices[:30])
    g = 1e3 * smooth_momentum(small_template, seed=3)[:30].astype(np.float64).ravel()
    reach = step_reach(q, backend, DEFAULT_SIGMA, 0.02)
    length = reach(g)
    step = (length * g / np.linalg.norm(g)).reshape(q.shape)
    v, _ = backend.field(q, step, DEFAULT_SIGMA)
    assert np.linalg.norm(v, axis=1).max() == pytest.approx(0.02, rel=1e-6)
    assert reach(10 * g) == pytest.approx(length, rel=1e-9)  # the direction's, not g's size
    assert reach(np.zeros_like(g)) == 1.0


def test_the_first_stage_also_runs_from_zero_and_the_lower_objective_goes_on(
    small_template,
) -> None:
    library = {f"s{k}": smooth_momentum(small_template, seed=30 + k) for k in range(2)}
    truth = 0.5 * library["s0"] + smooth_momentum(small_template, seed=41)
    target = small_template.with_vertices(
        exp_map(small_template.vertices, truth).points.astype(np.float64)
    )
    settings = FitSettings(
        widths=(0.2, 0.1), iterations=(10, 10), blend_candidates=2, tolerance=0.01, first_step=0.25
    )
    result = fit_momentum(small_template, target, settings, library=library)
    names = [s.name for s in result.stages]
    assert names[0] == "blend" and names.count("stage 1") == 1 and names[-1] == "stage 2"
    from_blend, from_zero = "stage 1 from the blend" in names, "stage 1 from zero" in names
    assert from_blend != from_zero  # the start that lost is reported under its own name
    assert bool(result.blend) == from_zero  # the blend is the fit's start only where it won
    again = fit_momentum(small_template, target, settings, library=library)
    np.testing.assert_array_equal(again.momentum, result.momentum)


def test_a_stage_sees_twice_the_nearest_distance_and_the_answer_is_the_nearest_stage(
    small_template,
) -> None:
    """Four control points cannot hold the first stage's shape (its momentum lumps onto
    them): the second stage ends further off, and the fit answers with the first's."""
    truth = 2.0 * smooth_momentum(small_template, seed=5)
    target = small_template.with_vertices(
        exp_map(small_template.vertices, truth).points.astype(np.float64)
    )
    settings = FitSettings(
        widths=(0.2, 0.01),
        iterations=(20, 5),
        control_points=(64, 4),
        tolerance=0.01,
        first_step=0.25,
        reach_factor=2.0,
    )
    result = fit_momentum(small_template, target, settings)
    first, second = result.stages
    assert second.width == pytest.approx(2.0 * first.relative_distance, rel=1e-12)
    assert second.relative_distance > first.relative_distance
    assert result.relative_distance == pytest.approx(first.relative_distance, rel=1e-3)
    plain = fit_momentum(small_template, target, replace(settings, reach_factor=0.0))
    assert plain.stages[1].width == 0.01
