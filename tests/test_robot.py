"""Tests of the robot: zero-noise equality with the ground-truth sequence, noise statistics,
timing (walking and stress), relation scopes, seeding and config checks."""

import math

import numpy as np
import pytest

from inc3d.datasets.fake import fake_scene
from inc3d.datasets.sequences import build_sequence, plan_sequence
from inc3d.graph import Box, Relation, Scene, SceneObject
from teleop_sim.robot import PerceptionNoise, Robot, RobotConfig, perceive


@pytest.fixture(scope="module")
def world():
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_split

    db = build_asset_database(0, per_class=1)
    rooms = generate_split("livingroom", "test", 3, 0, db) + generate_split("bedroom", "test", 2, 0, db)
    return db, rooms


def test_zero_noise_updates_equal_ground_truth_sequence(world):
    db, rooms = world
    for room in rooms:
        gt = build_sequence(room)
        sent = Robot(room, db, PerceptionNoise.none(), RobotConfig(send_asset_ids=True), seed=3).updates()
        assert len(sent) == len(gt) >= 2
        for g, s in zip(gt, sent):
            assert s.update.to_dict() == g.to_dict()
        # without asset ids (the default) everything else is still equal
        plain = Robot(room, db, PerceptionNoise.none(), seed=3).updates()
        for g, s in zip(gt, plain):
            assert all(o.asset_id is None for o in s.update.new_objects)
            assert s.update.new_relations == g.new_relations


def test_seen_scope_is_causal_and_follows_the_retention_rule(world):
    db, rooms = world
    room = rooms[0]
    robot = Robot(room, db, PerceptionNoise.none(), RobotConfig(relation_scope="seen"))
    plan = robot.plan
    seen: set[int] = set()
    for s in robot.updates():
        new = s.update.new_ids()
        seen |= new
        for r in s.update.new_relations:
            assert r.subject in seen and r.object in seen and (r.subject in new or r.object in new)
            cs, co = plan.cluster_of(r.subject), plan.cluster_of(r.object)
            assert cs == co or plan.adjacency[cs, co]
    gt = Robot(room, db, PerceptionNoise.none(), RobotConfig(relation_scope="ground_truth")).updates()
    assert [u.update.new_relations for u in gt] == [u.new_relations for u in build_sequence(room)]


def test_noise_statistics_match_the_config():
    scene = fake_scene(seed=1, n_objects=60, feature_dim=16)
    objs = scene.objects * 50
    noise = PerceptionNoise(position_sigma_m=0.04, size_sigma_rel=0.05, yaw_sigma_deg=5.0, descriptor_sigma=0.02)
    est = perceive(objs, noise, np.random.default_rng(0))
    dc = np.stack([e.box.centre - o.box.centre for e, o in zip(est, objs)])
    ds = np.stack([e.box.size / o.box.size - 1 for e, o in zip(est, objs)])
    dy = np.array([math.remainder(e.box.yaw - o.box.yaw, 2 * math.pi) for e, o in zip(est, objs)])
    df = np.stack([e.shape_feature - o.shape_feature for e, o in zip(est, objs)])
    assert abs(dc.std() - 0.04) < 0.002 and abs(dc.mean()) < 0.002
    assert abs(ds.std() - 0.05) < 0.003
    assert abs(np.degrees(dy).std() - 5.0) < 0.25
    assert abs(df.std() - 0.02) < 0.001
    assert all(-math.pi <= e.box.yaw < math.pi for e in est)


def _line_scene():
    # three well separated single-object clusters on a line: x = 0, 4, 10 m
    objs = [SceneObject(i, "chair", Box([x, 0, 0.4], [0.5, 0.5, 0.8], 0.0)) for i, x in enumerate((0.0, 4.0, 10.0))]
    return Scene("line", "unknown", objs, [Relation(0, 4, 1)], [-1, -1, 11, 1])


def test_walking_timing_and_stress_mode():
    scene = _line_scene()
    plan = plan_sequence(scene)
    centres = plan.cluster_centres[plan.order]
    dist = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(centres, axis=0), axis=1))])
    r = Robot(scene, None, PerceptionNoise.none(), RobotConfig(speed_mps=2.0, processing_delay_ms=100,
                                                               start_time_ns=1_000), plan=plan)
    expected = 1_000 + np.round(dist / 2.0 * 1e9 + 1e8).astype(np.int64)
    np.testing.assert_array_equal(r.send_times_ns(), expected)
    assert sorted(np.round(dist, 6).tolist())[-1] == 10.0  # entry at an end of the line, walks 10 m
    s = Robot(scene, None, PerceptionNoise.none(), RobotConfig(stress_rate_hz=30.0), plan=plan)
    np.testing.assert_array_equal(s.send_times_ns(), [0, 33_333_333, 66_666_667])
    assert [u.sequence for u in s.updates()] == [0, 1, 2]


