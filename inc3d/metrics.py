"""Layout and shape metrics of the Incremental3D paper (Sec. IV, Eq. 10-12).

Functional, in the style of pytorch3d's ``loss/chamfer.py``: every function validates the shapes
of its inputs first and names the expected shape in its error.

Layout errors (per object, paired by object id by the caller):

- ``E_pos``: L2 distance between predicted and ground-truth box centres, in **centimetres**.
- ``E_size``: L2 distance between predicted and ground-truth full extents, in **centimetres**.
- ``E_ang``: absolute wrapped yaw difference ``|wrap(a_pred - a_gt)|`` in **degrees**, in [0, 180].

Shape metrics (per object, on points sampled from placed meshes, metres):

- Chamfer distance, the paper's Eq. 10: the mean *unsquared* nearest-neighbour distance from P to
  Q plus the mean unsquared nearest-neighbour distance from Q to P. **Choice:** the two directions
  are *summed* (``directions="sum"``, the form of Eq. 10 as printed: two averaged sums added);
  ``directions="mean"`` averages them instead (half the value). Reports state the choice.
- F-score at threshold ``t`` (Eq. 11-12, default t = 0.1 m): precision = fraction of predicted
  points whose nearest ground-truth point is closer than ``t``; recall = fraction of ground-truth
  points whose nearest predicted point is closer than ``t``; F = 2PR / (P + R), 0 when P + R = 0.
  "Closer than" is strict (``d < t``).
- A **missing object** (never generated: lost on the link or removed by noise) counts as a single
  predicted point at its ground-truth centre for the Chamfer distance, and F-score 0
  (:func:`missing_object_metrics`).

Surface points come from :func:`sample_surface`: area-weighted uniform sampling of triangles with
``numpy.random.default_rng(seed)``; sampling the *placed* mesh (after scaling) keeps the density
uniform in metres even under anisotropic box scaling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

#: Default F-score threshold in metres (the paper's t = 0.1 m).
DEFAULT_FSCORE_THRESHOLD = 0.1
#: Default number of surface points sampled per object mesh.
DEFAULT_NUM_POINTS = 1000
CHAMFER_DIRECTIONS = ("sum", "mean")


class MetricShapeError(ValueError):
    """An input array of the wrong shape; the message names the expected shape."""

    def __init__(self, name: str, expected: str, got: tuple):
        self.name, self.expected, self.got = name, expected, tuple(got)
        super().__init__(f"{name} must have shape {expected}, got {tuple(got)}")


def _points(name: str, a) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] == 0:
        raise MetricShapeError(name, "(N, 3) with N >= 1", a.shape)
    return a


def _vectors(name: str, a, n: int | None = None) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 1 and a.shape[0] == 3:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n):
        raise MetricShapeError(name, f"({'N' if n is None else n}, 3) or (3,)", a.shape)
    return a


# -- layout ---------------------------------------------------------------------------------------
def position_error_cm(pred_centre, gt_centre) -> np.ndarray:
    """E_pos per object.

    Args:
        pred_centre: (N, 3) or (3,) float, metres.
        gt_centre: same shape, metres.

    Returns:
        (N,) float, L2 distance in centimetres.
    """
    p = _vectors("pred_centre", pred_centre)
    g = _vectors("gt_centre", gt_centre, p.shape[0])
    return np.linalg.norm(p - g, axis=1) * 100.0


def size_error_cm(pred_size, gt_size) -> np.ndarray:
    """E_size per object: (N,) L2 distance in centimetres between (N, 3) full extents in metres."""
    p = _vectors("pred_size", pred_size)
    g = _vectors("gt_size", gt_size, p.shape[0])
    return np.linalg.norm(p - g, axis=1) * 100.0


def angle_error_deg(pred_yaw, gt_yaw) -> np.ndarray:
    """E_ang per object: ``|wrap(pred - gt)|`` in degrees, in [0, 180].

    Args:
        pred_yaw: (N,) or scalar, radians.
        gt_yaw: same shape, radians.

    Returns:
        (N,) float degrees.
    """
    p = np.atleast_1d(np.asarray(pred_yaw, dtype=np.float64))
    g = np.atleast_1d(np.asarray(gt_yaw, dtype=np.float64))
    if p.ndim != 1 or g.shape != p.shape:
        raise MetricShapeError("gt_yaw", f"({p.shape[0] if p.ndim == 1 else 'N'},) like pred_yaw", g.shape)
    d = np.mod(p - g + math.pi, 2 * math.pi) - math.pi
    return np.degrees(np.abs(d))


@dataclass(frozen=True)
class LayoutErrors:
    """Per-object layout errors, all (N,) float: ``pos_cm``, ``size_cm``, ``ang_deg``."""

    pos_cm: np.ndarray
    size_cm: np.ndarray
    ang_deg: np.ndarray


def layout_errors(pred_boxes, gt_boxes) -> LayoutErrors:
    """E_pos, E_size, E_ang of paired boxes.

    Args:
        pred_boxes: (N, 7) float ``cx, cy, cz, sx, sy, sz, yaw`` (see ``Box.as_array``), or a
            sequence of :class:`inc3d.graph.Box`.
        gt_boxes: the same, paired row by row.
    """
    p, g = _boxes("pred_boxes", pred_boxes), _boxes("gt_boxes", gt_boxes)
    if p.shape != g.shape:
        raise MetricShapeError("gt_boxes", f"({p.shape[0]}, 7) like pred_boxes", g.shape)
    if p.shape[0] == 0:
        e = np.zeros(0)
        return LayoutErrors(e, e, e)
    return LayoutErrors(position_error_cm(p[:, :3], g[:, :3]), size_error_cm(p[:, 3:6], g[:, 3:6]),
                        angle_error_deg(p[:, 6], g[:, 6]))


def _boxes(name: str, boxes) -> np.ndarray:
    if isinstance(boxes, (list, tuple)) and boxes and hasattr(boxes[0], "as_array"):
        boxes = np.stack([b.as_array() for b in boxes])
    a = np.asarray(boxes, dtype=np.float64)
    if a.size == 0:
        return np.zeros((0, 7))
    if a.ndim != 2 or a.shape[1] != 7:
        raise MetricShapeError(name, "(N, 7)", a.shape)
    return a


# -- shape ----------------------------------------------------------------------------------------
def nearest_distances(src, dst) -> np.ndarray:
    """(N,) unsquared Euclidean distance from each point of ``src`` (N, 3) to its nearest in ``dst`` (M, 3)."""
    s, d = _points("src", src), _points("dst", dst)
    # an unbalanced tree with 64-point leaves builds and queries fastest on 1000-point surface clouds
    # (measured: 15 % less than 16-point leaves); the nearest distance does not depend on the tree's shape
    dist, _ = cKDTree(d, leafsize=64, balanced_tree=False, compact_nodes=False).query(s, k=1)
    return np.asarray(dist, dtype=np.float64)


def chamfer_distance(p, q, directions: str = "sum") -> float:
    """Chamfer distance of the paper's Eq. 10 (unsquared distances, metres).

    ``CD(P, Q) = mean_{p in P} min_q ||p - q|| + mean_{q in Q} min_p ||q - p||``

    Args:
        p: (N, 3) float points, metres.
        q: (M, 3) float points, metres.
        directions: ``"sum"`` (default, Eq. 10) adds the two directed means; ``"mean"`` averages them.
    """
    if directions not in CHAMFER_DIRECTIONS:
        raise ValueError(f"directions must be one of {CHAMFER_DIRECTIONS}, got {directions!r}")
    a = nearest_distances(p, q).mean()
    b = nearest_distances(q, p).mean()
    return float(a + b) if directions == "sum" else float((a + b) / 2)


@dataclass(frozen=True)
class FScore:
    """Precision, recall and F-score at a threshold (all in [0, 1])."""

    precision: float
    recall: float
    fscore: float


def f_score(p, q, t: float = DEFAULT_FSCORE_THRESHOLD) -> FScore:
    """F-score at threshold ``t`` between predicted points ``p`` (N, 3) and ground truth ``q`` (M, 3).

    Args:
        p: (N, 3) float predicted surface points, metres.
        q: (M, 3) float ground-truth surface points, metres.
        t: distance threshold in metres (> 0); a point counts when its NN distance is < t.
    """
    if not t > 0:
        raise ValueError(f"threshold t must be > 0 metres, got {t}")
    precision = float(np.mean(nearest_distances(p, q) < t))
    recall = float(np.mean(nearest_distances(q, p) < t))
    f = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return FScore(precision, recall, float(f))


def missing_object_metrics(gt_points, gt_centre, directions: str = "sum") -> tuple[float, float]:
    """(CD, F-score) of a missing object: one predicted point at the GT centre; F-score 0.

    Args:
        gt_points: (M, 3) float ground-truth surface points, metres.
        gt_centre: (3,) float ground-truth box centre, metres.
    """
    c = _vectors("gt_centre", gt_centre, 1)
    return chamfer_distance(c, gt_points, directions), 0.0


def sample_surface(vertices, faces, n: int = DEFAULT_NUM_POINTS, seed: int = 0) -> np.ndarray:
    """Area-weighted uniform samples on a triangle mesh.

    Args:
        vertices: (V, 3) float vertex positions (metres).
        faces: (F, 3) int vertex indices.
        n: number of points (>= 1).
        seed: seed for ``numpy.random.default_rng``.

    Returns:
        (n, 3) float points. A mesh of zero area yields its vertices' mean repeated.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
        raise MetricShapeError("vertices", "(V, 3) with V >= 1", v.shape)
    if f.ndim != 2 or f.shape[1] != 3 or f.shape[0] == 0:
        raise MetricShapeError("faces", "(F, 3) with F >= 1", f.shape)
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    tri = v[f]  # (F, 3, 3)
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    # |e1 x e2| written out: the same arithmetic as np.cross + np.linalg.norm, without their overhead
    cx = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    cy = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    cz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    area = 0.5 * np.sqrt(cx * cx + cy * cy + cz * cz)
    total = area.sum()
    if not total > 0:
        return np.repeat(v.mean(axis=0, keepdims=True), n, axis=0)
    rng = np.random.default_rng(seed)
    # faces drawn with probability area / total: what rng.choice(F, n, p=area / total) does (inverse
    # CDF of one uniform per point, the same draws), without its validation of p
    cdf = (area / total).cumsum()
    cdf /= cdf[-1]
    idx = cdf.searchsorted(rng.random(n), side="right")
    r1, r2 = rng.random(n), rng.random(n)
    flip = r1 + r2 > 1
    r1[flip], r2[flip] = 1 - r1[flip], 1 - r2[flip]
    t = tri[idx]
    return t[:, 0] + r1[:, None] * (t[:, 1] - t[:, 0]) + r2[:, None] * (t[:, 2] - t[:, 0])


