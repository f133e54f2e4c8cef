"""Primitives of §5.4 and the two regions of interest (eqs. 5.17, 5.18)."""

import numpy as np
import pytest
import trimesh

from core.control.geometry import (
    Cone,
    ConeTrunk,
    Cylinder,
    Disk,
    Line,
    Plane,
    PyramidTrunk,
)

RNG = np.random.default_rng(3)
TABLE = Plane(np.array([0.0, 0.0, 1.0]), 0.06)


def test_plucker_squared_distance_matches_brute_force():
    for _ in range(20):
        a, d, p = RNG.normal(size=3), RNG.normal(size=3), RNG.normal(size=3)
        line = Line.through(a, d)
        t = np.linspace(-20, 20, 200001)
        brute = np.min(np.linalg.norm(a + np.outer(t, d / np.linalg.norm(d)) - p, axis=1))
        assert np.isclose(line.distance(p), brute, atol=1e-3)
        assert np.isclose(line.squared_distance(p), line.perpendicular(p) @ line.perpendicular(p))
        assert np.allclose(np.cross(line.point, line.direction), line.moment)


def test_plane_signed_distance_and_half_spaces():
    plane = Plane.through([0, 0, 1], [0, 0, 2])
    assert plane.distance(np.array([3.0, 1.0, 1.5])) == pytest.approx(0.5)
    assert plane.above(np.array([0, 0, 1.1])) and not plane.above(np.array([0, 0, 0.9]))
    assert np.allclose(plane.project(np.array([1.0, 2.0, 5.0])), [1, 2, 1])


def test_cylinder_disk_cone_membership():
    cyl = Cylinder(Line.through([0, 0, 0], [0, 0, 1]), 0.1)
    assert cyl.contains(np.array([0.05, 0.05, 7.0])) and not cyl.contains(np.array([0.2, 0, 0]))
    disk = Disk(np.array([0, 0, 0.0]), np.array([0, 0, 1.0]), 0.1)
    assert disk.contains(np.array([0.05, 0, 0])) and not disk.contains(np.array([0.05, 0, 0.01]))
    cone = Cone(np.array([0, 0, 1.0]), disk)
    assert cone.contains(np.array([0.0, 0.0, 0.5])) and cone.contains(np.array([0.04, 0, 0.5]))
    assert not cone.contains(np.array([0.06, 0, 0.5])) and not cone.contains(np.array([0, 0, 1.1]))


@pytest.mark.parametrize("anchor", [0.0, 0.009])
def test_pyramid_trunk_contains_start_and_narrows_to_the_target_square(anchor):
    centre, side = np.array([0.2, 0.3, 0.0]), 0.087
    start = np.array([0.45, 0.1, 0.3])
    trunk = PyramidTrunk.around(TABLE, centre, side, start, anchor=anchor)
    assert trunk.slope > 0 and trunk.contains(start) and trunk.signed_distance(start) > 0
    # the side planes meet the target square edges at the anchor height
    for u in ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]):
        edge = np.array([0.2, 0.3, 0.06 + anchor]) + side / 2 * np.array(u, float)
        assert min(abs(p.distance(edge)) for p in trunk.planes) < 1e-12
    # everything of the trunk at or below the anchor height projects into the target square
    for _ in range(2000):
        p = np.r_[centre[:2] + RNG.uniform(-0.1, 0.1, 2), 0.06 + RNG.uniform(0, anchor + 1e-12)]
        if trunk.contains(p):
            assert trunk.in_target(p, tol=1e-9)
    assert not trunk.contains(np.array([0.2, 0.3, 0.05]))  # below the target plane


def test_pyramid_trunk_is_vertical_when_the_start_is_above_the_square():
    trunk = PyramidTrunk.around(TABLE, [0.0, 0.0, 0.0], 0.087, [0.01, -0.02, 0.4])
    assert trunk.slope == 0.0
    assert all(abs(p.normal[2]) < 1e-12 for p in trunk.planes)
    assert trunk.contains(np.array([0.04, 0.04, 1.0])) and not trunk.contains(np.array([0.05, 0.0, 1.0]))


