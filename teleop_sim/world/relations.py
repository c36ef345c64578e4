"""Geometric relation rules for the 15 SG-FRONT predicates.

:func:`derive_relations` turns a room's objects into a sparse scene graph in the spirit of the
SG-FRONT / 3DSSG relation checkers. All thresholds live in :class:`RelationConfig`.

Which pairs get edges
    Neighbours of an object ``s``: the ``neighbours`` objects nearest to it by footprint gap
    whose gap is at most ``neighbourhood_radius``, plus every object whose footprint overlaps
    ``s``'s (stacked or hanging objects). The candidate pairs are the neighbour pairs taken both
    ways; pairs of one mirrored set (see ``symmetrical to``) are added whatever their distance.

Two layers, at most one edge each
    *Spatial*, for every ordered candidate pair ``(s, o)``, first rule that holds:

    1. ``standing on``: ``|bottom(s) - top(o)| < touch_gap`` and the footprints overlap
       (separating-axis penetration > ``overlap_min``).
    2. ``above``: ``bottom(s) >= top(o) + touch_gap`` and the footprints overlap.
    3. ``front`` / ``behind`` / ``left`` / ``right``: with ``d`` = centre of ``s`` in ``o``'s own
       frame (front = +x, left = +y) and the xy centre distance <= ``direction_radius``:
       ``front`` when ``d.x > 0`` and ``|d.x| >= direction_ratio * |d.y|``, ``behind`` when
       ``d.x < 0`` likewise, ``left`` when ``d.y > 0`` and ``|d.y| >= direction_ratio * |d.x|``,
       ``right`` when ``d.y < 0`` likewise.
    4. ``close by``: footprint gap < ``close_by_gap`` (the diagonal cases rule 3 leaves open).

    *Comparison*, once per unordered candidate pair, first rule of ``comparison_priority`` that
    holds; the edge runs from the lower id to the higher when the two ids sum to an even number
    and the other way otherwise (deterministic, and balanced between bigger/smaller):

    - ``symmetrical to``: same class and same asset (or, without assets, same size within
      ``symmetry_tol``), and a third object ``c`` exists such that mirroring ``s``'s centre
      about one of ``c``'s two vertical mid-planes lands within ``symmetry_tol`` of ``o``'s centre.
    - ``bigger than`` / ``smaller than``: box volume ratio ``>= volume_ratio`` / ``<= 1/volume_ratio``.
    - ``taller than`` / ``shorter than``: box height (size z) difference ``>= height_diff``.
    - ``same style as`` / ``same material as``: equal ``style_id`` / ``material_id`` of the assets
      (needs ``assets``; skipped for objects without an asset).
    - ``same super category as``: equal :func:`inc3d.vocab.super_category`.

The graph is sparse (about ``neighbours`` x 3 edges per object) and deterministic: edges are
returned sorted by (subject, predicate, object).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from inc3d.graph import Relation, SceneObject
from inc3d.vocab import PREDICATE_INDEX, super_category

from teleop_sim.world.layouts.geometry import footprint_gap, footprint_penetration, to_object_frame

#: Names accepted in :attr:`RelationConfig.comparison_priority` ("bigger than" stands for the
#: bigger/smaller pair, "taller than" for taller/shorter).
COMPARISON_RULES = ("symmetrical to", "bigger than", "taller than", "same style as", "same material as",
                    "same super category as")


@dataclass(frozen=True)
class RelationConfig:
    """Thresholds of the relation rules (metres unless stated)."""

    neighbours: int = 3  # nearest objects (by footprint gap) that get edges with each object
    neighbourhood_radius: float = 2.0  # a neighbour's footprint gap is at most this
    touch_gap: float = 0.05  # "standing on": |bottom(s) - top(o)| below this
    overlap_min: float = 0.01  # footprints overlap when their penetration depth exceeds this
    direction_radius: float = 3.0  # left/right/front/behind only within this xy centre distance
    direction_ratio: float = 1.5  # the dominant axis must be this many times the other
    close_by_gap: float = 0.5  # "close by": footprint gap below this
    volume_ratio: float = 2.0  # "bigger than": volume(s) / volume(o) at least this (unitless)
    height_diff: float = 0.3  # "taller than": height(s) - height(o) at least this
    symmetry_tol: float = 0.05  # mirrored centre within this of the partner's centre
    symmetry_radius: float = 6.0  # set members farther apart than this are not paired
    comparison_priority: tuple[str, ...] = COMPARISON_RULES  # order of the comparison rules

    def __post_init__(self):
        if int(self.neighbours) < 1:
            raise ValueError(f"neighbours must be >= 1, got {self.neighbours}")
        for name in ("neighbourhood_radius", "touch_gap", "overlap_min", "direction_radius", "close_by_gap",
                     "height_diff", "symmetry_tol", "symmetry_radius"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.direction_ratio < 1:
            raise ValueError(f"direction_ratio must be >= 1, got {self.direction_ratio}")
        if self.volume_ratio <= 1:
            raise ValueError(f"volume_ratio must be > 1, got {self.volume_ratio}")
        bad = [r for r in self.comparison_priority if r not in COMPARISON_RULES]
        if bad:
            raise ValueError(f"unknown comparison rule(s) {bad}; expected names from {list(COMPARISON_RULES)}")


P = PREDICATE_INDEX


def direction(s: SceneObject, o: SceneObject, config: RelationConfig) -> str | None:
    """``front``/``behind``/``left``/``right`` of ``s`` relative to ``o`` (rule 3), or None."""
    d = to_object_frame(s.box.centre, o.box)
    if math.hypot(d[0], d[1]) > config.direction_radius:
        return None
    ax, ay = abs(d[0]), abs(d[1])
    if ax >= config.direction_ratio * ay and ax > 0:
        return "front" if d[0] > 0 else "behind"
    if ay >= config.direction_ratio * ax and ay > 0:
        return "left" if d[1] > 0 else "right"
    return None


def spatial_predicate(s: SceneObject, o: SceneObject, config: RelationConfig,
                      gap: float | None = None) -> str | None:
    """The spatial-layer predicate of the ordered pair (s, o), or None (see the module docstring)."""
    return _spatial_predicate(s, o, config, s.box.footprint(), o.box.footprint(), gap)


def _spatial_predicate(s: SceneObject, o: SceneObject, config: RelationConfig, fs: np.ndarray, fo: np.ndarray,
                       gap: float | None = None, overlap: bool | None = None) -> str | None:
    """:func:`spatial_predicate` with the footprints given, and the footprint-overlap test when
    the caller already knows it (``footprint_penetration(fs, fo) > config.overlap_min``)."""
    if overlap is None:
        overlap = footprint_penetration(fs, fo) > config.overlap_min
    if overlap:
        dz = s.box.bottom - o.box.top
        if abs(dz) < config.touch_gap:
            return "standing on"
        if dz >= config.touch_gap:
            return "above"
    name = direction(s, o, config)
    if name is not None:
        return name
    gap = footprint_gap(fs, fo) if gap is None else gap
    return "close by" if gap < config.close_by_gap else None


def _mirror_partner(a: SceneObject, b: SceneObject, others: list[SceneObject], tol: float) -> SceneObject | None:
    """The first object of ``others`` about one of whose vertical mid-planes a mirrors onto b."""
    if abs(a.box.centre[2] - b.box.centre[2]) > tol:
        return None
    for c in others:
        da = to_object_frame(a.box.centre, c.box)
        db = to_object_frame(b.box.centre, c.box)
        # mirror about c's x-z plane (y -> -y) or about its y-z plane (x -> -x)
        if abs(da[0] - db[0]) <= tol and abs(da[1] + db[1]) <= tol and abs(da[1]) > tol:
            return c
        if abs(da[1] - db[1]) <= tol and abs(da[0] + db[0]) <= tol and abs(da[0]) > tol:
            return c
    return None


def is_symmetric(a: SceneObject, b: SceneObject, objects: list[SceneObject], config: RelationConfig) -> bool:
    """True when a and b form a mirrored set about a third object (the ``symmetrical to`` rule)."""
    if a.cls != b.cls:
        return False
    if a.asset_id is not None or b.asset_id is not None:
        if a.asset_id != b.asset_id:
            return False
    elif np.max(np.abs(a.box.size - b.box.size)) > config.symmetry_tol:
        return False
    if np.hypot(*(a.box.centre[:2] - b.box.centre[:2])) > config.symmetry_radius:
        return False
    others = sorted((c for c in objects if c.id not in (a.id, b.id)),
                    key=lambda c: (float(np.hypot(*(c.box.centre[:2] - (a.box.centre[:2] + b.box.centre[:2]) / 2))), c.id))
    return _mirror_partner(a, b, others, config.symmetry_tol) is not None


def comparison_predicate(s: SceneObject, o: SceneObject, objects: list[SceneObject], assets,
                         config: RelationConfig) -> str | None:
    """The comparison-layer predicate of (s, o) by ``config.comparison_priority``, or None."""
    for rule in config.comparison_priority:
        if rule == "symmetrical to":
            if is_symmetric(s, o, objects, config):
                return rule
        elif rule == "bigger than":
            vs, vo = float(np.prod(s.box.size)), float(np.prod(o.box.size))
            if vs >= config.volume_ratio * vo:
                return "bigger than"
            if vo >= config.volume_ratio * vs:
                return "smaller than"
        elif rule == "taller than":
            dh = s.box.size[2] - o.box.size[2]
            if dh >= config.height_diff:
                return "taller than"
            if -dh >= config.height_diff:
                return "shorter than"
        elif rule in ("same style as", "same material as"):
            if assets is None or s.asset_id is None or o.asset_id is None:
                continue
            if s.asset_id not in assets or o.asset_id not in assets:
                continue
            ra, rb = assets[s.asset_id], assets[o.asset_id]
            attr = "style_id" if rule == "same style as" else "material_id"
            if getattr(ra, attr) == getattr(rb, attr):
                return rule
        elif rule == "same super category as":
            if super_category(s.cls) == super_category(o.cls):
                return rule
    return None


def candidate_pairs(objects: list[SceneObject], config: RelationConfig) -> tuple[set[tuple[int, int]], np.ndarray]:
    """Ordered candidate pairs (indices into ``objects``) and the (n, n) footprint-gap matrix."""
    n = len(objects)
    fps = [o.box.footprint() for o in objects]
    gaps = np.full((n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            gaps[i, j] = gaps[j, i] = footprint_gap(fps[i], fps[j])
    pairs: set[tuple[int, int]] = set()
    for i in range(n):
        order = sorted((j for j in range(n) if j != i), key=lambda j: (gaps[i, j], objects[j].id))
        near = [j for j in order if gaps[i, j] <= config.neighbourhood_radius][: int(config.neighbours)]
        near += [j for j in order if gaps[i, j] < -config.overlap_min and j not in near]
        for j in near:
            pairs.add((i, j))
            pairs.add((j, i))
    return pairs, gaps


def _axes_batch(p: np.ndarray) -> np.ndarray:
    """:func:`teleop_sim.world.layouts.geometry._axes` of (N, 4, 2) rectangles -> (N, 2, 2)."""
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 1]], axis=1)
    n = np.stack([-e[:, :, 1], e[:, :, 0]], axis=2)
    return n / np.maximum(np.linalg.norm(n, axis=2, keepdims=True), 1e-12)


def _point_segment_dist_batch(pts: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`teleop_sim.world.layouts.geometry._point_segment_dist` per batch item: (N, 4, 4)."""
    ab = b - a
    ap = pts[:, :, None, :] - a[:, None, :, :]
    t = np.clip(np.sum(ap * ab[:, None], axis=3) / np.maximum(np.sum(ab * ab, axis=2), 1e-12)[:, None], 0.0, 1.0)
    closest = a[:, None] + t[..., None] * ab[:, None]
    return np.linalg.norm(pts[:, :, None, :] - closest, axis=3)


