"""The rigid body alone: mass model of docs/architecture.md §5 and the 6-DoF integrator."""

from __future__ import annotations

import numpy as np
import pytest

from shared.schemas import SimulationSpec
from shared.sim.masses import mass_model
from shared.sim.rigid import NUT_RADIUS_CELLS, BodyState, advance, euler_matrix
from shared.sim.testing import flat_disk


def test_mass_model_of_a_flat_disk_with_a_central_nut() -> None:
    spec = SimulationSpec()
    disk = flat_disk(2.0, rings=30, sectors=120)
    model = mass_model(disk, np.zeros(3), spec)
    radius_m = 2.0 * spec.cells_per_unit * spec.dx
    shell = spec.seed_mass * (1 - spec.nut_fraction)
    nut = spec.seed_mass * spec.nut_fraction
    nut_inertia = 0.4 * nut * (NUT_RADIUS_CELLS * spec.dx) ** 2
    assert model.mass == spec.seed_mass
    np.testing.assert_allclose(model.center, 0.0, atol=1e-12)
    # uniform thin disk: I_zz = m r²/2, I_xx = I_yy = m r²/4 (polygon: slightly less)
    assert model.inertia[2, 2] == pytest.approx(0.5 * shell * radius_m**2 + nut_inertia, rel=0.01)
    assert model.inertia[0, 0] == pytest.approx(0.25 * shell * radius_m**2 + nut_inertia, rel=0.01)
    np.testing.assert_allclose(model.inertia, model.inertia.T, atol=1e-15)


def test_the_nut_pulls_the_centre_of_mass() -> None:
    spec = SimulationSpec()
    model = mass_model(flat_disk(1.0), np.array([1.0, 0.0, 0.0]), spec)
    scale = spec.cells_per_unit * spec.dx
    assert model.center[0] == pytest.approx(spec.nut_fraction * scale, rel=1e-6)


def test_a_vein_moves_its_share_of_the_shell_onto_the_leading_edge() -> None:
    from shared.errors import InvalidInput
    from shared.shapes.procedural import leading_edge, single_wing

    wing = single_wing()
    vein = leading_edge(wing)
    x = wing.vertices[:, 0]
    assert 0 < len(vein) < 0.3 * wing.n_vertices and x[vein].mean() > x.mean()
    plain = mass_model(wing, np.zeros(3), SimulationSpec())
    spec = SimulationSpec(vein_fraction=0.3)
    veined = mass_model(wing, np.zeros(3), spec, vein)
    scale = spec.cells_per_unit * spec.dx
    shell = spec.seed_mass * (1 - spec.nut_fraction)
    # the centre of mass moves by the vein's share of the shell times the offset between
    # the vein's centroid and the uniform sheet's centre of mass
    sheet_center = plain.center / (1 - spec.nut_fraction)
    expected = plain.center + 0.3 * shell / spec.seed_mass * (
        wing.vertices[vein].mean(axis=0) * scale - sheet_center
    )
    np.testing.assert_allclose(veined.center, expected, rtol=1e-9, atol=1e-15)
    assert veined.center[0] > plain.center[0]  # toward the leading edge
    assert veined.mass == plain.mass
    assert np.all(np.linalg.eigvalsh(veined.inertia) > 0)
    np.testing.assert_allclose(veined.inertia, veined.inertia.T, atol=1e-15)
    # no vein share: the uniform shell whatever the vein
    np.testing.assert_array_equal(
        mass_model(wing, np.zeros(3), SimulationSpec(), vein).inertia, plain.inertia
    )
    with pytest.raises(InvalidInput, match="vein vertices"):
        mass_model(wing, np.zeros(3), spec)
    with pytest.raises(InvalidInput, match="out of range"):
        mass_model(wing, np.zeros(3), spec, np.array([wing.n_vertices]))


def test_euler_matrix_is_intrinsic_xyz() -> None:
    r = euler_matrix((0.3, -0.2, 0.5))
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)
    np.testing.assert_allclose(
        euler_matrix((0.0, 0.0, np.pi / 2)) @ [1, 0, 0], [0, 1, 0], atol=1e-12
    )


def test_free_fall_and_torque_free_spin() -> None:
    """Gravity alone: v = −g t; a free spinning body keeps L and an orthonormal R."""
    spec = SimulationSpec()
    model = mass_model(flat_disk(2.0), np.array([0.4, 0.1, 0.0]), spec)
    state = BodyState(
        np.zeros(3), np.zeros(3), euler_matrix((0.2, 0.1, 0.0)), np.array([1e-7, 2e-7, 3e-7])
    )
    energy0 = 0.5 * state.angular_momentum @ state.angular_velocity(model)
    for _ in range(5000):
        advance(state, model, np.zeros(3), np.zeros(3), spec.gravity, spec.dt)
    np.testing.assert_allclose(state.velocity, [0, 0, -spec.gravity * 0.5], rtol=1e-9)
    np.testing.assert_allclose(state.angular_momentum, [1e-7, 2e-7, 3e-7], rtol=1e-12)
    np.testing.assert_allclose(state.rotation @ state.rotation.T, np.eye(3), atol=1e-12)
    energy = 0.5 * state.angular_momentum @ state.angular_velocity(model)
    assert energy == pytest.approx(energy0, rel=2e-3)


