"""Relation rules: hand-built cases per predicate, and every edge of generated rooms obeys its rule."""

import math

import numpy as np
import pytest

from inc3d.graph import Box, SceneObject
from inc3d.vocab import PREDICATES, super_category
from teleop_sim.world.layouts.geometry import footprint_gap, rect_corners
from teleop_sim.world.relations import RelationConfig, derive_relations, direction, spatial_predicate
from teleop_sim.world.rooms import generate_split
from test_rooms import box_asset_database

CFG = RelationConfig()


def obj(i, cls, centre, size, yaw=0.0, asset=None):
    return SceneObject(i, cls, Box(centre, size, yaw), None, asset)


def names(rels):
    return {(r.subject, PREDICATES[r.predicate], r.object) for r in rels}


# -- independent references (not the module's code) ----------------------------------------------
def clip_area(p, q):
    """Area of the intersection of two convex CCW polygons (Sutherland-Hodgman)."""
    out = [tuple(v) for v in p]
    for k in range(len(q)):
        a, b = q[k], q[(k + 1) % len(q)]
        inside = lambda v: (b[0] - a[0]) * (v[1] - a[1]) - (b[1] - a[1]) * (v[0] - a[0]) >= 0
        pts, out = out, []
        for m in range(len(pts)):
            cur, prev = pts[m], pts[m - 1]
            if inside(cur):
                if not inside(prev):
                    out.append(_cross(prev, cur, a, b))
                out.append(cur)
            elif inside(prev):
                out.append(_cross(prev, cur, a, b))
        if not out:
            return 0.0
    x, y = np.array(out).T
    return 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))


def _cross(p1, p2, a, b):
    d1, d2 = np.subtract(p2, p1), np.subtract(b, a)
    t = ((a[0] - p1[0]) * d2[1] - (a[1] - p1[1]) * d2[0]) / (d1[0] * d2[1] - d1[1] * d2[0])
    return tuple(np.add(p1, t * d1))


def sampled_gap(p, q, n=40):
    """Distance between polygon boundaries from points sampled along the edges (upper bound)."""
    def pts(poly):
        t = np.linspace(0, 1, n)[:, None]
        return np.concatenate([poly[k] + t * (poly[(k + 1) % 4] - poly[k]) for k in range(4)])
    a, b = pts(p), pts(q)
    return float(np.min(np.linalg.norm(a[:, None] - b[None], axis=2)))


def local(s, o):
    c, sn = math.cos(o.box.yaw), math.sin(o.box.yaw)
    d = s.box.centre[:2] - o.box.centre[:2]
    return np.array([c * d[0] + sn * d[1], -sn * d[0] + c * d[1]])


def check_edge(s, o, pred, objects, db):
    """Assert that edge (s, pred, o) satisfies the documented rule."""
    fs, fo = s.box.footprint(), o.box.footprint()
    if pred in ("left", "right", "front", "behind"):
        d = local(s, o)
        assert np.hypot(*d) <= CFG.direction_radius + 1e-9
        ax, ay = abs(d[0]), abs(d[1])
        want = {"front": (d[0] > 0 and ax >= 1.5 * ay), "behind": (d[0] < 0 and ax >= 1.5 * ay),
                "left": (d[1] > 0 and ay >= 1.5 * ax), "right": (d[1] < 0 and ay >= 1.5 * ax)}
        assert want[pred], (pred, d)
    elif pred == "close by":
        assert clip_area(fs, fo) > 0 or sampled_gap(fs, fo) < CFG.close_by_gap + 0.05  # sampling over-estimates the gap
    elif pred == "standing on":
        assert abs(s.box.bottom - o.box.top) < CFG.touch_gap and clip_area(fs, fo) > 1e-4
    elif pred == "above":
        assert s.box.bottom >= o.box.top + CFG.touch_gap - 1e-9 and clip_area(fs, fo) > 1e-4
    elif pred in ("bigger than", "smaller than"):
        r = np.prod(s.box.size) / np.prod(o.box.size)
        assert r >= 2.0 if pred == "bigger than" else r <= 0.5
    elif pred in ("taller than", "shorter than"):
        dh = s.box.size[2] - o.box.size[2]
        assert dh >= 0.3 if pred == "taller than" else dh <= -0.3
    elif pred == "same style as":
        assert db[s.asset_id].style_id == db[o.asset_id].style_id
    elif pred == "same material as":
        assert db[s.asset_id].material_id == db[o.asset_id].material_id
    elif pred == "same super category as":
        assert super_category(s.cls) == super_category(o.cls)
    elif pred == "symmetrical to":
        assert s.cls == o.cls and s.asset_id == o.asset_id
        ok = False
        for c in objects:
            if c.id in (s.id, o.id):
                continue
            a, b = local(s, c), local(o, c)
            ok |= bool(np.allclose([a[0], a[1]], [b[0], -b[1]], atol=0.05) or np.allclose(a, [-b[0], b[1]], atol=0.05))
        assert ok
    else:
        raise AssertionError(f"unexpected predicate {pred}")


def test_every_edge_of_generated_rooms_obeys_its_rule():
    db = box_asset_database()
    seen = set()
    for cat in ("bedroom", "livingroom", "diningroom"):
        for scene in generate_split(cat, "test", 12, 11, db):
            by_id = scene.object_by_id()
            pairs = set()
            for r in scene.relations:
                check_edge(by_id[r.subject], by_id[r.object], PREDICATES[r.predicate], scene.objects, db)
                seen.add(PREDICATES[r.predicate])
                pairs.add((r.subject, r.object))
            # sparse: at most 2 edges per ordered pair (one spatial, one comparison)
            assert len(scene.relations) <= 2 * len(pairs)
            assert len(scene.relations) <= 4 * CFG.neighbours * len(scene.objects)
    assert len(seen) >= 13, sorted(seen)


