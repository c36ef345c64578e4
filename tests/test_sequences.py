import math

import numpy as np
import pytest
from sklearn.cluster import DBSCAN

from inc3d.datasets.fake import fake_scene, fake_scenes
from inc3d.datasets.sequences import (SequenceConfig, build_sequence, footprint_distances, greedy_tour,
                                      local_indices, path_length, plan_sequence, respects_adjacency,
                                      two_opt_pass)
from inc3d.graph import Box, IncrementalUpdate, Relation, Scene, SceneObject


# -- naive references, written independently of the module -------------------------------------

def _inside_convex(p, quad):
    signs = []
    for k in range(4):
        a, b = quad[k], quad[(k + 1) % 4]
        signs.append((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]))
    return all(s >= -1e-12 for s in signs) or all(s <= 1e-12 for s in signs)


def _segments_cross(p1, p2, q1, q2):
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    return d1 * d2 < 0 and d3 * d4 < 0


def _pt_seg(p, a, b):
    # closest point by the exact projection, checked against both end points
    ab = b - a
    t = min(1.0, max(0.0, float(np.dot(p - a, ab) / np.dot(ab, ab))))
    cands = [a + t * ab, a, b]
    return min(math.hypot(p[0] - q[0], p[1] - q[1]) for q in cands)


def _naive_footprint_distance(b1, b2):
    f1, f2 = b1.footprint(), b2.footprint()
    if any(_inside_convex(p, f2) for p in f1) or any(_inside_convex(p, f1) for p in f2):
        return 0.0
    for i in range(4):
        for j in range(4):
            if _segments_cross(f1[i], f1[(i + 1) % 4], f2[j], f2[(j + 1) % 4]):
                return 0.0
    return min(min(_pt_seg(p, f2[k], f2[(k + 1) % 4]) for p in f1 for k in range(4)),
               min(_pt_seg(p, f1[k], f1[(k + 1) % 4]) for p in f2 for k in range(4)))


def _expected_clusters(scene, cfg):
    objs = sorted(scene.objects, key=lambda o: o.id)
    x = np.array([o.box.centre[:2] for o in objs])
    labels = DBSCAN(eps=cfg.eps, min_samples=cfg.min_samples).fit(x).labels_
    groups = {}
    for o, lab in zip(objs, labels):
        groups.setdefault(("noise", o.id) if lab < 0 else lab, set()).add(o.id)
    return {frozenset(g) for g in groups.values()}


def _naive_spatial_adjacency(scene, plan, cfg):
    by_id = scene.object_by_id()
    k = plan.num_clusters
    adj = np.zeros((k, k), dtype=bool)
    for a in range(k):
        for b in range(a + 1, k):
            for i in plan.clusters[a]:
                for j in plan.clusters[b]:
                    bi, bj = by_id[i].box, by_id[j].box
                    if cfg.adjacency_metric == "centre":
                        d = float(np.linalg.norm(bi.centre[:2] - bj.centre[:2]))
                    else:
                        d = float(footprint_distances([bi], [bj])[0, 0])
                    if d < cfg.adjacency_distance:
                        adj[a, b] = adj[b, a] = True
    return adj


def _n_components(adj):
    k = len(adj)
    seen, comps = set(), 0
    for s in range(k):
        if s in seen:
            continue
        comps += 1
        todo = [s]
        seen.add(s)
        while todo:
            u = todo.pop()
            for v in range(k):
                if adj[u, v] and v not in seen:
                    seen.add(v)
                    todo.append(v)
    return comps


def _property_holds(order, adj):
    visited = set()
    for k, c in enumerate(order):
        if k > 0:
            prev = order[k - 1]
            unvisited_nbrs = [v for v in range(len(adj)) if adj[prev, v] and v not in visited]
            if unvisited_nbrs and not adj[prev, c]:
                return False
        visited.add(int(c))
    return True


def _obj(i, x, y, cls="chair", size=(0.4, 0.4, 0.8), yaw=0.0):
    return SceneObject(i, cls, Box([x, y, size[2] / 2], size, yaw))


