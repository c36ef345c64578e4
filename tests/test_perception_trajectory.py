"""Stops of the rendered robot's walk: far-side stops around large clusters (trajectory.plan_stops)."""

import math

import numpy as np
import pytest

from inc3d.datasets.sequences import plan_sequence
from perception_fixtures import obj, room
from teleop_sim.perception import PerceptionConfig
from teleop_sim.perception.trajectory import _footprint_clearance, plan_stops, plan_viewpoints

WALLS = np.array([-4.0, -4.0, 4.0, 4.0])
ARGS = (1.0, 0.35, 0.25, 1.3)  # standoff, wall clearance, object clearance, camera height (m)


def _dining():
    """A 1.6 x 0.9 m table with four chairs around it (one cluster, radius > 1 m) and a small
    cabinet far away (a cluster of its own, radius < 1 m)."""
    objs = [obj(1, "dining_table", [0.0, 0.0, 0.375], [1.6, 0.9, 0.75]),
            obj(2, "dining_chair", [-0.4, 0.7, 0.45], [0.45, 0.45, 0.9]),
            obj(3, "dining_chair", [0.4, 0.7, 0.45], [0.45, 0.45, 0.9]),
            obj(4, "dining_chair", [-0.4, -0.7, 0.45], [0.45, 0.45, 0.9]),
            obj(5, "dining_chair", [0.4, -0.7, 0.45], [0.45, 0.45, 0.9]),
            obj(6, "cabinet", [3.2, 3.2, 0.5], [0.5, 0.5, 1.0])]
    return room(objs, floor=tuple(WALLS))


def _radius(scene, plan, c):
    objs = scene.object_by_id()
    corners = np.concatenate([objs[i].box.footprint() for i in plan.clusters[c]])
    return float(np.max(np.linalg.norm(corners - plan.cluster_centres[c], axis=1)))


def test_large_cluster_gets_a_free_far_side_stop_and_small_one_does_not():
    scene = _dining()
    plan = plan_sequence(scene)
    stops, cluster = plan_stops(scene, plan, WALLS, *ARGS, far_side_min_radius_m=1.0)
    for c in plan.order:
        mine = stops[cluster == c]
        r = _radius(scene, plan, int(c))
        assert len(mine) == (2 if r >= 1.0 else 1)
        if len(mine) == 2:
            centre = plan.cluster_centres[int(c)]
            a = [math.atan2(p[1] - centre[1], p[0] - centre[0]) for p in mine]
            sep = abs((a[1] - a[0] + math.pi) % (2 * math.pi) - math.pi)
            assert sep >= math.radians(90) - 1e-9
    assert any(_radius(scene, plan, int(c)) >= 1.0 for c in plan.order)
    # every stop is free of the walls and of the footprints
    assert np.all(_footprint_clearance(stops, scene, 1.3) >= 0.25 - 1e-9)
    assert np.all((stops >= WALLS[:2] + 0.35 - 1e-9) & (stops <= WALLS[2:] - 0.35 + 1e-9))
    # stops follow the plan order, a cluster's stops next to each other
    assert list(dict.fromkeys(cluster.tolist())) == [int(c) for c in plan.order]


def test_without_far_side_stops_it_is_one_viewpoint_per_cluster_and_deterministic():
    scene = _dining()
    plan = plan_sequence(scene)
    one, cluster = plan_stops(scene, plan, WALLS, *ARGS, far_side_min_radius_m=None)
    assert cluster.tolist() == [int(c) for c in plan.order]
    np.testing.assert_array_equal(one, plan_viewpoints(scene, plan, WALLS, *ARGS))
    a = plan_stops(scene, plan, WALLS, *ARGS, far_side_min_radius_m=0.0)
    b = plan_stops(scene, plan, WALLS, *ARGS, far_side_min_radius_m=0.0)
    np.testing.assert_array_equal(a[0], b[0])
    # radius >= 0 always: every cluster may get a far side (the corner cabinet has no free one 90 deg away)
    assert len(plan.order) < len(a[0]) <= 2 * len(plan.order)
    # an unreachable separation adds no stop
    c = plan_stops(scene, plan, WALLS, *ARGS, far_side_min_radius_m=0.0, far_side_min_separation_deg=180.0)
    assert len(c[0]) <= len(a[0])


def test_far_side_config_checks():
    with pytest.raises(ValueError, match="far_side_min_radius_m must be >= 0"):
        PerceptionConfig(far_side_min_radius_m=-1.0)
    with pytest.raises(ValueError, match="far_side_min_objects must be an integer >= 1"):
        PerceptionConfig(far_side_min_objects=0)
    with pytest.raises(ValueError, match="far_side_min_separation_deg must be <= 180"):
        PerceptionConfig(far_side_min_separation_deg=200.0)
    cfg = PerceptionConfig(far_side_min_radius_m=None)
    assert PerceptionConfig.from_dict(cfg.to_dict()) == cfg


def test_far_side_needs_enough_standing_objects():
    scene = _dining()
    plan = plan_sequence(scene)
    five, _ = plan_stops(scene, plan, WALLS, *ARGS, far_side_min_radius_m=1.0, far_side_min_objects=5)
    six, cluster = plan_stops(scene, plan, WALLS, *ARGS, far_side_min_radius_m=1.0, far_side_min_objects=6)
    assert len(five) == len(plan.order) + 1  # the table and its four chairs: 5 standing objects
    assert cluster.tolist() == [int(c) for c in plan.order]
    np.testing.assert_array_equal(six, plan_viewpoints(scene, plan, WALLS, *ARGS))