def test_directional_in_object_frame():
    bed = obj(0, "double_bed", [0, 0, 0.5], [2.2, 2.0, 1.0], yaw=math.pi / 2)  # foot points +y
    ns = obj(1, "nightstand", [-1.5, -0.9, 0.3], [0.4, 0.5, 0.6], yaw=math.pi / 2)
    # in the bed's frame (+x = world +y, +y = world -x) the nightstand is at x=-0.9, y=+1.5: left
    assert direction(ns, bed, CFG) == "left"
    assert direction(obj(2, "tv_stand", [0, 3, 0.3], [0.4, 1.8, 0.5]), bed, CFG) == "front"
    assert direction(obj(3, "tv_stand", [0, -2, 0.3], [0.4, 1.8, 0.5]), bed, CFG) == "behind"
    assert direction(obj(4, "cabinet", [1.0, 1.0, 0.5], [0.4, 0.5, 1.0]), bed, CFG) is None  # diagonal
    assert direction(obj(5, "cabinet", [0, 9, 0.5], [0.4, 0.5, 1.0]), bed, CFG) is None  # too far


def test_support_and_close_by():
    ns = obj(0, "nightstand", [0, 0, 0.3], [0.4, 0.5, 0.6])
    lamp = obj(1, "lamp", [0.02, 0, 0.6 + 0.25 + 0.02], [0.3, 0.3, 0.5])
    pend = obj(2, "pendant_lamp", [0, 0, 2.4], [0.5, 0.5, 0.8])
    assert spatial_predicate(lamp, ns, CFG) == "standing on"
    assert spatial_predicate(pend, ns, CFG) == "above"
    chair = obj(3, "chair", [0.55, 0.55, 0.4], [0.5, 0.5, 0.8])  # diagonal, 0.1 m gap
    assert spatial_predicate(chair, ns, CFG) == "close by"
    far = obj(4, "chair", [3.5, 3.5, 0.4], [0.5, 0.5, 0.8])
    assert spatial_predicate(far, ns, CFG) is None


def test_comparisons_symmetry_and_attributes():
    db = box_asset_database(per_class=2)
    nsa = db.by_class("nightstand")[0].asset_id
    bed = obj(0, "double_bed", [0, 0, 0.5], [2.2, 2.0, 1.0], asset=db.by_class("double_bed")[0].asset_id)
    n1 = obj(1, "nightstand", [-0.8, 1.3, 0.3], [0.4, 0.5, 0.6], asset=nsa)
    n2 = obj(2, "nightstand", [-0.8, -1.3, 0.3], [0.4, 0.5, 0.6], asset=nsa)
    rels = names(derive_relations([bed, n1, n2], db))
    assert (2, "symmetrical to", 1) in rels  # ids sum to an odd number: higher id first
    assert (1, "left", 0) in rels and (2, "right", 0) in rels
    assert (0, "bigger than", 2) in rels or (1, "smaller than", 0) in rels
    # shifted: no longer mirrored about the bed
    n2b = obj(2, "nightstand", [-0.8, -1.5, 0.3], [0.4, 0.5, 0.6], asset=nsa)
    assert (2, "symmetrical to", 1) not in names(derive_relations([bed, n1, n2b], db))
    # same size, same class family, no assets: the super category rule applies
    c1 = obj(0, "chair", [0, 0, 0.4], [0.5, 0.5, 0.8])
    c2 = obj(1, "armchair", [0.8, 0, 0.4], [0.5, 0.5, 0.8])
    assert (1, "same super category as", 0) in names(derive_relations([c1, c2]))
    cfg = RelationConfig(comparison_priority=("taller than",))
    t1 = obj(0, "cabinet", [0, 0, 1.0], [0.4, 1.0, 2.0])
    t2 = obj(1, "cabinet", [0, 1.2, 0.4], [0.4, 1.0, 0.8])
    assert (1, "shorter than", 0) in names(derive_relations([t1, t2], config=cfg))
    assert not any(p == "smaller than" for _, p, _ in names(derive_relations([t1, t2], config=cfg)))


def test_sparse_neighbourhood():
    objs = [obj(i, "cabinet", [1.5 * i, 0, 0.5], [0.4, 1.0, 1.0]) for i in range(8)]
    rels = derive_relations(objs, config=RelationConfig(neighbours=1, neighbourhood_radius=0.6))
    assert all(abs(r.subject - r.object) == 1 for r in rels)  # only direct neighbours are related
    assert derive_relations(objs) == derive_relations(list(objs))  # deterministic


def test_gap_helper_against_sampling():
    rng = np.random.default_rng(0)
    for _ in range(50):
        p = rect_corners(*rng.uniform(-2, 2, 2), *rng.uniform(0.2, 1.5, 2), rng.uniform(-3, 3))
        q = rect_corners(*rng.uniform(-2, 2, 2), *rng.uniform(0.2, 1.5, 2), rng.uniform(-3, 3))
        g = footprint_gap(p, q)
        if clip_area(p, q) > 1e-6:
            assert g <= 0
        else:
            assert g == pytest.approx(sampled_gap(p, q, 120), abs=0.02)


def test_config_errors():
    with pytest.raises(ValueError, match="close_by_gap must be >= 0, got -1"):
        RelationConfig(close_by_gap=-1)
    with pytest.raises(ValueError, match="unknown comparison rule.*'nicer than'"):
        RelationConfig(comparison_priority=("nicer than",))
    with pytest.raises(ValueError, match="volume_ratio must be > 1, got 1"):
        RelationConfig(volume_ratio=1)
