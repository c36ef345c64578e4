"""The point-based shape feature the robot computes from what it saw."""

import numpy as np
import pytest
import trimesh

from inc3d.shape_features import compute_point_shape_feature, compute_shape_feature


def _dense_points(mesh, n, seed=0):
    pts, face = trimesh.sample.sample_surface(mesh, n, seed=seed)
    return pts, mesh.face_normals[face], np.full(len(pts), mesh.area / len(pts))


def test_dense_points_approach_the_mesh_feature():
    mesh = trimesh.creation.box(extents=(0.6, 1.0, 0.8))
    mesh.apply_translation([2.0, -1.0, 0.4])
    ref = compute_shape_feature(mesh)
    pts, nrm, area = _dense_points(mesh, 20000)
    got = compute_point_shape_feature(pts, nrm, area)
    assert got.shape == ref.shape and got.dtype == np.float32
    assert np.allclose(got[64:], ref[64:], atol=0.01)  # moments, normal fractions, log area
    assert np.linalg.norm(got[:64] - ref[:64]) < 0.05


def test_a_partial_view_gives_another_feature():
    mesh = trimesh.creation.box(extents=(0.6, 1.0, 0.8))
    pts, nrm, area = _dense_points(mesh, 20000)
    front = nrm[:, 0] > 0.5  # only the front face
    part = compute_point_shape_feature(pts[front], nrm[front], area[front])
    assert part[70] == pytest.approx(1.0)  # all its area faces x
    assert np.linalg.norm(part - compute_shape_feature(mesh)) > 0.5


def test_bad_points_are_refused():
    with pytest.raises(ValueError, match=r"points must have shape \(N, 3\) with N >= 4"):
        compute_point_shape_feature(np.zeros((3, 3)), np.zeros((3, 3)), np.ones(3))
    with pytest.raises(ValueError, match="normals must have the points' shape"):
        compute_point_shape_feature(np.random.rand(5, 3), np.zeros((4, 3)), np.ones(5))
    with pytest.raises(ValueError, match="no surface area"):
        compute_point_shape_feature(np.random.rand(5, 3), np.tile([0, 0, 1.0], (5, 1)), np.zeros(5))
