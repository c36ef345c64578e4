"""Exact tests of sequence construction: hand-made rooms with a known entry, greedy tour and 2-opt
result (ties included), adjacency exactly at the threshold, and naive loop references of the
greedy tour and the first-improvement 2-opt pass on random rooms."""

import math

import numpy as np
import pytest

from inc3d.datasets.sequences import SequenceConfig, build_sequence, greedy_tour, plan_sequence, two_opt_pass
from inc3d.graph import Box, Relation, Scene, SceneObject

ALL_ADJACENT = SequenceConfig(eps=0.25, adjacency_distance=100.0, adjacency_metric="centre")


def _room(points, ids, rels=(), size=0.2):
    objs = [SceneObject(i, "chair", Box([float(x), float(y), 0.4], [size, size, 0.8], 0.0)) for i, (x, y) in
            zip(ids, points)]
    return Scene("room", "bedroom", objs, list(rels), [-10, -10, 10, 10])


def test_ties_go_to_the_lowest_cluster_and_a_zero_gain_2opt_move_is_not_taken():
    # E(-4, 0) and Z(4, 0) are both 4 m from the centroid (0, 0): entry E, the lower cluster.
    # From E, Y(0, -3) and X(0, 3) are both 5 m: greedy takes Y (lower cluster); then Z (5 m) and X.
    # Reversing [Y, Z, X] gives E, X, Z, Y of the same length (15 m): not strictly shorter.
    room = _room([(4, 0), (0, 3), (-4, 0), (0, -3)], ids=[40, 25, 3, 10])  # shuffled, not positions
    plan = plan_sequence(room, ALL_ADJACENT)
    assert plan.clusters == [[3], [10], [25], [40]]
    assert plan.entry == 0
    assert plan.greedy_order.tolist() == [0, 1, 3, 2]
    assert plan.order.tolist() == [0, 1, 3, 2]
    assert plan.path_length() == pytest.approx(15.0)
    assert [[o.id for o in u.new_objects] for u in build_sequence(room, plan=plan)] == [[3], [10], [40], [25]]


def test_hand_made_room_greedy_tour_and_its_2opt_improvement():
    # E(4, -4) is farthest from the centroid (-2.2, -0.6). Greedy: E -> D(0, -1) 5 m -> B(-5, 0)
    # (ties with C(-5, -2) at sqrt(26) m, lower cluster) -> C 2 m -> A(-5, 4) 6 m = 18.10 m.
    # 2-opt reverses [B, C]: E, D, C, B, A = 5 + sqrt(26) + 2 + 4 = 16.10 m.
    room = _room([(-5, 4), (4, -4), (0, -1), (-5, 0), (-5, -2)], ids=[10, 3, 31, 17, 24])
    plan = plan_sequence(room, ALL_ADJACENT)
    assert plan.clusters == [[3], [10], [17], [24], [31]]
    np.testing.assert_allclose(plan.centroid, [-2.2, -0.6])
    assert plan.entry == 0
    assert plan.greedy_order.tolist() == [0, 4, 2, 3, 1]
    assert plan.path_length(plan.greedy_order) == pytest.approx(13 + math.sqrt(26))
    assert plan.order.tolist() == [0, 4, 3, 2, 1]
    assert plan.path_length() == pytest.approx(11 + math.sqrt(26))
    no_2opt = plan_sequence(room, SequenceConfig(eps=0.25, adjacency_distance=100.0, adjacency_metric="centre",
                                                 two_opt=False))
    assert no_2opt.order.tolist() == [0, 4, 2, 3, 1]