# -- geometry ----------------------------------------------------------------------------------

def test_footprint_distance_matches_naive_reference():
    rng = np.random.default_rng(3)
    boxes = [Box([*rng.uniform(0, 4, 2), 0.5], [*rng.uniform(0.3, 1.5, 2), 1.0], rng.uniform(-math.pi, math.pi))
             for _ in range(14)]
    got = footprint_distances(boxes, boxes)
    for i in range(len(boxes)):
        for j in range(len(boxes)):
            assert got[i, j] == pytest.approx(_naive_footprint_distance(boxes[i], boxes[j]), abs=1e-9)
    assert np.all(np.diag(got) == 0.0)
    # two axis-aligned unit squares 3 m apart centre to centre: 2 m gap
    a, b = Box([0, 0, 0.5], [1, 1, 1]), Box([3, 0, 0.5], [1, 1, 1])
    assert footprint_distances([a], [b])[0, 0] == pytest.approx(2.0)


# -- hand-made scenes with known answers ------------------------------------------------------

def _line_scene():
    # four groups of two chairs at x = 0, 3, 6, 10 (pairs 0.5 m apart along y)
    objs, i = [], 0
    for x in (0.0, 3.0, 6.0, 10.0):
        for y in (0.0, 0.5):
            objs.append(_obj(i, x, y))
            i += 1
    rels = [Relation(0, 4, 1),   # same cluster (x=0)
            Relation(2, 0, 0),   # x=3 -> x=0: adjacent clusters
            Relation(4, 1, 1),   # x=6 -> x=0: not adjacent, dropped
            Relation(7, 6, 5),   # x=10 -> x=6: adjacent
            Relation(6, 2, 3)]   # x=10 -> x=3: dropped
    return Scene("line", "bedroom", objs, rels, [-1, -1, 11, 2])


def test_line_scene_known_plan_and_updates():
    scene = _line_scene()
    cfg = SequenceConfig(eps=1.0, min_samples=1, adjacency_distance=3.0)  # gaps 2.6 m and 3.6 m
    plan = plan_sequence(scene, cfg)
    assert plan.clusters == [[0, 1], [2, 3], [4, 5], [6, 7]]
    expected_adj = np.zeros((4, 4), dtype=bool)
    for a, b in [(0, 1), (1, 2)]:
        expected_adj[a, b] = expected_adj[b, a] = True
    # 6 -> 10 is a 3.6 m gap: not spatially adjacent, joined by a bridge (the closest pair)
    expected_adj[2, 3] = expected_adj[3, 2] = True
    np.testing.assert_array_equal(plan.adjacency, expected_adj)
    assert plan.bridges == [(2, 3)]
    np.testing.assert_allclose(plan.centroid, [4.75, 0.25])
    assert plan.entry == 3  # x = 10 is 5.25 m from the centroid, x = 0 only 4.75 m
    assert plan.order.tolist() == [3, 2, 1, 0]

    ups = build_sequence(scene, cfg)
    assert [u.step for u in ups] == [0, 1, 2, 3]
    assert [sorted(u.new_ids()) for u in ups] == [[6, 7], [4, 5], [2, 3], [0, 1]]
    assert [[r.to_list() for r in u.new_relations] for u in ups] == [
        [], [[7, 6, 5]], [], [[0, 4, 1], [2, 0, 0]]]


def test_all_objects_in_one_cluster_give_one_step():
    scene = Scene("one", "bedroom", [_obj(0, 0, 0), _obj(1, 0.6, 0), _obj(2, 1.2, 0)],
                  [Relation(0, 0, 2), Relation(2, 1, 0)])
    ups = build_sequence(scene)
    assert len(ups) == 1 and sorted(ups[0].new_ids()) == [0, 1, 2]
    assert ups[0].new_relations == scene.relations


