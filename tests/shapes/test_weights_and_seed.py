"""Weight modes, combined momenta, shoot_seed and its cache, the extrapolation check."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from shared.errors import InvalidInput, UnknownKey
from shared.schemas import ShapeWeights, WeightMode
from shared.shapes.library import SeedLibrary, load_library
from shared.shapes.seed import ShapeCache, shoot_momentum, shoot_seed
from shared.shapes.weights import combine_momenta, parse_weights


@pytest.fixture
def two_seed_library(small_template) -> SeedLibrary:
    rng = np.random.default_rng(0)
    momenta = {k: (rng.normal(size=(127, 3)) * 2e-3).astype(np.float32) for k in ("a0", "b0")}
    return SeedLibrary(name="two", template=small_template, momenta=momenta)


def test_barycentric_weights_are_normalised(two_seed_library: SeedLibrary) -> None:
    lib = two_seed_library
    w = ShapeWeights(weights={"a0": 2.0, "b0": 6.0}, mode=WeightMode.barycentric)
    expected = 0.25 * lib.momenta["a0"] + 0.75 * lib.momenta["b0"]
    assert np.allclose(combine_momenta(lib, w), expected, atol=1e-9)


def test_arbitrary_weights_are_used_as_given(two_seed_library: SeedLibrary) -> None:
    lib = two_seed_library
    w = ShapeWeights(weights={"a0": 1.0, "b0": 0.9}, mode=WeightMode.arbitrary)
    combined = combine_momenta(lib, w)
    assert combined.dtype == np.float32
    assert np.allclose(combined, lib.momenta["a0"] + 0.9 * lib.momenta["b0"], atol=1e-9)


def test_unknown_keys_are_named(two_seed_library: SeedLibrary) -> None:
    with pytest.raises(UnknownKey, match="zz"):
        combine_momenta(two_seed_library, ShapeWeights(weights={"a0": 0.5, "zz": 0.5}))


@pytest.mark.parametrize(
    ("text", "mode"),
    [
        ("a0=nan", "arbitrary"),
        ("a0=inf", "barycentric"),
        ("a0=1.5", "arbitrary"),
        ("a0=1,b0=1,c0=0.5", "arbitrary"),
        ("a0=-0.1,b0=1", "barycentric"),
    ],
)
def test_weights_outside_the_mode_are_refused(text: str, mode: str) -> None:
    with pytest.raises(ValidationError):
        parse_weights(text, mode)


@pytest.mark.parametrize("text", ["a0", "a0=x", "=1", "a0=0.1,a0=0.2", ""])
def test_malformed_weight_lists_are_refused(text: str) -> None:
    with pytest.raises(InvalidInput):
        parse_weights(text)


def test_shoot_seed_carries_the_nut_and_caches(
    two_seed_library: SeedLibrary, tmp_path: Path
) -> None:
    cache = ShapeCache(folder=tmp_path / "cache")
    w = ShapeWeights(weights={"a0": 1.0, "b0": 1.0})
    first = shoot_seed(two_seed_library, w, cache)
    # the template's origin is its centre vertex 0: the nut must ride with it
    assert np.allclose(first.nut, first.mesh.vertices[0], atol=1e-5)
    assert np.abs(first.mesh.vertices - two_seed_library.template.vertices).max() > 1e-3
    again = shoot_seed(two_seed_library, w, cache)
    assert cache.hits == 1 and cache.misses == 1
    assert np.array_equal(again.mesh.vertices, first.mesh.vertices)
    cold = ShapeCache(folder=tmp_path / "cache")  # a new process finds it on disk
    assert np.array_equal(shoot_seed(two_seed_library, w, cold).mesh.vertices, first.mesh.vertices)
    assert cold.hits == 1


def test_extrapolating_four_natural_bases_does_not_self_intersect(seeds_dir: Path) -> None:
    from shared.shapes.quality import count_self_intersections

    lib = load_library("natural5000", [seeds_dir])
    # Four of the paper's bases (first specimens of species 4-7), extrapolated.
    bases = ("seed40", "seed50", "seed60", "seed70")
    w = ShapeWeights(weights=dict.fromkeys(bases, 0.5), mode=WeightMode.arbitrary)
    shape = shoot_seed(lib, w)
    assert np.ptp(shape.mesh.vertices, axis=0).max() > 1.5  # an extrapolated, real shape
    assert count_self_intersections(shape.mesh) == 0


@pytest.mark.slow
def test_folded_natural_shapes_are_unfolded_or_refused(seeds_dir: Path) -> None:
    from shared.errors import InfeasibleDesign
    from shared.shapes.quality import count_self_intersections
    from shared.shapes.unfold import UnfoldSettings

    lib = load_library("natural5000", [seeds_dir])
    # on the template's own mesh seed00-seed30 at 0.5 each meets itself (32 pairs of faces,
    # where the wing tips stretch triangles): the simulated mesh is refined there
    w = ShapeWeights(
        weights=dict.fromkeys(("seed00", "seed10", "seed20", "seed30"), 0.5),
        mode=WeightMode.arbitrary,
    )
    with pytest.raises(InfeasibleDesign) as refused:
        shoot_seed(lib, w, unfolding=UnfoldSettings(max_rounds=0))
    assert refused.value.reason == "self-intersection"
    assert "32 pairs of faces" in str(refused.value)
    shape = shoot_seed(lib, w)
    assert shape.refinement_rounds > 0 and shape.self_intersections == 0
    assert count_self_intersections(shape.mesh) == 0
    assert lib.template.n_faces < shape.mesh.n_faces <= 1.5 * lib.template.n_faces
    # the template's vertices keep their places and their shot positions
    plain = shoot_momentum(lib.template, combine_momenta(lib, w), unfolding=None)
    np.testing.assert_array_equal(
        shape.mesh.vertices[: lib.template.n_vertices], plain.mesh.vertices
    )


@pytest.mark.slow
def test_the_boat_shaped_natural_seed_is_unfolded(seeds_dir: Path) -> None:
    from shared.shapes.quality import count_self_intersections

    lib = load_library("natural5000", [seeds_dir])
    # seed120 presses two sheets together along its midrib: its slivers are split across
    # their long edges (UnfoldSettings.split_ratio), where cutting them into four did not
    # converge within max_growth
    shape = shoot_seed(lib, ShapeWeights(weights={"seed120": 1.0}, mode=WeightMode.arbitrary))
    assert shape.refinement_rounds > 0 and shape.self_intersections == 0
    assert count_self_intersections(shape.mesh) == 0
    assert shape.mesh.n_faces <= 3 * lib.template.n_faces
