"""Exact tests of the layout and shape metrics: hand-computed errors of predictions that differ
from the truth in every component, distances exactly at the F-score threshold, exact counts."""

import math

import numpy as np
import pytest

from inc3d.graph import Box
from inc3d.metrics import (DEFAULT_FSCORE_THRESHOLD, angle_error_deg, chamfer_distance, f_score, layout_errors,
                           missing_object_metrics, nearest_distances, object_shape_metrics, sample_surface,
                           size_error_cm)


def test_layout_errors_hand_computed_on_every_component():
    # each component differs from the truth by a different amount, so a wrong slice or norm shows
    pred = np.array([[1.03, 2.00, 0.46, 0.80, 1.12, 0.55, math.radians(179.0)],
                     [-0.50, 0.30, 1.00, 2.00, 0.60, 0.90, 0.10]])
    gt = np.array([[1.00, 2.00, 0.50, 0.80, 1.00, 0.60, math.radians(-179.0)],
                   [-0.50, 0.42, 1.05, 1.70, 0.20, 0.90, 0.30]])
    e = layout_errors(pred, gt)
    np.testing.assert_allclose(e.pos_cm, [5.0, 13.0], atol=1e-9)  # (3, 0, -4) cm; (0, -12, -5) cm
    np.testing.assert_allclose(e.size_cm, [13.0, 50.0], atol=1e-9)  # (0, 12, -5) cm; (30, 40, 0) cm: L2, not L1
    np.testing.assert_allclose(e.ang_deg, [2.0, math.degrees(0.2)], atol=1e-9)  # wraps; |negative| difference
    boxes = [Box(p[:3], p[3:6], p[6]) for p in pred]
    gt_boxes = [Box(g[:3], g[3:6], g[6]) for g in gt]
    e2 = layout_errors(boxes, gt_boxes)
    np.testing.assert_allclose(e2.size_cm, e.size_cm, atol=1e-9)


def test_size_error_is_euclidean_in_centimetres():
    assert size_error_cm([0.3, 0.4, 1.2], [0.0, 0.0, 1.2])[0] == pytest.approx(50.0, abs=1e-9)
    assert size_error_cm([1.0, 1.0, 1.0], [1.01, 0.99, 1.0])[0] == pytest.approx(math.sqrt(2.0), abs=1e-9)


def test_angle_error_is_symmetric_and_at_most_180():
    a = np.radians([10.0, -170.0, 90.0, 0.0, 359.0])
    b = np.radians([-10.0, 170.0, -90.0, 180.0, 1.0])
    np.testing.assert_allclose(angle_error_deg(a, b), [20.0, 20.0, 180.0, 180.0, 2.0], atol=1e-9)
    np.testing.assert_allclose(angle_error_deg(b, a), [20.0, 20.0, 180.0, 180.0, 2.0], atol=1e-9)


def test_chamfer_hand_computed_asymmetric_clouds():
    p = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    q = np.array([[0.0, 4.0, 0.0]])
    # P -> Q: 4 and 5 (mean 4.5); Q -> P: 4 (mean 4)
    assert chamfer_distance(p, q) == pytest.approx(8.5)
    assert chamfer_distance(q, p) == pytest.approx(8.5)
    assert chamfer_distance(p, q, directions="mean") == pytest.approx(4.25)
    cd, _ = object_shape_metrics(p, q, [0.0, 0.0, 0.0], t=1.0)
    assert cd == pytest.approx(8.5)
    cd_mean, _ = object_shape_metrics(p, q, [0.0, 0.0, 0.0], t=1.0, directions="mean")
    assert cd_mean == pytest.approx(4.25)


def test_fscore_boundary_is_strict_at_the_default_threshold():
    """Documented choice (inc3d/metrics.py): a point counts when its distance is *strictly* below
    t; a distance exactly equal to t = 0.1 m does not count."""
    t = DEFAULT_FSCORE_THRESHOLD
    p = np.zeros((1, 3))
    q_at = np.array([[0.1, 0.0, 0.0]])
    assert nearest_distances(p, q_at)[0] == t  # exactly at the threshold in floating point
    f = f_score(p, q_at)
    assert (f.precision, f.recall, f.fscore) == (0.0, 0.0, 0.0)
    assert object_shape_metrics(p, q_at, [0.0, 0.0, 0.0])[1] == 0.0
    q_in = np.array([[0.0999, 0.0, 0.0]])
    assert f_score(p, q_in).fscore == 1.0
    assert object_shape_metrics(p, q_in, [0.0, 0.0, 0.0])[1] == 1.0