@pytest.mark.parametrize("metric", ["centre", "footprint"])
def test_adjacency_is_strict_at_exactly_the_distance(metric):
    # B(1, 0)-C(1, 0.5) are adjacent; A(0, 0)-B is exactly 1 m apart (centres, or 1x1 footprints
    # 2 m apart): not adjacent, so the bridge A-B joins the two components
    if metric == "centre":
        room = _room([(0, 0), (1, 0), (1, 0.5)], ids=[5, 2, 9])
    else:
        room = _room([(0, 0), (2, 0), (2, 1.5)], ids=[5, 2, 9], size=1.0)
    cfg = SequenceConfig(eps=0.25, adjacency_distance=1.0, adjacency_metric=metric)
    plan = plan_sequence(room, cfg)
    assert plan.clusters == [[2], [5], [9]]
    assert plan.bridges == [(0, 1)]
    assert plan.adjacency.tolist() == [[False, True, True], [True, False, False], [True, False, False]]


def test_relations_arrive_with_their_later_end_and_non_adjacent_ones_are_dropped():
    # three far-apart singletons on a line: A(0) - B(10) - C(20); adjacency 4 m: only bridges
    room = _room([(20, 0), (0, 0), (10, 0)], ids=[8, 50, 21],
                 rels=[Relation(8, 3, 50), Relation(50, 1, 21), Relation(21, 0, 8), Relation(8, 2, 21)])
    plan = plan_sequence(room, SequenceConfig(eps=0.5, adjacency_distance=4.0))
    # clusters [8] (x=20), [21] (x=10), [50] (x=0); entry: 8 and 50 tie at 10 m -> cluster 0
    assert plan.clusters == [[8], [21], [50]] and plan.entry == 0 and sorted(plan.bridges) == [(0, 1), (1, 2)]
    ups = build_sequence(room, plan=plan)
    assert [[o.id for o in u.new_objects] for u in ups] == [[8], [21], [50]]
    assert [u.new_relations for u in ups] == [[], [Relation(21, 0, 8), Relation(8, 2, 21)], [Relation(50, 1, 21)]]


# -- naive references -----------------------------------------------------------------------------
def _dist(a, b):
    return math.dist(a, b)


def _length(centres, order):
    return sum(_dist(centres[a], centres[b]) for a, b in zip(order, order[1:]))


def _respects(order, adj):
    for k in range(1, len(order)):
        prev, cur = order[k - 1], order[k]
        if adj[prev][cur]:
            continue
        if any(adj[prev][v] for v in order[k + 1:]):
            return False
    return True


def _naive_greedy(centres, adj, entry):
    order, left = [entry], set(range(len(centres))) - {entry}
    while left:
        cur = order[-1]
        cand = [v for v in sorted(left) if adj[cur][v]] or sorted(left)
        nxt = min(cand, key=lambda v: (_dist(centres[cur], centres[v]), v))
        order.append(nxt)
        left.remove(nxt)
    return order


def _naive_two_opt(order, centres, adj):
    order = list(order)
    k = len(order)
    for i in range(1, k - 1):
        for j in range(i + 1, k):
            trial = order[:i] + order[i:j + 1][::-1] + order[j + 1:]
            if _length(centres, trial) < _length(centres, order) - 1e-9 and _respects(trial, adj):
                order = trial
    return order


@pytest.mark.parametrize("seed", range(12))
def test_greedy_and_2opt_match_naive_loops_on_random_rooms(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 10))
    pts = rng.uniform(0, 8, (n, 2)).round(2)
    ids = rng.permutation(1000)[:n].tolist()
    adjacency_distance = [100.0, 2.5, 1.5][seed % 3]
    cfg = SequenceConfig(eps=0.05, adjacency_distance=adjacency_distance, adjacency_metric="centre")
    plan = plan_sequence(_room(pts, ids), cfg)
    centres = [tuple(c) for c in plan.cluster_centres]
    adj = plan.adjacency.tolist()
    far = [_dist(c, tuple(plan.centroid)) for c in centres]
    assert plan.entry == max(range(len(far)), key=lambda c: (far[c], -c))
    greedy = _naive_greedy(centres, adj, plan.entry)
    assert plan.greedy_order.tolist() == greedy
    assert plan.order.tolist() == _naive_two_opt(greedy, centres, adj)