def test_same_seed_same_estimates():
    scene = fake_scene(seed=2, n_objects=12, feature_dim=8)
    a = Robot(scene, seed=5).updates()
    b = Robot(scene, seed=5).updates()
    c = Robot(scene, seed=6).updates()
    assert [u.update.to_dict() for u in a] == [u.update.to_dict() for u in b]
    assert [u.update.to_dict() for u in a] != [u.update.to_dict() for u in c]


def test_config_errors_name_what_arrived():
    with pytest.raises(ValueError, match="position_sigma_m must be a finite number >= 0, got -0.1"):
        PerceptionNoise(position_sigma_m=-0.1)
    with pytest.raises(ValueError, match="speed_mps must be a finite number > 0, got 0"):
        RobotConfig(speed_mps=0)
    with pytest.raises(ValueError, match="relation_scope must be one of: room, seen, ground_truth; got 'all'"):
        RobotConfig(relation_scope="all")


def _reference_relations(objects, assets, config):
    """derive_relations as first written: every pair's footprint gap (candidate_pairs), every
    spatial test from scratch. The robot's rules skip far pairs and reuse overlap tests."""
    from teleop_sim.world.relations import (P, _orient, candidate_pairs, comparison_predicate, is_symmetric,
                                            spatial_predicate)

    pairs, gaps = candidate_pairs(objects, config)
    out = set()
    for i, j in pairs:
        name = spatial_predicate(objects[i], objects[j], config, gap=float(gaps[i, j]))
        if name is not None:
            out.add(Relation(objects[i].id, P[name], objects[j].id))
    unordered = {_orient(objects, i, j) for i, j in pairs}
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


def test_relation_rules_on_perceived_objects_equal_the_full_computation(world):
    from teleop_sim.world.relations import RelationConfig, derive_relations

    db, rooms = world
    configs = (RelationConfig(), RelationConfig(overlap_min=0.0),
               RelationConfig(neighbours=1, neighbourhood_radius=0.5), RelationConfig(neighbourhood_radius=0.0))
    for k, room in enumerate(rooms):
        est = perceive(sorted(room.objects, key=lambda o: o.id), PerceptionNoise(position_sigma_m=0.2),
                       np.random.default_rng(k))
        for objs in (room.objects, est, est[:3]):
            for cfg in configs:
                assert derive_relations(objs, db, cfg) == _reference_relations(objs, db, cfg)


def test_planner_clusters_equal_dbscan():
    """plan_sequence clusters with min_samples = 1 through the k-d tree directly; the labels must
    be DBSCAN's (after the planner's renumbering), ties at exactly eps included."""
    from sklearn.cluster import DBSCAN

    from inc3d.datasets.sequences import SequenceConfig, _cluster_objects

    rng = np.random.default_rng(0)
    for trial in range(200):
        n = int(rng.integers(1, 40))
        c = rng.integers(0, 6, (n, 2)).astype(float) if trial % 2 else rng.uniform(0, 8, (n, 2))
        for eps in (0.5, 1.0, 2.0):
            raw = DBSCAN(eps=eps, min_samples=1, algorithm="kd_tree").fit(c).labels_
            first = {}
            expected = [first.setdefault(int(v), len(first)) for v in raw]
            assert _cluster_objects(c, SequenceConfig(eps=eps)).tolist() == expected


def test_batched_footprint_gaps_are_bit_identical():
    from teleop_sim.world.layouts.geometry import footprint_gap
    from teleop_sim.world.relations import _footprint_gaps

    rng = np.random.default_rng(1)
    quads = np.stack([Box(rng.uniform(-5, 5, 3) * 10.0 ** rng.integers(0, 3), rng.uniform(0.05, 3, 3),
                          rng.choice([0.0, math.pi / 2, rng.uniform(-4, 4)])).footprint() for _ in range(3000)])
    for other in (quads[rng.permutation(len(quads))],  # mostly apart
                  quads + rng.choice([0.0, 0.5, 1e-9], (len(quads), 1, 2)) * rng.normal(size=(len(quads), 1, 2)),
                  quads):  # overlapping, touching, identical
        ref = np.array([footprint_gap(p, q) for p, q in zip(quads, other)])
        assert np.array_equal(_footprint_gaps(quads, other).view(np.int64), ref.view(np.int64))


def test_perception_noise_defaults_match_the_training_augmentation():
    """The checkpoints are trained on inc3d.train.augment's noise; the recorder's defaults equal it."""
    from inc3d.train.augment import InputNoiseConfig

    robot, train = PerceptionNoise(), InputNoiseConfig()
    assert (robot.position_sigma_m, robot.size_sigma_rel, robot.yaw_sigma_deg, robot.descriptor_sigma) == \
        (train.position_sigma, train.size_sigma, train.yaw_sigma_deg, train.descriptor_sigma)