def test_fscore_exact_counts_with_ties_at_the_threshold():
    t = 0.25  # exactly representable, so the distances below are exact too
    p = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]])
    q = np.array([[0.0, 0.125, 0], [1.0, 0.25, 0], [2.0, 0, 0.5], [3.0, 0.0625, 0], [9.0, 9, 9]])
    # P -> Q: 0.125, 0.25 (tie with t: not counted), 0.5, 0.0625 -> precision 2/4
    # Q -> P: 0.125, 0.25 (not counted), 0.5, 0.0625, far -> recall 2/5
    np.testing.assert_array_equal(nearest_distances(p, q), [0.125, 0.25, 0.5, 0.0625])
    f = f_score(p, q, t)
    assert (f.precision, f.recall) == (0.5, 0.4)
    assert f.fscore == pytest.approx(2 * 0.5 * 0.4 / 0.9, abs=1e-15)
    _, f2 = object_shape_metrics(p, q, [0.0, 0.0, 0.0], t)
    assert f2 == pytest.approx(2 * 0.5 * 0.4 / 0.9, abs=1e-15)
    # precision and recall differ, so a swap of the two directions would show in them
    f_rev = f_score(q, p, t)
    assert (f_rev.precision, f_rev.recall) == (0.4, 0.5)


def test_missing_object_hand_computed():
    gt = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, -3.0]])
    # centre -> GT: 1; GT -> centre: (1 + 2 + 3) / 3 = 2
    cd, f = missing_object_metrics(gt, [0.0, 0.0, 0.0])
    assert (cd, f) == (pytest.approx(3.0), 0.0)
    assert object_shape_metrics(None, gt, [0.0, 0.0, 0.0]) == (pytest.approx(3.0), 0.0)
    assert missing_object_metrics(gt, [0.0, 0.0, 0.0], "mean")[0] == pytest.approx(1.5)


def test_surface_samples_lie_on_the_triangles_and_follow_area():
    # two disjoint triangles, areas 0.5 and 4.5 (1:9), in different planes
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [5, 0, 2], [5, 3, 2], [5, 0, 5]], dtype=float)
    f = np.array([[0, 1, 2], [3, 4, 5]])
    pts = sample_surface(v, f, n=20000, seed=11)
    small = pts[:, 2] == 0.0
    big = pts[:, 0] == 5.0
    assert np.all(small ^ big)
    # inside the small triangle: x, y >= 0 and x + y <= 1; inside the big one: y, z-2 >= 0, y + z - 2 <= 3
    s, b = pts[small], pts[big]
    assert np.all(s[:, :2] >= 0) and np.all(s[:, 0] + s[:, 1] <= 1 + 1e-12)
    assert np.all(b[:, 1] >= 0) and np.all(b[:, 2] >= 2) and np.all(b[:, 1] + b[:, 2] - 2 <= 3 + 1e-12)
    assert small.mean() == pytest.approx(0.1, abs=0.01)  # std of the fraction is 0.002
    np.testing.assert_array_equal(sample_surface(v, f, n=50, seed=11), sample_surface(v, f, n=50, seed=11))


def test_placed_mesh_samples_lie_on_the_rotated_scaled_box():
    import trimesh

    from inc3d.metrics import sample_placed_mesh

    box = Box([1.5, -0.5, 0.3], [2.0, 0.5, 0.25], math.radians(35))
    pts = sample_placed_mesh(trimesh.creation.box(extents=(1.0, 1.0, 1.0)), box.transform(), n=4000, seed=2)
    local = (pts - box.centre) @ box.rotation() / box.size  # back in the unit-box frame
    np.testing.assert_allclose(np.abs(local).max(axis=1), 0.5, atol=1e-9)  # every point on a face
    # faces by area in metres: the two 2.0 x 0.5 faces hold 1.0 / (2 * (1.0 + 0.5 + 0.125)) of the samples
    on_z = np.isclose(np.abs(local[:, 2]), 0.5, atol=1e-9)
    assert on_z.mean() == pytest.approx(1.0 / 1.625, abs=0.025)
