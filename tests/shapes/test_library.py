"""Seed libraries: loading checks, references by name and path, the release importer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from shapes_support import count_lobes

from shared.errors import LibraryError, UnknownKey
from shared.shapes.library import load_library, write_library
from shared.shapes.procedural import procedural_targets
from shared.shapes.quality import count_self_intersections
from shared.shapes.release import import_release
from shared.shapes.shooting import exp_map


@pytest.fixture
def tiny_library(tmp_path: Path, small_template) -> Path:
    """A valid two-seed library folder on the 127-vertex disk."""
    momenta = {"a0": np.zeros((127, 3), np.float32), "b0": np.ones((127, 3), np.float32) * 1e-3}
    return write_library(tmp_path / "tiny", small_template, momenta)


def test_builtin_library_loads_and_is_consistent() -> None:
    lib = load_library("builtin")
    assert lib.name == "builtin"
    assert len(lib.keys) >= 6
    assert set(lib.species) == set(lib.keys)
    for key in lib.keys:
        m = lib.momentum(key)
        assert m.shape == (lib.template.n_vertices, 3) and m.dtype == np.float32
        assert np.abs(m).max() > 0  # fitted, not a placeholder


def test_natural_library_by_name(seeds_dir: Path) -> None:
    lib = load_library("natural5000", [seeds_dir])
    assert lib.template.n_vertices == 5000
    assert len(lib.keys) == 55 and "seed70" in lib.keys
    assert lib.species["seed70"]


def test_unknown_key_names_the_library(tiny_library: Path) -> None:
    lib = load_library(tiny_library)
    with pytest.raises(UnknownKey, match="'zz'"):
        lib.momentum("zz")


@pytest.mark.parametrize("ref", ["..", ".hidden", "a/../../etc", "../tiny"])
def test_names_cannot_escape_their_folder(tiny_library: Path, ref: str) -> None:
    with pytest.raises(LibraryError):
        load_library(ref, [tiny_library.parent], allow_paths=False)


def test_missing_library_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(LibraryError, match="not found"):
        load_library("nosuch", [tmp_path])


def _corrupt(folder: Path, **arrays: np.ndarray) -> None:
    with np.load(folder / "momenta.npz") as z:
        data = {k: z[k] for k in z.files}
    data.update(arrays)
    np.savez(folder / "momenta.npz", **data)


@pytest.mark.parametrize(
    ("array", "message"),
    [
        (np.zeros((126, 3), np.float32), r"shape \(126, 3\)"),
        (np.zeros((127, 3), np.int64), "float array"),
        (np.full((127, 3), np.nan, np.float32), "NaN or infinite"),
        (np.full((127, 3), np.inf, np.float64), "NaN or infinite"),
    ],
)
def test_bad_momentum_names_file_and_key(
    tiny_library: Path, array: np.ndarray, message: str
) -> None:
    _corrupt(tiny_library, b0=array)
    with pytest.raises(LibraryError, match=message) as info:
        load_library(tiny_library)
    assert "momenta.npz" in str(info.value) and "[b0]" in str(info.value)


def test_duplicate_species_rows_are_refused(tiny_library: Path) -> None:
    csv = tiny_library / "species.csv"
    csv.write_text(csv.read_text() + "a0,0,again,1\n")
    with pytest.raises(LibraryError, match="'a0' appears more than once"):
        load_library(tiny_library)


def test_species_row_without_momentum_is_refused(tiny_library: Path) -> None:
    csv = tiny_library / "species.csv"
    csv.write_text(csv.read_text() + "c9,9,ghost,0\n")
    with pytest.raises(LibraryError, match="'c9' has no momentum"):
        load_library(tiny_library)


def test_malformed_template_is_refused(tiny_library: Path) -> None:
    (tiny_library / "template.ply").write_text("ply\nformat nonsense\n")
    with pytest.raises(LibraryError, match="template"):
        load_library(tiny_library)


def test_release_import_matches_the_converted_library(seeds_dir: Path, tmp_path: Path) -> None:
    natural = load_library("natural5000", [seeds_dir])
    lib = import_release([seeds_dir / "release-pt"], natural.template, tmp_path / "rel")
    assert sorted(lib.keys) == ["seed00", "seed70"]
    for key in lib.keys:
        assert np.array_equal(lib.momentum(key), natural.momentum(key))
    assert lib.species["seed70"] == "species 7"


def test_release_file_with_a_non_tensor_is_refused(tmp_path: Path, small_template) -> None:
    import torch

    bad = tmp_path / "seed11.pt"
    torch.save({"momentum": torch.zeros(127, 3)}, bad)
    with pytest.raises(LibraryError, match=r"seed11\.pt: holds a dict"):
        import_release([bad], small_template, tmp_path / "out")


@pytest.mark.filterwarnings("ignore:Detected pickle protocol")
def test_release_file_that_needs_pickle_is_refused(tmp_path: Path, small_template) -> None:
    import pickle

    bad = tmp_path / "seed12.pt"
    bad.write_bytes(pickle.dumps(object()))
    with pytest.raises(LibraryError, match=r"seed12\.pt"):
        import_release([bad], small_template, tmp_path / "out")


@pytest.mark.parametrize("key, wings", [("paired_wings", 2), ("three_wings", 3), ("five_wings", 5)])
def test_builtin_winged_seeds_have_their_wings(key: str, wings: int) -> None:
    # the five-winged fit once merged into three wings (template rim spacing ≈ σ); the
    # template's own mesh, not refined, must not fold either (at the nut, where the
    # template's centre is drawn in)
    lib = load_library("builtin")
    shot = exp_map(lib.template.vertices, lib.momentum(key)).points.astype(np.float64)
    shape = lib.template.with_vertices(shot)
    assert count_lobes(procedural_targets()[key]) == wings
    assert count_lobes(shape) == wings
    assert count_self_intersections(shape) == 0
