import time

import numpy as np
import pytest
import trimesh

from inc3d.assets import normalise_to_unit_box
from inc3d.shape_features import (
    SHAPE_FEATURE_DIM,
    ShapeFeatureConfig,
    compute_shape_feature,
    feature_names,
)

GRID = slice(0, 64)
MEAN, STD, NORMAL, AREA = slice(64, 67), slice(67, 70), slice(70, 73), 73


def _l_shape() -> trimesh.Trimesh:
    """An asymmetric mesh: a slab with a tall block at its back-left corner."""
    return trimesh.util.concatenate([
        trimesh.creation.box(bounds=[[0, 0, 0], [1.0, 2.0, 0.4]]),
        trimesh.creation.box(bounds=[[0, 1.5, 0.4], [0.3, 2.0, 1.2]]),
    ])


def test_dimension_names_and_dtype():
    f = compute_shape_feature(_l_shape())
    assert SHAPE_FEATURE_DIM == 74 == len(feature_names())
    assert f.shape == (SHAPE_FEATURE_DIM,) and f.dtype == np.float32
    assert np.all(np.isfinite(f))
    assert 32 <= SHAPE_FEATURE_DIM <= 96


def test_deterministic_bytes():
    m = _l_shape()
    assert compute_shape_feature(m).tobytes() == compute_shape_feature(m.copy()).tobytes()


def test_unit_cube_exact_values():
    f = compute_shape_feature(trimesh.creation.box(extents=[1, 1, 1]))
    np.testing.assert_allclose(f[MEAN], 0.0, atol=1e-7)
    # E[x^2] over the cube surface: 1/3 of the area at x = +-0.5, 2/3 uniform on [-0.5, 0.5].
    np.testing.assert_allclose(f[STD], np.sqrt(0.25 / 3 + (2 / 3) / 12), rtol=1e-6)
    np.testing.assert_allclose(f[NORMAL], 1 / 3, rtol=1e-6)
    assert abs(f[AREA]) < 1e-6
    occ = f[GRID].astype(np.float64) ** 2
    assert occ.sum() == pytest.approx(1.0, abs=1e-6)
    inner = [ix * 16 + iy * 4 + iz for ix in (1, 2) for iy in (1, 2) for iz in (1, 2)]
    assert np.all(occ[inner] == 0)  # no surface inside the cube
    corners = [ix * 16 + iy * 4 + iz for ix in (0, 3) for iy in (0, 3) for iz in (0, 3)]
    # a corner cell holds 3 quarter-faces' sixteenths: 3 * (1/16) / 6 of the area = 1/32
    np.testing.assert_allclose(occ[corners], 1 / 32, atol=0.006)


def test_invariant_to_translation_and_scale():
    native = _l_shape()
    unit, _ = normalise_to_unit_box(native)
    moved = native.copy()
    moved.apply_transform(np.diag([2.5, 0.7, 1.3, 1.0]))
    moved.apply_translation([3.0, -1.0, 0.4])
    f = compute_shape_feature(unit)
    np.testing.assert_allclose(compute_shape_feature(native), f, atol=1e-5)
    np.testing.assert_allclose(compute_shape_feature(moved), f, atol=1e-5)


def test_orientation_matters():
    m = _l_shape()
    turned = m.copy()
    turned.apply_transform(trimesh.transformations.rotation_matrix(np.pi, [0, 0, 1]))
    assert np.linalg.norm(compute_shape_feature(m) - compute_shape_feature(turned)) > 0.3


def test_exact_moments_match_dense_sampling():
    """Naive reference: moments and normal fractions estimated from many surface samples."""
    unit, _ = normalise_to_unit_box(_l_shape())
    pts, face = trimesh.sample.sample_surface(unit, 200_000, seed=3)
    f = compute_shape_feature(unit)
    np.testing.assert_allclose(f[MEAN], pts.mean(axis=0), atol=3e-3)
    np.testing.assert_allclose(f[STD], pts.std(axis=0), atol=3e-3)
    dominant = np.argmax(np.abs(unit.face_normals[face]), axis=1)
    np.testing.assert_allclose(f[NORMAL], np.bincount(dominant, minlength=3) / len(face), atol=5e-3)
    assert f[AREA] == pytest.approx(np.log(unit.area / 6.0), abs=1e-5)


