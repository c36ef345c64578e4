"""A box from the points of one object, in the estimated world frame.

- Yaw from the footprint: the minimum-area rectangle of the points' floor projection (rotating
  calipers over the convex hull's edges), which fixes the box axes up to a quarter turn.
- Which axis is the front (the quarter turn): the object's own x is its depth, y its width. When
  the class has a clear aspect (median asset extents of the class in the database:
  depth / width off 1 by more than ``aspect_min`` = 1.3x) and the points' rectangle has one too
  (1.15x), the axes are assigned so that the two aspects agree (a sofa is wider than deep, a bed
  deeper than wide). The sign (a half turn) and, for classes without a clear aspect, the axis too:
  the front is the side facing the mean position the object was seen from (furniture faces
  the room, where the robot walks). This is a heuristic with honest failures: a chair seen from
  behind gets a yaw 180 deg off.
- Extents and centre: the rectangle's extents and centre in that frame, the points' min and max
  height. A partial view gives a partial box: only what was seen is measured.
- Floor snap: a bottom within ``floor_snap_m`` of the floor (z = 0, which the robot knows from
  plane fitting) is moved to it, since the lowest few centimetres are usually occluded.
"""

from __future__ import annotations

import math

import numpy as np

from inc3d.graph import Box, wrap_angle

ASPECT_MIN_PRIOR = 1.3
ASPECT_MIN_POINTS = 1.15


def _hull(xy: np.ndarray) -> np.ndarray:
    """(M, 2) convex hull vertices (scipy's Qhull); for collinear or fewer than 3 distinct points,
    the two extreme points along their main direction (or the single point)."""
    pts = np.unique(np.round(xy, 6), axis=0)
    if len(pts) >= 3:
        from scipy.spatial import ConvexHull, QhullError

        try:
            return pts[ConvexHull(pts).vertices]
        except QhullError:
            pass
    if len(pts) < 2:
        return pts
    d = pts - pts.mean(axis=0)
    axis = np.linalg.svd(d, full_matrices=False)[2][0]
    t = d @ axis
    return pts[[int(np.argmin(t)), int(np.argmax(t))]]


def min_area_rectangle(xy: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Minimum-area enclosing rectangle of (N, 2) points.

    Returns:
        (angle in [0, pi/2) of the rectangle's first axis, centre (2,), extents (2,) along the
        first and second axis).
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    hull = _hull(xy)
    if len(hull) < 3:
        angles = np.array([0.0]) if len(hull) < 2 else \
            np.array([math.atan2(hull[1, 1] - hull[0, 1], hull[1, 0] - hull[0, 0])])
    else:
        e = np.roll(hull, -1, axis=0) - hull
        angles = np.arctan2(e[:, 1], e[:, 0])
    angles = np.mod(angles, math.pi / 2)
    c, s = np.cos(angles), np.sin(angles)
    src = hull if len(hull) else xy
    px = src[:, 0][None] * c[:, None] + src[:, 1][None] * s[:, None]
    py = -src[:, 0][None] * s[:, None] + src[:, 1][None] * c[:, None]
    area = (px.max(1) - px.min(1)) * (py.max(1) - py.min(1))
    k = int(np.argmin(area + 1e-12 * angles))  # ties to the smallest angle
    a = float(angles[k])
    lo = np.array([px[k].min(), py[k].min()])
    hi = np.array([px[k].max(), py[k].max()])
    mid = (lo + hi) / 2
    centre = np.array([mid[0] * c[k] - mid[1] * s[k], mid[0] * s[k] + mid[1] * c[k]])
    return a, centre, hi - lo


def choose_yaw(angle: float, extents: np.ndarray, centre_xy: np.ndarray, viewer_xy: np.ndarray | None,
               prior_depth_over_width: float | None) -> tuple[float, np.ndarray]:
    """The yaw among ``angle + k pi/2`` and the (depth, width) that go with it (see the module docstring)."""
    cands = []
    for k in range(4):
        yaw = float(wrap_angle(angle + k * math.pi / 2))
        size = extents if k % 2 == 0 else extents[::-1]
        cands.append((k, yaw, np.asarray(size, dtype=np.float64)))
    keep = cands
    if prior_depth_over_width is not None and abs(math.log(prior_depth_over_width)) > math.log(ASPECT_MIN_PRIOR):
        ratio = extents[0] / max(extents[1], 1e-9)
        if abs(math.log(max(ratio, 1e-9))) > math.log(ASPECT_MIN_POINTS):
            want_deeper = prior_depth_over_width > 1
            keep = [c for c in cands if (c[2][0] > c[2][1]) == want_deeper]
    if viewer_xy is None:
        k, yaw, size = keep[0]
        return yaw, size
    d = np.asarray(viewer_xy, dtype=np.float64) - centre_xy
    scores = [math.cos(yaw) * d[0] + math.sin(yaw) * d[1] for _, yaw, _ in keep]
    k, yaw, size = keep[int(np.argmax(scores))]
    return yaw, size


def estimate_box(points: np.ndarray, viewer_xy: np.ndarray | None = None,
                 prior_depth_over_width: float | None = None, floor_snap_m: float = 0.1,
                 min_size_m: float = 0.02) -> Box:
    """A box from (N, 3) points (see the module docstring).

    Args:
        points: (N, 3) float, N >= 1, metres, estimated world frame.
        viewer_xy: (2,) mean position the points were seen from, or None.
        prior_depth_over_width: the class's typical depth / width, or None.
        floor_snap_m: bottoms within this of z = 0 are moved to it (0 = off).
        min_size_m: every extent is at least this (a single point still makes a box).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(p):
        raise ValueError("estimate_box needs at least one point, got none")
    angle, centre_xy, ext = min_area_rectangle(p[:, :2])
    yaw, size_xy = choose_yaw(angle, ext, centre_xy, viewer_xy, prior_depth_over_width)
    z0, z1 = float(p[:, 2].min()), float(p[:, 2].max())
    if floor_snap_m > 0 and 0 < z0 <= floor_snap_m:
        z0 = 0.0
    size = np.maximum(np.array([size_xy[0], size_xy[1], z1 - z0]), min_size_m)
    return Box([centre_xy[0], centre_xy[1], (z0 + z1) / 2], size, yaw)
