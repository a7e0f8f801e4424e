"""Unfolding: red-green refinement of the template, carried along the same geodesic."""

from __future__ import annotations

import numpy as np
from shapes_support import smooth_momentum

from shared.shapes.intersections import intersecting_pairs, intersecting_pairs_near
from shared.shapes.mesh import TriangleMesh
from shared.shapes.quality import quality_report
from shared.shapes.shooting import carry, exp_map
from shared.shapes.template import disk_template
from shared.shapes.unfold import edge_table, refine, unfold


def test_refinement_is_conforming_and_keeps_the_disk() -> None:
    template = disk_template(rings=5)
    edges, _ = edge_table(template.faces)
    rng = np.random.default_rng(4)
    marked = rng.random(len(edges)) < 0.15
    vertices, faces, whole = refine(template.vertices, template.faces, marked)
    fine = TriangleMesh(vertices, faces)
    report = quality_report(fine)
    # no hanging vertex: still one manifold disk, every face of positive area, +z normals
    assert report.euler_characteristic == 1 and report.nonmanifold_edges == 0
    assert report.degenerate_faces == 0 and report.components == 1
    assert (fine.face_normals()[:, 2] > 0).all()
    assert np.isclose(fine.area(), template.area())
    # the template's vertices keep their indices; unsplit faces come first, in order
    np.testing.assert_array_equal(vertices[: template.n_vertices], template.vertices)
    kept = ~marked[edge_table(template.faces)[1]].any(axis=1)
    assert whole <= kept.sum()
    assert set(map(tuple, faces[:whole])) <= set(map(tuple, template.faces[kept]))
    assert len(vertices) > template.n_vertices


def test_carried_points_match_points_shot_along() -> None:
    template = disk_template(rings=4)
    p = smooth_momentum(template, seed=5)
    x = np.random.default_rng(1).uniform(-0.4, 0.4, size=(20, 3))
    along = exp_map(template.vertices, p, extra_points=x, backend="torch")
    later = exp_map(template.vertices, p, keep_path=True, backend="torch")
    np.testing.assert_array_equal(later.points, along.points)
    np.testing.assert_array_equal(carry(later, x, backend="torch"), along.extra_points)


def test_pairs_near_a_focus_are_those_of_the_full_search() -> None:
    rng = np.random.default_rng(7)
    vertices = rng.uniform(0, 3, size=(300, 3))
    faces = np.array([rng.choice(300, 3, replace=False) for _ in range(200)])
    mesh = TriangleMesh(vertices, faces)
    full = intersecting_pairs(mesh)
    assert len(full) > 10
    focus = np.arange(0, 200, 9)
    expected = full[np.isin(full, focus).any(axis=1)]
    np.testing.assert_array_equal(intersecting_pairs_near(mesh, focus), expected)


def test_a_clean_shape_is_left_as_it_is() -> None:
    template = disk_template(rings=4)
    shot = exp_map(template.vertices, 0.2 * smooth_momentum(template, seed=2), keep_path=True)
    done = unfold(template, shot)
    assert done.rounds == 0 and done.self_intersections == 0
    np.testing.assert_array_equal(done.mesh.faces, template.faces)
