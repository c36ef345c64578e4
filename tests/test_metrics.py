import math

import numpy as np
import pytest
import trimesh

from inc3d.graph import Box
from inc3d.metrics import (MetricShapeError, angle_error_deg, chamfer_distance, f_score, layout_errors,
                           missing_object_metrics, object_shape_metrics, position_error_cm,
                           sample_placed_mesh, sample_surface, size_error_cm)


def _naive_nn(a, b):
    return np.array([min(math.dist(x, y) for y in b) for x in a])


def _naive_cd(a, b):
    return _naive_nn(a, b).mean() + _naive_nn(b, a).mean()


def _naive_f(a, b, t):
    p = np.mean([d < t for d in _naive_nn(a, b)])
    r = np.mean([d < t for d in _naive_nn(b, a)])
    return 0.0 if p + r == 0 else 2 * p * r / (p + r)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_chamfer_and_fscore_match_naive_loops(seed):
    rng = np.random.default_rng(seed)
    p = rng.random((40, 3)) * 0.5
    q = rng.random((55, 3)) * 0.5 + 0.05
    assert chamfer_distance(p, q) == pytest.approx(_naive_cd(p, q), rel=1e-12)
    assert chamfer_distance(p, q, directions="mean") == pytest.approx(_naive_cd(p, q) / 2, rel=1e-12)
    for t in (0.02, 0.05, 0.1):
        assert f_score(p, q, t).fscore == pytest.approx(_naive_f(p, q, t), abs=1e-12)
        cd, f = object_shape_metrics(p, q, [0, 0, 0], t)
        assert (cd, f) == (pytest.approx(_naive_cd(p, q), rel=1e-12), pytest.approx(_naive_f(p, q, t), abs=1e-12))


def test_identical_clouds_and_far_clouds():
    p = np.random.default_rng(3).random((30, 3))
    assert chamfer_distance(p, p) == 0.0
    f = f_score(p, p)
    assert (f.precision, f.recall, f.fscore) == (1.0, 1.0, 1.0)
    assert f_score(p, p + 10.0).fscore == 0.0


def test_chamfer_is_symmetric_and_unsquared():
    a = np.zeros((1, 3))
    b = np.array([[3.0, 4.0, 0.0]])
    assert chamfer_distance(a, b) == pytest.approx(10.0)  # 5 m each way, summed
    assert chamfer_distance(b, a) == chamfer_distance(a, b)


def test_angle_wrap_against_loop():
    rng = np.random.default_rng(4)
    a, b = rng.uniform(-10, 10, 200), rng.uniform(-10, 10, 200)
    ref = []
    for x, y in zip(a, b):
        d = (x - y) % (2 * math.pi)
        ref.append(math.degrees(min(d, 2 * math.pi - d)))
    np.testing.assert_allclose(angle_error_deg(a, b), ref, atol=1e-9)
    assert angle_error_deg(math.radians(179), math.radians(-179))[0] == pytest.approx(2.0)
    assert angle_error_deg(2 * math.pi, 0.0)[0] == pytest.approx(0.0, abs=1e-9)


def test_layout_errors_in_cm():
    pred = [Box([1.0, 0, 0.5], [1, 1, 1], 0.1), Box([0, 0, 0], [2, 1, 1], 0.0)]
    gt = [Box([1.0, 0.03, 0.54], [1, 1, 1], 0.1 + 2 * math.pi), Box([0, 0, 0], [2, 1.1, 1], math.pi / 2)]
    e = layout_errors(pred, gt)
    np.testing.assert_allclose(e.pos_cm, [5.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(e.size_cm, [0.0, 10.0], atol=1e-9)
    np.testing.assert_allclose(e.ang_deg, [0.0, 90.0], atol=1e-9)
    np.testing.assert_allclose(position_error_cm([0, 0, 0], [0, 0, 0.01]), [1.0])
    np.testing.assert_allclose(size_error_cm([[1, 1, 1]], [[1, 1, 1.02]]), [2.0])


def test_shape_errors_name_expected_shape():
    with pytest.raises(MetricShapeError, match=r"src must have shape \(N, 3\) with N >= 1, got \(4, 2\)"):
        chamfer_distance(np.zeros((4, 2)), np.zeros((3, 3)))
    with pytest.raises(MetricShapeError, match=r"dst must have shape \(N, 3\) with N >= 1, got \(0, 3\)"):
        f_score(np.zeros((4, 3)), np.zeros((0, 3)))
    with pytest.raises(MetricShapeError, match=r"gt_boxes must have shape \(2, 7\)"):
        layout_errors(np.zeros((2, 7)), np.zeros((3, 7)))
    with pytest.raises(ValueError, match="threshold t must be > 0 metres, got 0"):
        f_score(np.zeros((1, 3)), np.zeros((1, 3)), t=0)
    with pytest.raises(ValueError, match="directions must be one of"):
        chamfer_distance(np.zeros((1, 3)), np.zeros((1, 3)), directions="max")


def test_missing_object_is_one_point_at_centre():
    gt = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    cd, f = missing_object_metrics(gt, [0, 0, 0])
    assert (cd, f) == (pytest.approx(2.0), 0.0)  # 1 m from the centre to its NN + 1 m mean back
    assert object_shape_metrics(None, gt, [0, 0, 0]) == (pytest.approx(2.0), 0.0)
    assert object_shape_metrics(gt, gt, [0, 0, 0]) == (0.0, 1.0)


def test_surface_sampling_is_seeded_uniform_and_on_surface():
    box = trimesh.creation.box(extents=(1, 1, 1))
    a = sample_surface(box.vertices, box.faces, 2000, seed=5)
    b = sample_surface(box.vertices, box.faces, 2000, seed=5)
    np.testing.assert_array_equal(a, b)
    assert np.all(np.isclose(np.abs(a).max(axis=1), 0.5))  # every point lies on a face
    # placed on a 4 x 1 x 1 box: the 4 long faces carry 16/18 of the area, sampled in proportion
    pts = sample_placed_mesh(box, Box([0, 0, 0], [4, 1, 1], 0).transform(), 6000, seed=1)
    on_ends = np.isclose(np.abs(pts[:, 0]), 2.0).mean()
    assert on_ends == pytest.approx(2 / 18, abs=0.02)
    with pytest.raises(MetricShapeError, match=r"transform must have shape \(4, 4\)"):
        sample_placed_mesh(box, np.eye(3))
