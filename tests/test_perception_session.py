"""The whole rendered robot on small hand-made rooms."""

import math

import numpy as np
import pytest

from perception_fixtures import box_assets, obj, room
from teleop_sim.perception import PerceptionConfig, perceive_session
from teleop_sim.perception.pose import drifted_poses
from teleop_sim.robot import RobotConfig

#: Small images keep these tests fast; the pipeline is the same at any resolution.
SMALL = dict(visibility_samples=64, estimation_width=80, estimation_height=60, stream_width=160, stream_height=120,
             min_instance_pixels=10)
FAST = dict(stream_keyframe_interval_s=0.0, **SMALL)


def _room():
    return room([obj(11, "cabinet", [-2.2, 1.6, 0.5], [0.5, 1.2, 1.0], yaw=0.0),
                 obj(4, "sofa", [1.9, -1.5, 0.4], [0.9, 1.8, 0.8], yaw=math.pi / 2),
                 obj(7, "nightstand", [-2.1, -1.8, 0.3], [0.45, 0.5, 0.6], yaw=0.2),
                 obj(2, "chair", [2.0, 1.7, 0.45], [0.5, 0.5, 0.9], yaw=-2.0)], floor=(-3.0, -2.5, 3.0, 2.5))


def _summary(s):
    ups = [(u.sequence, u.send_time_ns, [o.to_dict() for o in u.update.new_objects],
            [r.to_list() for r in u.update.new_relations]) for u in s.updates]
    return (ups, [d.to_dict() for d in s.diagnostics], [f.__dict__ for f in s.frames], s.counters,
            {k: v.tolist() for k, v in s.stream_frame_bytes.items()}, s.stream_frame_times_ns.tolist(), s.warnings)


def test_session_emits_each_object_once_with_robot_ids_and_causal_edges():
    rc = RobotConfig(processing_delay_ms=40.0, start_time_ns=1_000_000)
    s = perceive_session(_room(), box_assets(), PerceptionConfig(**FAST), seed=5, robot_config=rc)
    ids = [o.id for u in s.updates for o in u.update.new_objects]
    assert ids == list(range(len(ids))) and len(ids) >= 3
    assert [d.node_id for d in s.diagnostics] == ids
    assert [u.sequence for u in s.updates] == [u.update.step for u in s.updates] == list(range(len(s.updates)))
    for u in s.updates:
        new = {o.id for o in u.update.new_objects}
        assert all(o.asset_id is None for o in u.update.new_objects)
        assert all(r.subject in new or r.object in new for r in u.update.new_relations)
        d = next(d for d in s.diagnostics if d.node_id in new)
        assert u.send_time_ns == s.frames[d.emit_frame].time_ns + 40_000_000 == d.emit_time_ns
    true_ids = [d.true_id for d in s.diagnostics if d.true_id is not None]
    assert len(true_ids) == len(set(true_ids)) and set(true_ids) <= {11, 4, 7, 2}
    assert s.counters["nodes_emitted"] == len(ids)
    assert s.counters["objects_missed"] == 4 - len(true_ids)
    assert s.stream_frame_bytes == {} and s.sample_frame["colour"].shape == (120, 160, 3)


def test_same_seed_same_session_other_seed_differs():
    cfg = PerceptionConfig(**FAST)
    a = perceive_session(_room(), box_assets(), cfg, seed=3)
    b = perceive_session(_room(), box_assets(), cfg, seed=3)
    c = perceive_session(_room(), box_assets(), cfg, seed=4)
    assert repr(_summary(a)) == repr(_summary(b))
    assert np.array_equal(a.sample_frame["depth"], b.sample_frame["depth"], equal_nan=True)
    assert repr(_summary(a)) != repr(_summary(c))


def test_zero_drift_is_the_perfect_pose_and_drift_grows_with_distance():
    s = perceive_session(_room(), box_assets(), PerceptionConfig.ideal(**FAST), seed=1)
    assert all(f.true_pose == f.est_pose for f in s.frames)
    true = np.array([[0.1 * k, 0.0, 0.0] for k in range(201)])
    est = drifted_poses(true, true[:, 0], 0.0, 0.0, np.random.default_rng(0))
    assert np.array_equal(est, true)
    errs = []
    for seed in range(40):
        est = drifted_poses(true, true[:, 0], 0.01, math.radians(0.5), np.random.default_rng(seed))
        assert np.array_equal(est[0], true[0])
        errs.append(np.linalg.norm(est[:, :2] - true[:, :2], axis=1))
    errs = np.mean(errs, axis=0)
    assert errs[20] < errs[100] < errs[200] and 0.005 < errs[200] < 0.5