def test_2opt_reverses_the_open_end_after_an_earlier_move():
    # every cluster adjacent; after earlier moves of the pass, a move that reverses the path up to
    # its open end (j = K - 1, no successor) shortens it: the delta there has no d(c, next) term
    centres = np.array([[4, 4], [3, 8], [3, 5], [3, 4], [8, 1], [5, 3]], dtype=float)
    adj = ~np.eye(6, dtype=bool)
    greedy = greedy_tour(centres, adj, 0)
    assert greedy.tolist() == [0, 3, 2, 5, 4, 1]
    order = two_opt_pass(greedy, centres, adj)
    assert order.tolist() == _naive_two_opt(greedy.tolist(), [tuple(c) for c in centres], adj.tolist())
    assert order.tolist() == [0, 1, 2, 3, 5, 4]
    assert _length(centres, order.tolist()) < _length(centres, greedy.tolist()) - 1.0


def test_greedy_and_2opt_match_naive_loops_on_many_integer_layouts():
    """Integer coordinates make distance ties common; half the layouts restrict adjacency."""
    for seed in range(150):
        rng = np.random.default_rng(1000 + seed)
        k = int(rng.integers(4, 9))
        centres = rng.integers(0, 9, (k, 2)).astype(float)
        adj = ~np.eye(k, dtype=bool)
        if seed % 2:
            adj = rng.random((k, k)) < 0.6
            adj = (adj | adj.T) & ~np.eye(k, dtype=bool)
        entry = int(rng.integers(k))
        pts = [tuple(c) for c in centres]
        greedy = greedy_tour(centres, adj, entry)
        assert greedy.tolist() == _naive_greedy(pts, adj.tolist(), entry), seed
        assert two_opt_pass(greedy, centres, adj).tolist() == _naive_two_opt(greedy.tolist(), pts, adj.tolist()), seed


def test_long_objects_are_adjacent_through_their_footprints():
    # two 4 m long, 0.5 m wide boxes end to end: centres 4.2 m apart, footprints 0.2 m apart
    objs = [SceneObject(70, "sofa", Box([0.0, 0.0, 0.4], [4.0, 0.5, 0.8], 0.0)),
            SceneObject(11, "sofa", Box([4.2, 0.0, 0.4], [4.0, 0.5, 0.8], 0.0))]
    scene = Scene("long", "livingroom", objs, [Relation(70, 2, 11)], [-3, -1, 7, 1])
    plan = plan_sequence(scene, SequenceConfig(eps=1.0, adjacency_distance=0.5))
    assert plan.clusters == [[11], [70]]
    assert plan.adjacency.tolist() == [[False, True], [True, False]] and plan.bridges == []
    ups = build_sequence(scene, plan=plan)
    assert sum(len(u.new_relations) for u in ups) == 1  # kept: the clusters are adjacent
    rotated = [SceneObject(70, "sofa", Box([0.0, 0.0, 0.4], [4.0, 0.5, 0.8], math.pi / 2)),
               SceneObject(11, "sofa", Box([4.2, 0.0, 0.4], [4.0, 0.5, 0.8], math.pi / 2))]
    far = plan_sequence(Scene("rot", "livingroom", rotated, [], [-3, -3, 7, 3]),
                        SequenceConfig(eps=1.0, adjacency_distance=0.5))
    assert far.bridges == [(0, 1)]  # side by side across: a 3.7 m gap, joined only by a bridge


def test_far_components_are_bridged_closest_pair_first():
    # singletons A(0, 0), B(10, 0), C(16, 0); adjacency 1 m: nothing adjacent. Bridges: B-C
    # (6 m) first, then A-B (10 m), never A-C (16 m); the cutoff must double several times.
    room = _room([(16, 0), (0, 0), (10, 0)], ids=[30, 4, 12])
    plan = plan_sequence(room, SequenceConfig(eps=0.5, adjacency_distance=1.0, adjacency_metric="centre"))
    assert plan.clusters == [[4], [12], [30]]  # A, B, C
    assert plan.bridges == [(1, 2), (0, 1)]
    assert not plan.adjacency[0, 2]
