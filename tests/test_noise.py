import math

import numpy as np
import pytest

from inc3d.graph import Box, IncrementalUpdate, Relation, SceneObject
from inc3d.noise import NOISE_TYPES, NoiseConfig, apply_noise, corrupted_count
from inc3d.vocab import FINE_CLASSES


def _session(n_steps=5, per_step=4, seed=0):
    """A hand-made session: per_step new objects per step, chained and cross-step edges."""
    rng = np.random.default_rng(seed)
    updates, next_id, prev = [], 0, []
    for step in range(n_steps):
        objs = [SceneObject(next_id + k, FINE_CLASSES[int(rng.integers(len(FINE_CLASSES)))],
                            Box(rng.random(3), rng.random(3) + 0.1, 0.0)) for k in range(per_step)]
        ids = [o.id for o in objs]
        rels = [Relation(a, int(rng.integers(15)), b) for a, b in zip(ids, ids[1:])]
        rels += [Relation(ids[0], int(rng.integers(15)), p) for p in prev[:2]]
        updates.append(IncrementalUpdate("s", step, objs, rels))
        next_id += per_step
        prev = ids
    return updates


def _n_edges(us):
    return sum(len(u.new_relations) for u in us)


@pytest.mark.parametrize("rate", [0.02, 0.05, 0.1, 0.2, 0.3, 0.29, 1.0])
def test_node_label_exact_count_and_never_true(rate):
    us = _session()
    res = apply_noise(us, NoiseConfig("node_label", rate, seed=3))
    changed = [(a.cls, b.cls) for u, v in zip(us, res.updates) for a, b in zip(u.new_objects, v.new_objects)
               if a.cls != b.cls]
    assert res.n_items == 20 and res.n_corrupted == corrupted_count(rate, 20) == math.floor(rate * 20 + 1e-9)
    assert len(changed) == len(res.relabelled) == res.n_corrupted  # a drawn label is never the true one
    assert all(t != d for t, d in res.relabelled.values())


def test_counts_are_pinned():
    us = _session()  # 20 nodes, 15 + 8 = 23 edges
    assert _n_edges(us) == 23
    assert apply_noise(us, NoiseConfig("node_label", 0.3)).n_corrupted == 6
    assert apply_noise(us, NoiseConfig("edge_predicate", 0.3)).n_corrupted == 6  # floor(6.9)
    assert corrupted_count(0.29, 100) == 29 and corrupted_count(0.1, 9) == 0


@pytest.mark.parametrize("rate", [0.05, 0.1, 0.2, 0.3, 1.0])
def test_edge_predicate_exact_and_never_true(rate):
    us = _session(seed=1)
    res = apply_noise(us, NoiseConfig("edge_predicate", rate, seed=7))
    diff = sum(a.predicate != b.predicate for u, v in zip(us, res.updates)
               for a, b in zip(u.new_relations, v.new_relations))
    assert diff == len(res.changed_edges) == math.floor(rate * 23 + 1e-9)
    assert all(t != d for _, _, t, d in res.changed_edges)


def test_alg3_and_alg4_never_draw_the_true_label_over_many_draws():
    obj = SceneObject(0, "chair", Box([0, 0, 0], [1, 1, 1]))
    us = [IncrementalUpdate("s", 0, [obj, SceneObject(1, "sofa", Box([1, 0, 0], [1, 1, 1]))],
                            [Relation(0, 4, 1)])]
    for seed in range(200):
        r = apply_noise(us, NoiseConfig("node_label", 1.0, seed))
        assert r.updates[0].new_objects[0].cls != "chair" and r.updates[0].new_objects[1].cls != "sofa"
        e = apply_noise(us, NoiseConfig("edge_predicate", 1.0, seed))
        assert e.updates[0].new_relations[0].predicate != 4
    with pytest.raises(ValueError, match="at least 2 classes"):
        apply_noise(us, NoiseConfig("node_label", 1.0), classes=["chair"])


def test_missing_edges_exact():
    us = _session(seed=2)
    res = apply_noise(us, NoiseConfig("missing_edge", 0.2, seed=1))
    assert _n_edges(us) - _n_edges(res.updates) == math.floor(0.2 * 23) == len(res.removed_edges)
    assert [len(u.new_objects) for u in res.updates] == [4] * 5


def test_missing_nodes_remove_incident_edges_everywhere():
    us = _session(seed=4)
    res = apply_noise(us, NoiseConfig("missing_node", 0.3, seed=2))
    assert len(res.removed_nodes) == 6
    left = {o.id for u in res.updates for o in u.new_objects}
    assert len(left) == 14 and not left & res.removed_nodes
    for u in res.updates:
        for r in u.new_relations:
            assert r.subject in left and r.object in left
    expected = sum(1 for u in us for r in u.new_relations
                   if r.subject not in res.removed_nodes and r.object not in res.removed_nodes)
    assert _n_edges(res.updates) == expected


def test_seeded_input_untouched_and_zero_rate():
    us = _session()
    before = [u.to_dict() for u in us]
    a = apply_noise(us, "node_label", rate=0.2, seed=9)
    b = apply_noise(us, "node_label", rate=0.2, seed=9)
    c = apply_noise(us, "node_label", rate=0.2, seed=10)
    assert [u.to_dict() for u in a.updates] == [u.to_dict() for u in b.updates]
    assert [u.to_dict() for u in a.updates] != [u.to_dict() for u in c.updates]
    assert [u.to_dict() for u in us] == before
    for kind in NOISE_TYPES:
        assert [u.to_dict() for u in apply_noise(us, NoiseConfig(kind, 0.0)).updates] == before


def test_config_errors_say_what_arrived():
    with pytest.raises(ValueError, match="unknown noise kind 'labels'; expected one of: none, node_label"):
        NoiseConfig("labels", 0.1)
    with pytest.raises(ValueError, match=r"noise rate must be in \[0, 1\], got 1.5"):
        NoiseConfig("missing_node", 1.5)
    assert NoiseConfig("missing_node", 0.1).label == "missing_node-0.10"
    assert NoiseConfig().label == "none"
