"""A hand-made stand-in of :mod:`teleop_sim.perception` for tests of the wiring around it.

It has the pipeline's interface: the real result types (``NodeDiagnostic``, ``FrameRecord``,
``PerceivedSession``, ``GeometryError``, imported from the pipeline so the fake cannot drift from
them), its own ``PerceptionConfig`` (the fake's knobs) and ``perceive_session``, which builds a session whose perception outcome is
known exactly: the oracle robot's updates with the node ids renumbered by a seeded shuffle (robot
ids are never the truth ids), one true object dropped (a miss), one false-positive node and one
duplicate of an already emitted object added, so pairing tests can count each kind exactly.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace

import numpy as np

from inc3d.graph import Box, IncrementalUpdate, Relation, SceneObject
from teleop_sim.perception.geometry import GeometryError  # noqa: F401 - part of the interface the fake stands in for
from teleop_sim.perception.session import FrameRecord, NodeDiagnostic, PerceivedSession
from teleop_sim.robot import PerceptionNoise, Robot, SentUpdate


@dataclass
class PerceptionConfig:
    """Knobs of the fake (the real config has many more)."""

    stream_rate_hz: float = 10.0  # stream frames per second
    drop_objects: int = 1  # true objects never emitted (misses)
    false_nodes: int = 1  # nodes that come from no true object
    duplicate_nodes: int = 1  # second nodes of an already emitted true object
    confirm_nothing: bool = False  # nothing is ever confirmed: an empty session

    def __post_init__(self):
        if self.stream_rate_hz <= 0:
            raise ValueError(f"stream_rate_hz must be > 0, got {self.stream_rate_hz}")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def perceive_session(scene, assets, config=None, seed=0, robot_config=None, sequence_config=None, plan=None,
                     relation_config=None) -> PerceivedSession:
    config = config or PerceptionConfig()
    rng = np.random.default_rng(seed)
    robot = Robot(scene, assets, PerceptionNoise.none(), robot_config, sequence_config, seed=seed, plan=plan,
                  relation_config=relation_config)
    sent = robot.updates()
    truth = {o.id: o for o in scene.objects}
    ids = sorted(truth)
    dropped = set(ids[:config.drop_objects])
    robot_ids = rng.permutation(np.arange(100, 100 + len(ids) + 10)).tolist()
    to_robot = dict(zip(ids, robot_ids))
    extra = iter(robot_ids[len(ids):])
    updates, diags = [], []
    n_false = n_dup = 0
    for s in sent:
        if config.confirm_nothing:
            break
        objs = [replace(o, id=to_robot[o.id]) for o in s.update.new_objects if o.id not in dropped]
        for o in objs:
            t = next(i for i, r in to_robot.items() if r == o.id)
            vis = round(0.15 + 0.8 * (t % 5) / 4, 4)
            diags.append(NodeDiagnostic(o.id, t, truth[t].cls, o.cls, vis, 3 + t % 4, 500 + 10 * t, s.sequence * 4,
                                        s.send_time_ns))
        if objs and n_dup < config.duplicate_nodes:
            src = objs[0]
            dup = replace(src, id=next(extra), box=Box(src.box.centre + 0.3, src.box.size, src.box.yaw))
            t = diags[-len(objs)].true_id
            diags.append(NodeDiagnostic(dup.id, t, truth[t].cls, dup.cls, 0.1, 1, 40, s.sequence * 4,
                                        s.send_time_ns + 1))
            objs.append(dup)
            n_dup += 1
        elif objs and n_false < config.false_nodes:
            fp = SceneObject(next(extra), "stool", Box([9.0, 9.0, 0.25], [0.4, 0.4, 0.5], 0.0),
                             np.zeros_like(objs[0].shape_feature) if objs[0].shape_feature is not None else None)
            diags.append(NodeDiagnostic(fp.id, None, None, fp.cls, 0.0, 2, 30, s.sequence * 4, s.send_time_ns))
            objs.append(fp)
            n_false += 1
        keep = {o.id for o in objs}
        rels = [Relation(to_robot[r.subject], r.predicate, to_robot[r.object]) for r in s.update.new_relations
                if r.subject not in dropped and r.object not in dropped]
        rels = [r for r in rels if r.subject in keep and r.object in keep]
        updates.append(SentUpdate(IncrementalUpdate(s.update.scene_id, len(updates), objs, rels), s.send_time_ns,
                                  len(updates)))
    end = max((s.send_time_ns for s in sent), default=0)
    times = np.arange(0, end + 1, int(1e9 / config.stream_rate_hz), dtype=np.int64)
    f = times.size
    stream_bytes = {"rgbd_raw": np.full(f, 160 * 120 * 5, np.int64),
                    "rgbd_compressed": 9000 + (np.arange(f, dtype=np.int64) * 37) % 1500,
                    "pointcloud": 12000 + (np.arange(f, dtype=np.int64) * 53) % 900}
    frames = [FrameRecord(i, int(t), (0.01 * i, 0.0, 0.0), (0.01 * i + 0.001 * i, 0.0005 * i, 0.0002 * i),
                          "inside object" if i == 2 else None) for i, t in enumerate(times.tolist())]
    yy, xx = np.mgrid[0:12, 0:16]
    depth = (1.0 + 0.05 * xx + 0.02 * yy).astype(np.float32)
    depth[0, 0] = np.nan
    colour = np.stack([xx * 15, yy * 20, np.full_like(xx, 90)], axis=-1).astype(np.uint8)
    instance = np.where(xx > 8, 3, -1).astype(np.int32)
    warns = ["no node was ever confirmed: empty session"] if config.confirm_nothing else []
    return PerceivedSession(updates, diags, frames, stream_bytes, times, {"frames_skipped_inside_object": 1},
                            {"depth": depth, "colour": colour, "instance": instance}, warns)