def test_min_samples_noise_becomes_singletons():
    scene = Scene("noise", "bedroom", [_obj(0, 0, 0), _obj(1, 0.5, 0), _obj(2, 1.0, 0), _obj(3, 5, 5)], [])
    plan = plan_sequence(scene, SequenceConfig(eps=0.6, min_samples=3))
    # 1 is the only core point; 0 and 2 are its border points; 3 is noise
    assert sorted(map(sorted, plan.clusters)) == [[0, 1, 2], [3]]


def test_greedy_prefers_adjacent_cluster_over_nearer_one():
    centres = np.array([[0.0, 0.0], [3.0, 0.0], [1.0, 0.0]])
    adj = np.zeros((3, 3), dtype=bool)
    adj[0, 1] = adj[1, 0] = adj[1, 2] = adj[2, 1] = True
    assert greedy_tour(centres, adj, 0).tolist() == [0, 1, 2]  # not [0, 2, 1]
    full = ~np.eye(3, dtype=bool)
    assert greedy_tour(centres, full, 0).tolist() == [0, 2, 1]
    # no adjacent unvisited cluster left: jump to the nearest unvisited one
    none = np.zeros((3, 3), dtype=bool)
    assert greedy_tour(centres, none, 1).tolist() == [1, 2, 0]


def test_two_opt_known_improvement_and_blocked_move():
    centres = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    full = ~np.eye(4, dtype=bool)
    assert two_opt_pass(np.array([0, 2, 1, 3]), centres, full).tolist() == [0, 1, 2, 3]
    # with the chain 0-2-1-3 as the only adjacency, reversing would leave 0 for 1 while its
    # neighbour 2 is unvisited: the shorter order is rejected
    chain = np.zeros((4, 4), dtype=bool)
    for a, b in [(0, 2), (2, 1), (1, 3)]:
        chain[a, b] = chain[b, a] = True
    assert two_opt_pass(np.array([0, 2, 1, 3]), centres, chain).tolist() == [0, 2, 1, 3]
    # the entry is never moved even when moving it would shorten the path
    assert two_opt_pass(np.array([1, 0, 2, 3]), centres, full)[0] == 1
    assert path_length(centres, [0, 2, 1, 3]) == pytest.approx(5.0)


# -- random scenes: the rules, checked independently -----------------------------------------

CONFIGS = [
    SequenceConfig(),
    SequenceConfig(eps=1.6, min_samples=1, adjacency_distance=0.5),
    SequenceConfig(eps=1.3, min_samples=2, adjacency_distance=1.5, adjacency_metric="centre"),
    SequenceConfig(eps=2.0, min_samples=3, adjacency_distance=0.2),
]


@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda c: f"eps{c.eps}-ms{c.min_samples}-{c.adjacency_metric}")
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5])
def test_random_scenes_follow_every_rule(seed, cfg):
    scene = fake_scene(seed, int(np.random.default_rng(seed).integers(1, 30)), feature_dim=4,
                       relations_per_object=2.0)
    plan = plan_sequence(scene, cfg)
    k = plan.num_clusters

    # clusters are DBSCAN's (noise as singletons)
    assert {frozenset(c) for c in plan.clusters} == _expected_clusters(scene, cfg)

    # adjacency = spatial adjacency + the fewest bridges that connect it
    spatial = _naive_spatial_adjacency(scene, plan, cfg)
    bridged = spatial.copy()
    for a, b in plan.bridges:
        assert not spatial[a, b]
        bridged[a, b] = bridged[b, a] = True
    np.testing.assert_array_equal(plan.adjacency, bridged)
    assert len(plan.bridges) == _n_components(spatial) - 1
    assert _n_components(plan.adjacency) == 1

    # entry: farthest cluster centre from the centroid of all objects
    xy = np.array([o.box.centre[:2] for o in scene.objects])
    centroid = xy.mean(axis=0)
    by_id = scene.object_by_id()
    far = [np.linalg.norm(np.mean([by_id[i].box.centre[:2] for i in c], axis=0) - centroid)
           for c in plan.clusters]
    assert plan.entry == int(np.argmax(far)) and plan.order[0] == plan.entry

    # every cluster exactly once, the adjacency property, 2-opt never lengthens
    assert sorted(plan.order.tolist()) == list(range(k))
    assert _property_holds(plan.order.tolist(), plan.adjacency)
    assert _property_holds(plan.greedy_order.tolist(), plan.adjacency)
    assert respects_adjacency(plan.order, plan.adjacency)
    assert plan.path_length() <= plan.path_length(plan.greedy_order) + 1e-9

    # updates: every object exactly once, relations by the edge rule
    ups = build_sequence(scene, cfg)
    seen = [o.id for u in ups for o in u.new_objects]
    assert sorted(seen) == sorted(o.id for o in scene.objects)
    cluster_of = {i: c for c, ids in enumerate(plan.clusters) for i in ids}
    step_of = {int(c): s for s, c in enumerate(plan.order)}
    expected = {}
    for r in scene.relations:
        cs, co = cluster_of[r.subject], cluster_of[r.object]
        if cs == co or plan.adjacency[cs, co]:
            expected[r] = max(step_of[cs], step_of[co])
    got = {r: u.step for u in ups for r in u.new_relations}
    assert sum(len(u.new_relations) for u in ups) == len(got)  # no relation twice
    assert got == expected
    inserted = set()
    for u in ups:
        inserted |= u.new_ids()
        for r in u.new_relations:
            assert r.subject in inserted and r.object in inserted
            assert r.subject in u.new_ids() or r.object in u.new_ids()