def sample_placed_mesh(mesh, transform, n: int = DEFAULT_NUM_POINTS, seed: int = 0) -> np.ndarray:
    """Sample ``n`` points on ``mesh`` (a trimesh in its unit-box frame) after a (4, 4) ``transform``.

    The transform is applied to the vertices first, so the sampling is uniform in world metres.
    """
    t = np.asarray(transform, dtype=np.float64)
    if t.shape != (4, 4):
        raise MetricShapeError("transform", "(4, 4)", t.shape)
    v = np.asarray(mesh.vertices, dtype=np.float64) @ t[:3, :3].T + t[:3, 3]
    return sample_surface(v, mesh.faces, n, seed)


def object_shape_metrics(pred_points, gt_points, gt_centre, t: float = DEFAULT_FSCORE_THRESHOLD,
                         directions: str = "sum") -> tuple[float, float]:
    """(CD, F-score) of one object; ``pred_points=None`` means the object is missing.

    Args:
        pred_points: (N, 3) float generated surface points in metres, or None.
        gt_points: (M, 3) float ground-truth surface points in metres.
        gt_centre: (3,) float ground-truth box centre in metres.
    """
    if pred_points is None:
        return missing_object_metrics(gt_points, gt_centre, directions)
    if directions not in CHAMFER_DIRECTIONS:
        raise ValueError(f"directions must be one of {CHAMFER_DIRECTIONS}, got {directions!r}")
    if not t > 0:
        raise ValueError(f"threshold t must be > 0 metres, got {t}")
    d_pq = nearest_distances(pred_points, gt_points)  # one pair of k-d tree queries serves both metrics
    d_qp = nearest_distances(gt_points, pred_points)
    cd = d_pq.mean() + d_qp.mean()
    precision, recall = float(np.mean(d_pq < t)), float(np.mean(d_qp < t))
    f = 0.0 if precision + recall == 0 else 2 * precision * recall / (precision + recall)
    return float(cd if directions == "sum" else cd / 2), float(f)
