"""A box from the points of one object, in the estimated world frame.

- Yaw from the footprint: the minimum-area rectangle of the points' floor projection (rotating
  calipers over the convex hull's edges), which fixes the box axes up to a quarter turn.
- Which side is the front (the quarter turn): the object's own x is its depth, y its width.
  1. When the class has a clear aspect (median asset extents of the class in the database:
     depth / width off 1 by more than ``aspect_min`` = 1.3x) and the points' rectangle has one
     too (1.15x), only the turns whose (depth, width) agree with it are kept (a sofa is wider
     than deep).
  2. Of those, the turn whose *height map* best matches the class's: the top height of the
     points in a 4 x 4 grid over the footprint (box-height units, cells without points left
     out) against the mean of the class's asset meshes in their own frame (a chair's back, a
     bed's headboard, a sofa's back are at -x). The class template is what a trained
     orientation estimator would have learnt from the asset library.
  3. When the best turns match within ``TEMPLATE_TIE`` (a symmetric class: tables, lamps), the
     front is the side facing the mean position the object was seen from (furniture faces the
     room, where the robot walks). A symmetric object seen from its back still gets a yaw
     180 deg off: the metric counts it, and so does the report.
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
#: Cells per side of the height maps.
TEMPLATE_GRID = 4
#: Mean absolute height-map difference (box-height units) under which two turns tie.
TEMPLATE_TIE = 0.05


def height_map(points_local: np.ndarray, size: np.ndarray, grid: int = TEMPLATE_GRID) -> np.ndarray:
    """(grid, grid) top height per footprint cell of points in a box's own frame, in units of the
    box height from its bottom (0..1); NaN for cells without points. Cell (i, j): i along x from
    the back (-x), j along y from the right (-y)."""
    u = np.clip(((points_local[:, 0] / max(size[0], 1e-9)) + 0.5) * grid, 0, grid - 1e-9).astype(np.int64)
    v = np.clip(((points_local[:, 1] / max(size[1], 1e-9)) + 0.5) * grid, 0, grid - 1e-9).astype(np.int64)
    h = (points_local[:, 2] / max(size[2], 1e-9)) + 0.5
    out = np.full(grid * grid, -np.inf)
    np.maximum.at(out, u * grid + v, h)
    out[~np.isfinite(out)] = np.nan
    return out.reshape(grid, grid)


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
               prior_depth_over_width: float | None, points: np.ndarray | None = None,
               z_range: tuple[float, float] | None = None, template: np.ndarray | None = None) -> tuple[float, np.ndarray]:
    """The yaw among ``angle + k pi/2`` and the (depth, width) that go with it (see the module docstring).

    Args:
        angle: first axis of the footprint rectangle, radians; extents: (2,) along its two axes.
        centre_xy: (2,) rectangle centre; viewer_xy: (2,) mean viewing position or None.
        prior_depth_over_width: the class's typical depth / width, or None.
        points, z_range, template: (N, 3) points, their (bottom, top) and the class's
            (grid, grid) height map; the template step is skipped when any is None.
    """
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
    if template is not None and points is not None and z_range is not None and len(points) >= 4:
        z0, z1 = z_range
        scores = []
        for _, yaw, size in keep:
            c, s = math.cos(yaw), math.sin(yaw)
            d = points[:, :2] - centre_xy
            local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1],
                              points[:, 2] - (z0 + z1) / 2], axis=1)
            hm = height_map(local, np.array([size[0], size[1], max(z1 - z0, 1e-6)]), template.shape[0])
            ok = np.isfinite(hm)
            scores.append(float(np.mean(np.abs(hm[ok] - template[ok]))) if ok.any() else 0.0)
        best = min(scores)
        keep = [cand for cand, sc in zip(keep, scores) if sc <= best + TEMPLATE_TIE]
    if viewer_xy is None:
        k, yaw, size = keep[0]
        return yaw, size
    d = np.asarray(viewer_xy, dtype=np.float64) - centre_xy
    facing = [math.cos(yaw) * d[0] + math.sin(yaw) * d[1] for _, yaw, _ in keep]
    k, yaw, size = keep[int(np.argmax(facing))]
    return yaw, size


def estimate_box(points: np.ndarray, viewer_xy: np.ndarray | None = None,
                 prior_depth_over_width: float | None = None, floor_snap_m: float = 0.1,
                 min_size_m: float = 0.02, template: np.ndarray | None = None) -> Box:
    """A box from (N, 3) points (see the module docstring).

    Args:
        points: (N, 3) float, N >= 1, metres, estimated world frame.
        viewer_xy: (2,) mean position the points were seen from, or None.
        prior_depth_over_width: the class's typical depth / width, or None.
        floor_snap_m: bottoms within this of z = 0 are moved to it (0 = off).
        min_size_m: every extent is at least this (a single point still makes a box).
        template: the class's (grid, grid) height map (:func:`class_height_map`), or None.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(p):
        raise ValueError("estimate_box needs at least one point, got none")
    angle, centre_xy, ext = min_area_rectangle(p[:, :2])
    z0, z1 = float(p[:, 2].min()), float(p[:, 2].max())
    yaw, size_xy = choose_yaw(angle, ext, centre_xy, viewer_xy, prior_depth_over_width, p, (z0, z1), template)
    if floor_snap_m > 0 and 0 < z0 <= floor_snap_m:
        z0 = 0.0
    size = np.maximum(np.array([size_xy[0], size_xy[1], z1 - z0]), min_size_m)
    return Box([centre_xy[0], centre_xy[1], (z0 + z1) / 2], size, yaw)


def class_height_map(meshes, grid: int = TEMPLATE_GRID, n: int = 2000) -> np.ndarray | None:
    """Mean (grid, grid) height map of unit-box meshes (a class's assets), or None when there
    are none; cells a mesh leaves empty count as 0 (nothing there)."""
    from inc3d.metrics import sample_surface

    maps = []
    for m in meshes:
        pts = sample_surface(np.asarray(m.vertices), np.asarray(m.faces), n=n, seed=0)
        hm = height_map(pts, np.ones(3), grid)
        maps.append(np.nan_to_num(hm, nan=0.0))
    return np.mean(maps, axis=0) if maps else None