def test_the_paper_model_puts_the_nut_at_the_origin_and_the_shell_on_the_vertices() -> None:
    from shared.shapes.procedural import procedural_targets

    wing = procedural_targets()["single_wing"]
    spec = SimulationSpec(mass_model="paper")
    model = mass_model(wing, np.array([5.0, 5.0, 5.0]), spec)  # the shot nut is not used
    scale = spec.cells_per_unit * spec.dx
    v = wing.vertices * scale
    expected = (1 - spec.nut_fraction) * v.mean(axis=0)  # the nut at 0 adds nothing
    np.testing.assert_allclose(model.center, expected, rtol=1e-12)
    np.testing.assert_allclose(model.nut + model.center, 0.0, atol=1e-15)


def test_a_prototypes_masses_add_up_nut_wing_and_wire() -> None:
    """A disk of paper with a wire along a diameter and the nut at its centre: the mass is
    the three summed, the centre stays, the inertia is the disk's, the rod's and the nut's."""
    from shared.schemas import PrototypeMasses

    disk = flat_disk(2.0, rings=30, sectors=120)
    masses = PrototypeMasses(
        nut_mass=8e-5,
        leaf_density=0.074,
        wire_from=(-2.0, 0.0, 0.0),
        wire_to=(2.0, 0.0, 0.0),
        wire_density=1.58e-3,
    )
    spec = SimulationSpec(mass_model="prototype", prototype=masses)
    model = mass_model(disk, np.array([9.0, 9.0, 9.0]), spec)  # the shot nut is not used
    scale = spec.cells_per_unit * spec.dx
    radius = 2.0 * scale
    leaf = 0.074 * disk.area() * scale**2
    wire = 1.58e-3 * 2 * radius
    nut_inertia = 0.4 * 8e-5 * (NUT_RADIUS_CELLS * spec.dx) ** 2
    assert model.mass == pytest.approx(8e-5 + leaf + wire, rel=1e-12)
    np.testing.assert_allclose(model.center, 0.0, atol=1e-12)
    rod = wire * (2 * radius) ** 2 / 12  # about an axis across it through its middle
    assert model.inertia[2, 2] == pytest.approx(
        0.5 * leaf * radius**2 + rod + nut_inertia, rel=0.01
    )
    assert model.inertia[1, 1] == pytest.approx(
        0.25 * leaf * radius**2 + rod + nut_inertia, rel=0.01
    )
    assert model.inertia[0, 0] == pytest.approx(0.25 * leaf * radius**2 + nut_inertia, rel=0.01)
    moved = SimulationSpec(
        mass_model="prototype", prototype=masses.model_copy(update={"nut_at": (1.0, 0.0, 0.0)})
    )
    shifted = mass_model(disk, np.zeros(3), moved)
    assert shifted.center[0] == pytest.approx(8e-5 * scale / model.mass, rel=1e-9)
    with pytest.raises(ValueError, match="needs prototype masses"):
        SimulationSpec(mass_model="prototype")
    with pytest.raises(ValueError, match="not 'shell'"):
        SimulationSpec(prototype=masses)


def test_the_natural_anatomy_follows_the_shape_through_a_rotation_and_a_mirror() -> None:
    from shared.shapes.mesh import TriangleMesh
    from shared.shapes.procedural import procedural_targets
    from shared.sim.anatomy import find_anatomy

    wing = procedural_targets()["single_wing"]
    turn = euler_matrix((0.4, -0.7, 1.9)) * np.array([-1.0, 1.0, 1.0])[:, None]  # mirrored
    moved = TriangleMesh(wing.vertices @ turn.T + np.array([3.0, -2.0, 1.0]), wing.faces)
    plain, other = find_anatomy(wing), find_anatomy(moved)
    assert plain.nut_found and other.nut_found and len(plain.vein) > 0
    np.testing.assert_allclose(turn @ plain.nut + np.array([3.0, -2.0, 1.0]), other.nut, atol=1e-9)
    np.testing.assert_array_equal(plain.vein, other.vein)
    # the built-in wing's nut bump sits at its root, the origin
    assert np.linalg.norm(plain.nut) < 0.1 * np.ptp(wing.vertices, axis=0).max()


def test_a_natural_seeds_vein_is_the_same_in_its_mirror_image(natural_seed) -> None:
    """A single wing's stations cut into arcs more than π apart (the wing and a stray
    piece); the arc split must not take such a gap for a wrap of the angle."""
    from shared.shapes.mesh import TriangleMesh
    from shared.sim.anatomy import find_anatomy

    seed = natural_seed("seed70")
    faces = np.asarray(seed.mesh.faces)
    mirrored = TriangleMesh(seed.mesh.vertices * np.array([-1.0, 1.0, 1.0]), faces[:, ::-1])
    plain, other = find_anatomy(seed.mesh), find_anatomy(mirrored)
    assert len(plain.vein) > 0
    np.testing.assert_array_equal(plain.vein, other.vein)
    assert other.sense == -plain.sense  # the mirror image turns the other way