@pytest.mark.parametrize("anchor", [0.0, 0.009])
def test_cone_trunk_contains_start_and_matches_eqs_4_13_to_4_16(anchor):
    centre, r = np.array([-0.2, 0.35, 0.0]), 0.0434
    start = np.array([0.25, 0.0, 0.3])
    trunk = ConeTrunk.around(TABLE, centre, r, start, margin=0.0, anchor=anchor)
    R = np.linalg.norm(start[:2] - centre[:2])
    h_c = 0.3 - 0.06 - anchor
    h = h_c * r / (R - r)  # eq. 4.14
    assert trunk.tan_phi == pytest.approx(R / (h_c + h))  # eq. 4.15
    assert trunk.apex_distance == pytest.approx(h)
    assert trunk.radius_at(0.3 - 0.06) == pytest.approx(R)  # start on the cone surface (no margin)
    assert trunk.radius_at(anchor) == pytest.approx(r)
    assert trunk.in_target(np.array([-0.2 + r * 0.99, 0.35, 0.07]))


def test_cone_trunk_is_a_cylinder_when_the_start_is_above_the_disk():
    trunk = ConeTrunk.around(TABLE, [0.0, 0.0, 0.0], 0.0434, [0.01, 0.0, 0.4])
    assert trunk.tan_phi == 0.0 and np.isinf(trunk.apex_distance)
    assert trunk.radius_at(5.0) == pytest.approx(0.0434)


@pytest.mark.parametrize("make", [
    lambda: PyramidTrunk.around(TABLE, [0.2, 0.3, 0], 0.087, [0.45, 0.1, 0.3], anchor=0.009),
    lambda: PyramidTrunk.around(TABLE, [0.2, 0.3, 0], 0.087, [0.2, 0.3, 0.3]),
    lambda: ConeTrunk.around(TABLE, [-0.2, 0.35, 0], 0.0434, [0.25, 0.0, 0.3], anchor=0.009),
    lambda: ConeTrunk.around(TABLE, [-0.2, 0.35, 0], 0.0434, [-0.2, 0.35, 0.3]),
])
def test_region_meshes_are_closed_and_lie_on_the_region_boundary(make):
    trunk = make()
    vertices, faces = trunk.mesh(height=0.25)
    mesh = trimesh.Trimesh(vertices, faces, process=True)
    assert mesh.is_watertight and mesh.volume > 0
    outer = vertices[: len(vertices) - 2]
    assert np.all(np.abs([trunk.side_distance(v) for v in outer]) < 2e-3)


def test_bad_sizes_are_refused():
    with pytest.raises(ValueError, match="side must be positive"):
        PyramidTrunk.around(TABLE, [0, 0, 0], 0.0, [0, 0, 1])
    with pytest.raises(ValueError, match="radius must be positive"):
        ConeTrunk.around(TABLE, [0, 0, 0], -1.0, [0, 0, 1])


def test_a_lift_cone_widens_as_it_rises_and_its_mesh_ends_at_the_start():
    """A ConeTrunk with tan(phi) < 0 under a plane the end-effector rises to: radius r at the start,
    r + slope * rise above it; the drawn mesh spans from the plane down to the start only."""
    plane = Plane(np.array([0.0, 0.0, -1.0]), -0.2)  # z = 0.2, normal towards the start below
    start = np.array([0.3, 0.1, 0.06])
    lift = ConeTrunk(plane, plane.project(start), 0.005, -1.0, plane.distance(start))
    assert lift.radius_at(plane.distance(start)) == pytest.approx(0.005)
    assert lift.contains(start + [0.004, 0.0, 0.0]) and not lift.contains(start + [0.006, 0.0, 0.0])
    assert lift.contains(start + [0.0, 0.054, 0.05]) and not lift.contains(start + [0.0, 0.056, 0.05])
    vertices, _ = lift.mesh()
    assert vertices[:, 2].max() == pytest.approx(0.2) and vertices[:, 2].min() == pytest.approx(0.06)