def test_fully_occluded_object_is_never_emitted():
    # a small box inside a closed bigger one: no ray ever reaches it
    scene = room([obj(1, "cabinet", [0.0, 0.0, 0.6], [1.2, 1.2, 1.2]), obj(2, "nightstand", [0.0, 0.0, 0.3],
                                                                            [0.3, 0.3, 0.3])], floor=(-3, -3, 3, 3))
    s = perceive_session(scene, box_assets(), PerceptionConfig.ideal(confirm_min_frames=2, **FAST), seed=0)
    assert [d.majority_true_id for d in s.diagnostics] == [1]
    assert s.counters["objects_missed"] == 1


def test_camera_inside_an_object_is_skipped_and_counted():
    # a tall partition across the room between two objects: the walk crosses it
    scene = room([obj(1, "cabinet", [-2.2, 0.0, 0.4], [0.5, 0.8, 0.8]), obj(2, "sofa", [2.2, 0.0, 0.4],
                  [0.8, 1.6, 0.8]), obj(3, "cabinet", [0.0, 0.0, 1.0], [0.3, 4.9, 2.0])], floor=(-3, -2.5, 3, 2.5))
    s = perceive_session(scene, box_assets(), PerceptionConfig.ideal(**FAST), seed=0)
    skipped = [f for f in s.frames if f.skipped == "camera_inside_object"]
    assert len(skipped) == s.counters["frames_skipped_inside_object"] > 0
    assert s.counters["frames_rendered"] + len(skipped) == len(s.frames)


def test_nothing_confirmed_gives_an_empty_session_and_a_warning():
    cfg = PerceptionConfig(confirm_min_frames=10 ** 6, confirm_min_points=10 ** 9, **FAST)
    s = perceive_session(_room(), box_assets(), cfg, seed=0)
    assert s.updates == [] and s.diagnostics == []
    assert any("no node was confirmed" in w for w in s.warnings)
    empty = perceive_session(room([]), box_assets(), cfg, seed=0)
    assert empty.updates == [] and any("no objects" in w for w in empty.warnings)


def test_streams_are_measured_on_keyframes_and_held():
    cfg = PerceptionConfig(stream_keyframe_interval_s=4.0, **SMALL)
    s = perceive_session(_room(), box_assets(), cfg, seed=0)
    times = s.stream_frame_times_ns
    assert times.dtype == np.int64 and np.all(np.diff(times) > 0)
    assert len(times) == math.ceil(s.duration_ns * 30 / 1e9)
    assert set(s.stream_frame_bytes) == {"rgbd_raw", "rgbd_compressed", "pointcloud"}
    assert np.all(s.stream_frame_bytes["rgbd_raw"] == 160 * 120 * 5)
    comp = s.stream_frame_bytes["rgbd_compressed"]
    assert comp.shape == times.shape and np.all(comp > 0) and np.all(comp < 160 * 120 * 5)
    assert len(np.unique(comp)) <= s.counters["stream_keyframes"]
    assert np.all(s.stream_frame_bytes["pointcloud"] % 16 == 0)


def test_config_checks_name_the_field():
    with pytest.raises(ValueError, match="frame_rate_hz must be > 0"):
        PerceptionConfig(frame_rate_hz=0)
    with pytest.raises(ValueError, match="unknown sensor 'kinect'"):
        PerceptionConfig(sensor="kinect")
    with pytest.raises(ValueError, match="min_range_m must be < max_range_m"):
        PerceptionConfig(min_range_m=5.0)
    with pytest.raises(ValueError, match="unknown class 'chiar'"):
        PerceptionConfig(confusion_groups=(("chair", "chiar"),))
    cfg = PerceptionConfig(frame_rate_hz=3.0)
    assert PerceptionConfig.from_dict(cfg.to_dict()) == cfg