def test_separates_similar_shapes():
    box = trimesh.creation.box(extents=[1, 1, 1])
    cyl = trimesh.creation.cylinder(radius=0.5, height=1.0, sections=32)
    table = trimesh.util.concatenate([trimesh.creation.box(bounds=[[0, 0, 0.7], [1, 1, 0.75]])] + [
        trimesh.creation.box(bounds=[[x, y, 0], [x + 0.05, y + 0.05, 0.7]]) for x in (0, 0.95) for y in (0, 0.95)])
    pedestal = trimesh.util.concatenate([trimesh.creation.box(bounds=[[0, 0, 0.7], [1, 1, 0.75]]),
                                         trimesh.creation.box(bounds=[[0.45, 0.45, 0], [0.55, 0.55, 0.7]])])
    feats = [compute_shape_feature(m) for m in (box, cyl, table, pedestal)]
    for i in range(4):
        for j in range(i + 1, 4):
            assert np.linalg.norm(feats[i] - feats[j]) > 0.1, (i, j)


def test_flat_mesh_is_fine():
    quad = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], faces=[[0, 1, 2], [0, 2, 3]])
    f = compute_shape_feature(quad)
    assert np.all(np.isfinite(f)) and f[NORMAL][2] == pytest.approx(1.0)


def test_config_changes_length_and_validates():
    cfg = ShapeFeatureConfig(grid=2, n_samples=1000)
    assert cfg.dim == 18 and compute_shape_feature(_l_shape(), cfg).shape == (18,)
    assert len(feature_names(cfg)) == 18
    with pytest.raises(ValueError, match="grid must be an integer in 1..16, got 0"):
        ShapeFeatureConfig(grid=0)
    with pytest.raises(ValueError, match="n_samples must be an integer >= 64, got 10"):
        ShapeFeatureConfig(n_samples=10)


def test_bad_meshes():
    with pytest.raises(TypeError, match="expects a trimesh.Trimesh, got ndarray"):
        compute_shape_feature(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="no triangles"):
        compute_shape_feature(trimesh.Trimesh())
    degenerate = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 1, 1], [2, 2, 2]], faces=[[0, 1, 2]], process=False)
    with pytest.raises(ValueError, match="zero surface area"):
        compute_shape_feature(degenerate)
    nan = trimesh.Trimesh(vertices=[[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], faces=[[0, 1, 2]], process=False)
    with pytest.raises(ValueError, match="non-finite"):
        compute_shape_feature(nan)


def test_fast_enough():
    m = trimesh.util.concatenate([trimesh.creation.cylinder(0.05, segment=[[i * 0.1, 0, 0], [i * 0.1, 0, 1]], sections=16)
                                  for i in range(40)])  # 2560 faces, more than any library asset
    compute_shape_feature(m)
    times = []
    for _ in range(10):
        t = time.process_time()  # CPU time: robust to other jobs on a shared machine
        compute_shape_feature(m)
        times.append(time.process_time() - t)
    assert np.median(times) < 0.020


def test_documented_y_up_recipe_keeps_the_front():
    """docs/assets.md: a 3D-FUTURE-style model (y-up, front +z) indexed with (x,y,z)->(z,x,y)."""
    y_up_to_z_up = np.array([[0, 0, 1, 0], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)
    assert np.linalg.det(y_up_to_z_up[:3, :3]) == pytest.approx(1.0)
    seat = trimesh.creation.box(bounds=[[-0.25, 0.4, -0.25], [0.25, 0.45, 0.25]])   # y-up: height along y
    back = trimesh.creation.box(bounds=[[-0.25, 0.45, -0.25], [0.25, 0.9, -0.2]])   # behind = -z
    chair = trimesh.util.concatenate([seat, back])
    chair.apply_transform(y_up_to_z_up)
    unit, extents = normalise_to_unit_box(chair)
    np.testing.assert_allclose(extents, [0.5, 0.5, 0.5])  # (depth x, width y, height z)
    f = compute_shape_feature(unit)
    assert f[MEAN][0] < -0.05  # the area sits behind (-x): the back
    top = unit.vertices[unit.vertices[:, 2] > 0.4]
    assert len(top) and np.all(top[:, 0] < -0.3)  # the top of the chair is its back, at the rear