def _footprint_gaps(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``footprint_gap(p[k], q[k])`` for every k of (N, 4, 2) rectangle pairs, in one pass.

    The same floating-point operations in the same order as
    :func:`teleop_sim.world.layouts.geometry.footprint_gap` (elementwise ops, two-term sums,
    min/max), and the projections by a stacked ``matmul``, which calls the same BLAS product per
    pair as the single-pair code: the values are bit-identical (tests/test_robot.py compares).
    """
    axes = np.concatenate([_axes_batch(p), _axes_batch(q)], axis=1)  # (N, 4, 2)
    at = axes.transpose(0, 2, 1)
    pp, qq = p @ at, q @ at
    overlap = np.minimum(pp.max(1), qq.max(1)) - np.maximum(pp.min(1), qq.min(1))
    pen = overlap.min(1)
    pe, qe = np.roll(p, -1, axis=1), np.roll(q, -1, axis=1)
    dist = np.minimum(_point_segment_dist_batch(p, q, qe).min(axis=(1, 2)),
                      _point_segment_dist_batch(q, p, pe).min(axis=(1, 2)))
    return np.where(pen > 0, -pen, dist)


#: Slack (metres) of the far-pair test of :func:`_near_pairs`; float error is ~1e-13 m.
_FAR_SLACK = 1e-6


def _near_pairs(objects: list[SceneObject], config: RelationConfig,
                fps: list[np.ndarray]) -> tuple[set[tuple[int, int]], dict[tuple[int, int], float]]:
    """:func:`candidate_pairs` without the gaps of pairs too far apart to matter.

    A pair whose centre distance minus both footprint half-diagonals exceeds
    ``neighbourhood_radius`` (plus :data:`_FAR_SLACK`) has a footprint gap above the radius, so it
    is neither a neighbour nor an overlap, and :func:`candidate_pairs` never selects it; its gap
    is not computed. Every other gap is :func:`footprint_gap` of the same arguments (computed for
    all pairs at once by :func:`_footprint_gaps`), so the pairs and their gaps are exactly those
    of :func:`candidate_pairs`. Returns the pairs and the gaps
    by ``(i, j)`` with ``i < j``.
    """
    n = len(objects)
    centres = np.array([o.box.centre[:2] for o in objects], dtype=np.float64).reshape(n, 2)
    sizes = np.array([o.box.size[:2] for o in objects], dtype=np.float64).reshape(n, 2)
    reach = 0.5 * np.hypot(sizes[:, 0], sizes[:, 1])
    lower = np.hypot(*(centres[:, None, :] - centres[None, :, :]).transpose(2, 0, 1)) - reach[:, None] - reach[None, :]
    far = lower > config.neighbourhood_radius + _FAR_SLACK
    if not np.isfinite(lower).all():  # non-finite boxes: every gap, exactly as candidate_pairs does
        far[:] = False
    iu, ju = np.triu_indices(n, 1)
    keep = ~far[iu, ju]
    iu, ju = iu[keep].tolist(), ju[keep].tolist()  # row-major: ascending (i, j)
    quads = np.stack(fps) if n else np.zeros((0, 4, 2))
    values = _footprint_gaps(quads[iu], quads[ju]).tolist() if iu else []
    gaps: dict[tuple[int, int], float] = {}
    row: list[list[tuple[float, int, int]]] = [[] for _ in range(n)]
    for i, j, g in zip(iu, ju, values):
        gaps[i, j] = g
        row[i].append((g, objects[j].id, j))
        row[j].append((g, objects[i].id, i))
    pairs: set[tuple[int, int]] = set()
    radius, overlap = config.neighbourhood_radius, -config.overlap_min
    for i in range(n):
        order = sorted(row[i])
        near = [j for g, _, j in order if g <= radius][: int(config.neighbours)]
        near += [j for g, _, j in order if g < overlap and j not in near]
        for j in near:
            pairs.add((i, j))
            pairs.add((j, i))
    return pairs, gaps


def _orient(objects: list[SceneObject], i: int, j: int) -> tuple[int, int]:
    """Subject and object of a comparison edge: the lower id first when the two ids sum to an
    even number, the higher id first otherwise (balances bigger/smaller, taller/shorter without
    randomness, since layouts tend to give big furniture low ids)."""
    lo, hi = (i, j) if objects[i].id < objects[j].id else (j, i)
    return (lo, hi) if (objects[i].id + objects[j].id) % 2 == 0 else (hi, lo)


def derive_relations(objects: list[SceneObject], assets=None, config: RelationConfig | None = None) -> list[Relation]:
    """Relations of a room by the documented rules.

    Args:
        objects: the room's objects (ids unique).
        assets: an :class:`inc3d.assets.AssetDatabase` (or any ``asset_id -> record`` mapping
            with ``style_id`` and ``material_id``) for the style and material rules; may be None.
        config: thresholds; :class:`RelationConfig` defaults when None.

    Returns:
        sorted list of :class:`inc3d.graph.Relation`.
    """
    config = config or RelationConfig()
    fps = [o.box.footprint() for o in objects]
    pairs, gaps = _near_pairs(objects, config, fps)
    out: set[Relation] = set()
    for i, j in pairs:
        gap = gaps[i, j] if i < j else gaps[j, i]
        # footprint_gap(fps[a], fps[b]) (a < b) is -penetration(fps[a], fps[b]) when that is > 0,
        # else >= 0, so the overlap test (penetration > overlap_min >= 0) follows from the gap for
        # (a, b); for (b, a) too when the gap is >= 0 and overlap_min is far above float error
        # (the penetration of the swapped pair differs by ~1e-13 m at most); else it is computed
        if i < j:
            overlap = -gap > config.overlap_min
        else:
            overlap = False if gap >= 0 and config.overlap_min >= _FAR_SLACK else None
        name = _spatial_predicate(objects[i], objects[j], config, fps[i], fps[j], gap, overlap)
        if name is not None:
            out.add(Relation(objects[i].id, P[name], objects[j].id))
    unordered = {_orient(objects, i, j) for i, j in pairs}
    # members of one set (same class and asset) are compared whatever their distance
    for i in range(len(objects)):
        for j in range(i + 1, len(objects)):
            a, b = objects[i], objects[j]
            if a.cls == b.cls and a.asset_id is not None and a.asset_id == b.asset_id \
                    and is_symmetric(a, b, objects, config):
                unordered.add(_orient(objects, i, j))
    for a, b in unordered:
        name = comparison_predicate(objects[a], objects[b], objects, assets, config)
        if name is not None:
            out.add(Relation(objects[a].id, P[name], objects[b].id))
    return sorted(out, key=lambda r: (r.subject, r.predicate, r.object))
