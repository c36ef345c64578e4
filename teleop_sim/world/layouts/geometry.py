"""Footprint and box geometry shared by the room layouts and the relation rules.

A *footprint* is the floor rectangle of an oriented box: ``(4, 2)`` float corners in metres,
counter-clockwise (:meth:`inc3d.graph.Box.footprint`). Two boxes *interpenetrate* when their
vertical extents overlap by more than a tolerance **and** their footprints overlap by more than
that tolerance (separating-axis penetration depth); boxes that merely touch (a lamp standing on a
nightstand, a wardrobe pushed against another) do not interpenetrate.
"""

from __future__ import annotations

import math

import numpy as np

from inc3d.graph import Box

#: Default tolerance (metres) under which two surfaces count as touching, not overlapping.
TOUCH_TOLERANCE = 1e-3


def rect_corners(cx: float, cy: float, sx: float, sy: float, yaw: float) -> np.ndarray:
    """(4, 2) float corners, counter-clockwise, of a rectangle of full extents (sx, sy)."""
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = sx / 2.0, sy / 2.0
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([cx, cy])


def _axes(p: np.ndarray) -> np.ndarray:
    """(2, 2) unit normals of the first two edges of a rectangle's (4, 2) corners."""
    e = np.array([p[1] - p[0], p[2] - p[1]])
    n = np.stack([-e[:, 1], e[:, 0]], axis=1)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


def footprint_penetration(p: np.ndarray, q: np.ndarray) -> float:
    """Separating-axis penetration depth of two rectangles (metres).

    Args:
        p, q: (4, 2) float rectangle corners.

    Returns:
        > 0: the rectangles overlap, by this much along the axis of least overlap;
        <= 0: they are separated (or touch) along some axis, by at least ``-value``.
    """
    axes = np.concatenate([_axes(p), _axes(q)])
    pp, qq = p @ axes.T, q @ axes.T  # (4, 4): corner x axis
    overlap = np.minimum(pp.max(0), qq.max(0)) - np.maximum(pp.min(0), qq.min(0))
    return float(overlap.min())


def _point_segment_dist(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, m) distances from n points to m segments a[m] -> b[m]."""
    ab = b - a  # (m, 2)
    ap = pts[:, None, :] - a[None, :, :]  # (n, m, 2)
    t = np.clip(np.sum(ap * ab[None], axis=2) / np.maximum(np.sum(ab * ab, axis=1), 1e-12)[None], 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(pts[:, None, :] - closest, axis=2)


def footprint_gap(p: np.ndarray, q: np.ndarray) -> float:
    """Euclidean gap between two rectangles (metres); the negative penetration when they overlap.

    Args:
        p, q: (4, 2) float rectangle corners.
    """
    pen = footprint_penetration(p, q)
    if pen > 0:
        return -pen
    pe, qe = np.roll(p, -1, axis=0), np.roll(q, -1, axis=0)
    return float(min(_point_segment_dist(p, q, qe).min(), _point_segment_dist(q, p, pe).min()))


def vertical_overlap(a: Box, b: Box) -> float:
    """Length (metres) by which the z-extents of two boxes overlap; negative when apart."""
    return min(a.top, b.top) - max(a.bottom, b.bottom)


def boxes_interpenetrate(a: Box, b: Box, tol: float = TOUCH_TOLERANCE) -> bool:
    """True when two boxes share volume beyond ``tol`` metres along every separating direction."""
    if vertical_overlap(a, b) <= tol:
        return False
    return footprint_penetration(a.footprint(), b.footprint()) > tol


def inside_floor(box: Box, floor: np.ndarray, tol: float = TOUCH_TOLERANCE) -> bool:
    """True when the box's footprint lies within the floor rectangle ``(xmin, ymin, xmax, ymax)``."""
    fp = box.footprint()
    return bool(np.all(fp[:, 0] >= floor[0] - tol) and np.all(fp[:, 0] <= floor[2] + tol)
                and np.all(fp[:, 1] >= floor[1] - tol) and np.all(fp[:, 1] <= floor[3] + tol))


def to_object_frame(point_xy: np.ndarray, box: Box) -> np.ndarray:
    """(2,) float: a world xy point expressed in a box's own frame (front = +x, left = +y)."""
    d = np.asarray(point_xy, dtype=np.float64)[:2] - box.centre[:2]
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
