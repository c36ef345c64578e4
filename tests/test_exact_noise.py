"""Exact tests of the scene-graph noise on an irregular session: non-contiguous ids in shuffled
order, uneven updates, asymmetric relations; exact floor(p N) counts against a naive reference."""

import math

import numpy as np
import pytest

from inc3d.graph import Box, IncrementalUpdate, Relation, SceneObject
from inc3d.noise import NoiseConfig, apply_noise
from inc3d.vocab import FINE_CLASSES, NUM_PREDICATES

IDS = [907, 12, 455, 3, 88, 61, 2000, 5, 314, 77, 150, 9]  # not positions, not sorted
SPLIT = [3, 1, 5, 0, 3]  # objects per update: uneven, one update without objects


def _session():
    """Relations point both forwards and backwards, subject != object order, 3 per object."""
    rng = np.random.default_rng(7)
    updates, seen, k = [], [], 0
    for step, n in enumerate(SPLIT):
        ids = IDS[k:k + n]
        k += n
        objs = [SceneObject(i, FINE_CLASSES[(i * 7) % len(FINE_CLASSES)], Box(rng.random(3), rng.random(3) + 0.1, 0.3))
                for i in ids]
        rels = []
        for i in ids:
            for j in seen[-3:] + [x for x in ids if x != i][:1]:
                # subject and object in an order that is not id order
                rels.append(Relation(i, int(rng.integers(NUM_PREDICATES)), j) if (i + j) % 2
                            else Relation(j, int(rng.integers(NUM_PREDICATES)), i))
        updates.append(IncrementalUpdate("s", step, objs, rels))
        seen += ids
    return updates


def _snapshot(us):
    return [([(o.id, o.cls) for o in u.new_objects], [(r.subject, r.predicate, r.object) for r in u.new_relations])
            for u in us]


def test_fixture_is_irregular():
    us = _session()
    assert sum(len(u.new_objects) for u in us) == 12
    n_edges = [len(u.new_relations) for u in us]
    assert len(set(n_edges)) > 2 and sum(n_edges) == 38


@pytest.mark.parametrize("rate", [0.05, 0.1, 0.25, 0.29, 0.5, 1.0])
def test_missing_edge_removes_exactly_the_listed_edges(rate):
    us = _session()
    before = _snapshot(us)
    n = sum(len(u.new_relations) for u in us)
    res = apply_noise(us, NoiseConfig("missing_edge", rate, seed=5))
    k = math.floor(rate * n + 1e-9)
    assert (res.n_items, res.n_corrupted, len(res.removed_edges)) == (n, k, k)
    gone = set(res.removed_edges)
    for i, (u, (_, rels)) in enumerate(zip(res.updates, before)):
        expected = [r for j, r in enumerate(rels) if (i, j) not in gone]
        assert [(r.subject, r.predicate, r.object) for r in u.new_relations] == expected
    assert sum(len(u.new_relations) for u in res.updates) == n - k
    assert _snapshot(us) == before  # input untouched


@pytest.mark.parametrize("rate", [0.1, 0.3, 1.0])
def test_edge_predicate_changes_only_the_predicate(rate):
    us = _session()
    before = _snapshot(us)
    res = apply_noise(us, NoiseConfig("edge_predicate", rate, seed=2))
    n = sum(len(rels) for _, rels in before)
    assert res.n_corrupted == len(res.changed_edges) == math.floor(rate * n + 1e-9)
    changed = {(i, j): (old, new) for i, j, old, new in res.changed_edges}
    for i, (u, (_, rels)) in enumerate(zip(res.updates, before)):
        assert len(u.new_relations) == len(rels)
        for j, (r, (s, p, o)) in enumerate(zip(u.new_relations, rels)):
            assert (r.subject, r.object) == (s, o)  # direction kept
            if (i, j) in changed:
                assert changed[(i, j)][0] == p and r.predicate == changed[(i, j)][1] != p
            else:
                assert r.predicate == p


def test_edge_predicate_draws_every_other_predicate():
    """All 14 wrong predicates, 0 and 14 included, are drawn (300 edges of predicate 5)."""
    objs = [SceneObject(i, "chair", Box(np.zeros(3), np.ones(3), 0.0)) for i in range(301)]
    rels = [Relation(i, 5, i + 1) for i in range(300)]
    res = apply_noise([IncrementalUpdate("s", 0, objs, rels)], NoiseConfig("edge_predicate", 1.0, seed=0))
    drawn = {r.predicate for r in res.updates[0].new_relations}
    assert drawn == set(range(NUM_PREDICATES)) - {5}


@pytest.mark.parametrize("rate", [0.1, 0.25, 0.5])
def test_missing_node_removes_nodes_and_every_incident_edge(rate):
    us = _session()
    before = _snapshot(us)
    res = apply_noise(us, NoiseConfig("missing_node", rate, seed=4))
    k = math.floor(rate * 12 + 1e-9)
    assert res.n_corrupted == len(res.removed_nodes) == k and res.removed_nodes <= set(IDS)
    gone = res.removed_nodes
    for u, (objs, rels) in zip(res.updates, before):
        assert [(o.id, o.cls) for o in u.new_objects] == [x for x in objs if x[0] not in gone]
        naive = [r for r in rels if r[0] not in gone and r[2] not in gone]
        assert [(r.subject, r.predicate, r.object) for r in u.new_relations] == naive
    # the fixture has edges whose *object* (not only subject) is a removed node
    assert any(r[2] in gone and r[0] not in gone for _, rels in before for r in rels)


def test_node_label_relabels_by_id_with_two_classes():
    us = _session()
    classes = ("chair", "table")
    for u in us:
        for o in u.new_objects:
            o.cls = "chair" if o.id % 2 else "table"
    res = apply_noise(us, NoiseConfig("node_label", 0.5, seed=1), classes=classes)
    assert len(res.relabelled) == 6 and set(res.relabelled) <= set(IDS)
    for u in res.updates:
        for o in u.new_objects:
            true = "chair" if o.id % 2 else "table"
            if o.id in res.relabelled:
                assert res.relabelled[o.id] == (true, o.cls) and o.cls != true
            else:
                assert o.cls == true


def test_same_seed_same_draws_other_seed_other_draws():
    us = _session()
    a = apply_noise(us, NoiseConfig("missing_edge", 0.5, seed=11))
    b = apply_noise(us, NoiseConfig("missing_edge", 0.5, seed=11))
    c = apply_noise(us, NoiseConfig("missing_edge", 0.5, seed=12))
    assert a.removed_edges == b.removed_edges and a.removed_edges != c.removed_edges
    assert len(c.removed_edges) == len(a.removed_edges) == 19