def test_plan_does_not_depend_on_object_order():
    scene = fake_scene(11, 25)
    shuffled = Scene(scene.scene_id, scene.room_type, scene.objects[::-1], scene.relations[::-1], scene.floor)
    p1, p2 = plan_sequence(scene), plan_sequence(shuffled)
    assert p1.clusters == p2.clusters and p1.order.tolist() == p2.order.tolist()
    np.testing.assert_array_equal(p1.adjacency, p2.adjacency)


def test_updates_are_copies_and_deterministic():
    scene = fake_scene(5, 12)
    u1, u2 = build_sequence(scene), build_sequence(scene)
    assert [u.to_dict() for u in u1] == [u.to_dict() for u in u2]
    u1[0].new_objects[0].box.centre[0] += 100.0
    assert all(abs(o.box.centre[0]) < 100 for o in scene.objects)


def test_empty_and_single_object_scenes():
    empty = Scene("e", "bedroom", [], [])
    assert build_sequence(empty) == [] and plan_sequence(empty).num_clusters == 0
    single = Scene("s", "bedroom", [_obj(7, 1, 1)], [])
    plan = plan_sequence(single)
    assert plan.clusters == [[7]] and plan.entry == 0 and plan.order.tolist() == [0]
    assert [sorted(u.new_ids()) for u in build_sequence(single)] == [[7]]


def test_larger_random_scenes_keep_the_property():
    for scene in fake_scenes(3, seed=9, n_objects=(80, 120)):
        plan = plan_sequence(scene, SequenceConfig(eps=1.8, adjacency_distance=0.6))
        assert sorted(plan.order.tolist()) == list(range(plan.num_clusters))
        assert _property_holds(plan.order.tolist(), plan.adjacency)
        assert plan.path_length() <= plan.path_length(plan.greedy_order) + 1e-9


def test_plan_mismatch_is_reported():
    a, b = fake_scene(1, 5), fake_scene(2, 6)
    with pytest.raises(ValueError, match="plan does not match the scene.*\\[5\\]"):
        build_sequence(b, plan=plan_sequence(a))


