"""A minimal writer of teleop-inc3d session logs that uses ONLY the ``mcap`` package.

A robot stack that is not this project (another language, a ROS node, a field log converter)
writes the same file: an MCAP with JSON messages and a JSON Schema per channel. This script is the
reference for docs/robot_logs.md; it imports nothing from teleop_sim or inc3d.

    python examples/robot_log/write_robot_log.py out.mcap            # a small demo session
    python examples/robot_log/write_robot_log.py out.mcap --no-ground-truth

Then:  teleop-sim inspect --validate out.mcap ; teleop-sim evaluate out.mcap --methods passthrough --out res

Units and frame: metres, ROS REP-103 (x forward, y left, z up; the floor is z = 0), a box is its
centre, its full size along the object's own x/y/z, and its yaw in radians about +z. Times are
integer nanoseconds on one clock: ``publish_time`` = robot send time, ``log_time`` = operator
arrival time (equal when the log was taken on the robot itself).
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Iterable

from mcap.writer import CompressionType, Writer

FORMAT_NAME = "teleop-inc3d-session"
FORMAT_VERSION = 2  # the current teleop-inc3d log version (1 is read too)
UPDATES = "/robot/updates"
GROUND_TRUTH = "/world/ground_truth"

_INT = {"type": "integer"}
_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_BOX = {"type": "object", "properties": {"centre": _VEC3, "size": _VEC3, "yaw": {"type": "number"}},
        "required": ["centre", "size", "yaw"]}
_OBJECT = {"type": "object",
           "properties": {"id": _INT, "cls": {"type": "string"}, "box": _BOX,
                          "shape_feature": {"type": ["array", "null"], "items": {"type": "number"}},
                          "asset_id": {"type": ["string", "null"]}},
           "required": ["id", "cls", "box"]}
_TRIPLE = {"type": "array", "items": _INT, "minItems": 3, "maxItems": 3}
#: the two channel schemas (a subset of the project's own; docs/robot_logs.md lists every field)
SCHEMAS = {
    "teleop_sim.RobotUpdate": {
        "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "teleop_sim.RobotUpdate",
        "type": "object",
        "properties": {"scene_id": {"type": "string"}, "step": {"type": "integer", "minimum": 0},
                       "sequence": {"type": "integer", "minimum": 0},
                       "send_time_ns": {"type": "integer", "minimum": 0},
                       "new_objects": {"type": "array", "items": _OBJECT},
                       "new_relations": {"type": "array", "items": _TRIPLE}},
        "required": ["scene_id", "step", "sequence", "send_time_ns", "new_objects", "new_relations"]},
    "teleop_sim.GroundTruth": {
        "$schema": "https://json-schema.org/draft/2020-12/schema", "title": "teleop_sim.GroundTruth",
        "type": "object",
        "properties": {"scene_id": {"type": "string"}, "room_type": {"type": "string"},
                       "floor": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
                       "objects": {"type": "array", "items": _OBJECT},
                       "relations": {"type": "array", "items": _TRIPLE}},
        "required": ["scene_id", "room_type", "floor", "objects", "relations"]},
}


def obj(id: int, cls: str, centre, size, yaw: float, shape_feature=None, asset_id=None) -> dict:
    """One scene-graph node: ``cls`` a fine SG-FRONT class (docs/robot_logs.md), metres, radians."""
    return {"id": int(id), "cls": cls, "box": {"centre": [float(v) for v in centre],
                                               "size": [float(v) for v in size], "yaw": float(yaw)},
            "shape_feature": shape_feature, "asset_id": asset_id}


def write_robot_log(path: str, scene_id: str, room_type: str, updates: Iterable[dict],
                    ground_truth: dict | None = None, link: str = "robot-wifi") -> str:
    """Write a session log.

    Args:
        path: output ``.mcap`` file.
        scene_id: name of the room or run.
        room_type: ``bedroom``, ``livingroom``, ``diningroom`` or ``all`` (picks per-category models).
        updates: dicts with ``step``, ``sequence``, ``send_time_ns``, ``arrival_time_ns`` (integer
            nanoseconds), ``new_objects`` (list of :func:`obj`) and ``new_relations``
            (``[subject id, predicate index, object id]``, predicate 0-based in the SG-FRONT list),
            in arrival order.
        ground_truth: ``{"floor": [xmin, ymin, xmax, ymax], "objects": [...], "relations": [...]}``
            or None (the evaluator then reports timing only).
        link: a free label of the link, shown in result tables.
    """
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="teleop-inc3d", library="write_robot_log.py")
        w.add_metadata("teleop_sim.session", {
            "format": FORMAT_NAME, "format_version": str(FORMAT_VERSION), "scene_id": scene_id,
            "room_type": room_type, "source": "robot", "link": json.dumps({"model": link}),
        })
        ids = {name: w.register_schema(name, "jsonschema", json.dumps(s).encode()) for name, s in SCHEMAS.items()}
        upd_ch = w.register_channel(UPDATES, "json", ids["teleop_sim.RobotUpdate"])
        if ground_truth is not None:
            gt_ch = w.register_channel(GROUND_TRUTH, "json", ids["teleop_sim.GroundTruth"])
            msg = {"scene_id": scene_id, "room_type": room_type, **ground_truth}
            w.add_message(gt_ch, log_time=0, publish_time=0, sequence=0, data=json.dumps(msg).encode())
        for u in updates:
            msg = {"scene_id": scene_id, "step": int(u["step"]), "sequence": int(u["sequence"]),
                   "send_time_ns": int(u["send_time_ns"]), "new_objects": list(u["new_objects"]),
                   "new_relations": [list(map(int, r)) for r in u["new_relations"]]}
            w.add_message(upd_ch, log_time=int(u["arrival_time_ns"]), publish_time=int(u["send_time_ns"]),
                          sequence=int(u["sequence"]), data=json.dumps(msg).encode())
        w.finish()
    return path


def demo_session(with_ground_truth: bool = True):
    """A made-up dining corner: (updates, ground truth or None). Object ids are the robot's own."""
    truth = [obj(17, "dining_table", [2.0, 1.5, 0.375], [1.6, 0.9, 0.75], 0.0),
             obj(4, "dining_chair", [2.0, 0.8, 0.45], [0.5, 0.5, 0.9], math.pi / 2),
             obj(9, "dining_chair", [2.0, 2.2, 0.45], [0.5, 0.5, 0.9], -math.pi / 2),
             obj(31, "pendant_lamp", [2.0, 1.5, 2.2], [0.4, 0.4, 0.5], 0.0)]
    seen = [obj(17, "dining_table", [2.03, 1.48, 0.40], [1.55, 0.92, 0.74], 0.04),
            obj(4, "dining_chair", [1.98, 0.83, 0.47], [0.48, 0.52, 0.88], 1.50),
            obj(9, "dining_chair", [2.04, 2.18, 0.43], [0.5, 0.49, 0.91], -1.62),
            obj(31, "pendant_lamp", [2.01, 1.52, 2.18], [0.41, 0.4, 0.5], 0.1)]
    ms = 1_000_000
    updates = [
        {"step": 0, "sequence": 0, "send_time_ns": 100 * ms, "arrival_time_ns": 131 * ms,
         "new_objects": [seen[0], seen[1]], "new_relations": [[4, 4, 17]]},  # chair close by table
        {"step": 1, "sequence": 1, "send_time_ns": 600 * ms, "arrival_time_ns": 655 * ms,
         "new_objects": [seen[2]], "new_relations": [[9, 4, 17], [9, 11, 4]]},  # symmetrical to chair 4
        {"step": 2, "sequence": 2, "send_time_ns": 1100 * ms, "arrival_time_ns": 1128 * ms,
         "new_objects": [seen[3]], "new_relations": [[31, 5, 17]]},  # lamp above table
    ]
    gt = {"floor": [0.0, 0.0, 4.0, 3.0], "objects": truth,
          "relations": [[4, 4, 17], [9, 4, 17], [9, 11, 4], [31, 5, 17]]} if with_ground_truth else None
    return updates, gt


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", help="output .mcap file")
    p.add_argument("--no-ground-truth", action="store_true", help="write no /world/ground_truth (timing only)")
    args = p.parse_args(argv)
    updates, gt = demo_session(not args.no_ground_truth)
    print(write_robot_log(args.out, "demo-dining", "diningroom", updates, gt))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