# -- config -------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, match", [
    ({"eps": 0}, "eps must be a finite number > 0 \\(metres\\), got 0"),
    ({"eps": float("nan")}, "eps must be"),
    ({"min_samples": 0}, "min_samples must be an integer >= 1, got 0"),
    ({"min_samples": 1.5}, "min_samples must be an integer >= 1, got 1.5"),
    ({"adjacency_distance": -3}, "adjacency_distance must be a finite number >= 0 \\(metres\\), got -3"),
    ({"adjacency_metric": "hull"}, "unknown adjacency_metric 'hull'; expected one of: footprint, centre"),
])
def test_config_errors_say_what_arrived(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SequenceConfig(**kwargs)


# -- local indices ------------------------------------------------------------------------------

def test_local_indices_map_back_to_ids():
    scene = fake_scene(4, 20, relations_per_object=2.0)
    ups = build_sequence(scene, SequenceConfig(eps=1.5, adjacency_distance=1.0))
    idx = local_indices(ups)
    assert len(idx) == len(ups)
    n_prev, e_prev = 0, 0
    for u, s in zip(ups, idx):
        assert s.step == u.step
        assert s.old_index.tolist() == list(range(n_prev))
        assert s.node_ids[s.new_index].tolist() == [o.id for o in u.new_objects]
        assert s.edge_index.shape == (2, len(s.predicates)) == (2, len(s.new_edge))
        new_edges = [(int(s.node_ids[a]), int(p), int(s.node_ids[b]))
                     for a, p, b in zip(s.edge_index[0][s.new_edge], s.predicates[s.new_edge],
                                        s.edge_index[1][s.new_edge])]
        assert new_edges == [tuple(r.to_list()) for r in u.new_relations]
        assert int(np.sum(~s.new_edge)) == e_prev
        n_prev, e_prev = len(s.node_ids), len(s.predicates)


def test_local_indices_reject_out_of_order_relations():
    bad = [IncrementalUpdate("x", 0, [_obj(0, 0, 0)], [Relation(0, 1, 1)]),
           IncrementalUpdate("x", 1, [_obj(1, 3, 0)], [])]
    with pytest.raises(ValueError, match="step 0: relation \\[0, 1, 1\\] names an object that has not"):
        local_indices(bad)
    dup = [IncrementalUpdate("x", 0, [_obj(0, 0, 0)], []), IncrementalUpdate("x", 1, [_obj(0, 3, 0)], [])]
    with pytest.raises(ValueError, match="step 1: object id 0 was already inserted"):
        local_indices(dup)


# -- fake scenes ---------------------------------------------------------------------------------

def test_fake_scene_is_seeded_and_boxes_do_not_overlap():
    a, b = fake_scene(3, 40, feature_dim=8), fake_scene(3, 40, feature_dim=8)
    assert a.to_dict() == b.to_dict()
    assert fake_scene(4, 40).to_dict() != a.to_dict()
    assert [o.id for o in a.objects] == list(range(40))
    d = footprint_distances([o.box for o in a.objects], [o.box for o in a.objects])
    off = d[~np.eye(40, dtype=bool)]
    assert off.min() >= 0.05 - 1e-9  # the default gap
    for o in a.objects:
        assert o.box.bottom == pytest.approx(0.0) and o.shape_feature.shape == (8,)
        fp = o.box.footprint()
        assert np.all(fp >= a.floor[:2] - 1e-9) and np.all(fp <= a.floor[2:] + 1e-9)
    pairs = [(r.subject, r.object) for r in a.relations]
    assert len(pairs) == len({frozenset(p) for p in pairs}) == 60  # 1.5 per object, no duplicates
    assert fake_scene(0, 3, feature_dim=0).objects[0].shape_feature is None


def test_fake_scenes_sizes_and_errors():
    scenes = fake_scenes(5, seed=2, n_objects=(2, 4))
    assert [s.scene_id for s in scenes] == [f"fake-2-{i}" for i in range(5)]
    assert all(2 <= len(s) <= 4 for s in scenes)
    assert [s.to_dict() for s in scenes] == [s.to_dict() for s in fake_scenes(5, seed=2, n_objects=(2, 4))]
    with pytest.raises(ValueError, match="n_objects must be an integer >= 0, got -1"):
        fake_scene(0, -1)
    with pytest.raises(ValueError, match="n_objects range must be \\(low, high\\).*got \\(5, 2\\)"):
        fake_scenes(2, 0, n_objects=(5, 2))
