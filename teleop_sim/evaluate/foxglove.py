"""Export evaluated sessions as an MCAP file that Foxglove opens directly.

Channels (``message_encoding`` json, ``schema_encoding`` jsonschema, schema names exactly as
Foxglove expects them):

- ``/ground_truth`` (``foxglove.SceneUpdate``): the whole ground-truth room, in frame ``ground_truth``.
- ``/generated/<method>`` (``foxglove.SceneUpdate``): the generator's scene after each update, in
  frame ``generated/<method>``.
- ``/tf`` (``foxglove.FrameTransform``, repeated at every step): ``world -> ground_truth`` (identity) and
  ``world -> generated/<method>`` (identity, or shifted along +y by the room width plus 1 m per
  method when ``side_by_side``, so that ground truth and methods sit next to each other).

Every SceneUpdate carries the FULL current scene: a deletion of all previous entities followed by
every entity (Foxglove applies deletions first), so seeking to any time shows everything placed by
then. Objects are drawn as cubes (``CubePrimitive``) or, with ``meshes=True``, as their placed asset
meshes (``TriangleListPrimitive``), with a class label (``TextPrimitive``). Messages are stamped
with the virtual operator clock of the evaluation (``finish_ns`` of each update): ``log_time`` and
``publish_time`` both, integer nanoseconds.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from pathlib import Path

import numpy as np

from inc3d.graph import Box
from inc3d.vocab import COARSE_CLASSES, FINE_TO_COARSE

SCENE_UPDATE = "foxglove.SceneUpdate"
FRAME_TRANSFORM = "foxglove.FrameTransform"

_NUM = {"type": "number"}
_VEC3 = {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM}, "required": ["x", "y", "z"]}
_QUAT = {"type": "object", "properties": {"x": _NUM, "y": _NUM, "z": _NUM, "w": _NUM},
         "required": ["x", "y", "z", "w"]}
_TIME = {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0},
                                          "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
         "required": ["sec", "nsec"]}
_COLOR = {"type": "object", "properties": {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM},
          "required": ["r", "g", "b", "a"]}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT},
         "required": ["position", "orientation"]}
_CUBE = {"type": "object", "properties": {"pose": _POSE, "size": _VEC3, "color": _COLOR},
         "required": ["pose", "size", "color"]}
_TRIS = {"type": "object", "properties": {"pose": _POSE, "points": {"type": "array", "items": _VEC3},
                                          "color": _COLOR, "colors": {"type": "array", "items": _COLOR},
                                          "indices": {"type": "array", "items": {"type": "integer", "minimum": 0}}},
         "required": ["pose", "points", "color", "colors", "indices"]}
_TEXT = {"type": "object", "properties": {"pose": _POSE, "billboard": {"type": "boolean"}, "font_size": _NUM,
                                          "scale_invariant": {"type": "boolean"}, "color": _COLOR,
                                          "text": {"type": "string"}},
         "required": ["pose", "billboard", "font_size", "scale_invariant", "color", "text"]}
_ARR = {"type": "array"}
_ENTITY = {"type": "object", "properties": {
    "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"}, "lifetime": _TIME,
    "frame_locked": {"type": "boolean"},
    "metadata": {"type": "array", "items": {"type": "object", "properties": {
        "key": {"type": "string"}, "value": {"type": "string"}}, "required": ["key", "value"]}},
    "arrows": _ARR, "cubes": {"type": "array", "items": _CUBE}, "spheres": _ARR, "cylinders": _ARR, "lines": _ARR,
    "triangles": {"type": "array", "items": _TRIS}, "texts": {"type": "array", "items": _TEXT}, "models": _ARR},
    "required": ["timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes",
                 "spheres", "cylinders", "lines", "triangles", "texts", "models"]}
_DELETION = {"type": "object", "properties": {"timestamp": _TIME, "type": {"type": "integer", "enum": [0, 1]},
                                              "id": {"type": "string"}}, "required": ["timestamp", "type", "id"]}

#: JSON Schema of ``foxglove.SceneUpdate`` (the fields this export writes; names as Foxglove's).
SCENE_UPDATE_SCHEMA = {"title": SCENE_UPDATE, "description": "An update to the entities displayed in a 3D scene",
                       "type": "object",
                       "properties": {"deletions": {"type": "array", "items": _DELETION},
                                      "entities": {"type": "array", "items": _ENTITY}},
                       "required": ["deletions", "entities"]}
#: JSON Schema of ``foxglove.FrameTransform``.
FRAME_TRANSFORM_SCHEMA = {"title": FRAME_TRANSFORM, "type": "object",
                          "properties": {"timestamp": _TIME, "parent_frame_id": {"type": "string"},
                                         "child_frame_id": {"type": "string"}, "translation": _VEC3,
                                         "rotation": _QUAT},
                          "required": ["timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"]}


def _time(ns: int) -> dict:
    return {"sec": int(ns) // 1_000_000_000, "nsec": int(ns) % 1_000_000_000}


def _colour(fine: str, alpha: float) -> dict:
    coarse = FINE_TO_COARSE.get(fine, fine)
    i = COARSE_CLASSES.index(coarse) if coarse in COARSE_CLASSES else 0
    r, g, b = (np.array([(i * 0.37) % 1.0, (0.3 + i * 0.53) % 1.0, (0.6 + i * 0.71) % 1.0]) * 0.7 + 0.3)
    return {"r": float(r), "g": float(g), "b": float(b), "a": float(alpha)}


def _pose(box: Box) -> dict:
    c = box.centre
    return {"position": {"x": float(c[0]), "y": float(c[1]), "z": float(c[2])},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(box.yaw / 2), "w": math.cos(box.yaw / 2)}}


def _entity(oid, cls, box: Box, asset_id, frame: str, ns: int, assets, meshes: bool, alpha: float) -> dict:
    colour = _colour(cls, alpha)
    e = {"timestamp": _time(ns), "frame_id": frame, "id": f"{frame}/{oid}", "lifetime": _time(0),
         "frame_locked": True, "metadata": [{"key": "class", "value": cls}, {"key": "asset", "value": str(asset_id)}],
         "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [], "triangles": [], "models": [],
         "texts": [{"pose": {**_pose(box), "position": {"x": float(box.centre[0]), "y": float(box.centre[1]),
                                                          "z": float(box.top + 0.1)}},
                    "billboard": True, "font_size": 12.0, "scale_invariant": True,
                    "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0}, "text": cls}]}
    if meshes and assets is not None and asset_id is not None and asset_id in assets:
        m = assets.mesh(asset_id)
        pts = (np.asarray(m.vertices)[np.asarray(m.faces).reshape(-1)] * box.size[None, :])
        e["triangles"].append({"pose": _pose(box), "points": [{"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}
                                                               for p in pts],
                               "color": colour, "colors": [], "indices": []})
    else:
        s = box.size
        e["cubes"].append({"pose": _pose(box), "size": {"x": float(s[0]), "y": float(s[1]), "z": float(s[2])},
                           "color": colour})
    return e


def scene_update(objects, frame: str, ns: int, assets=None, meshes: bool = False, alpha: float = 0.8) -> dict:
    """One ``foxglove.SceneUpdate`` message holding the full scene.

    Args:
        objects: iterable of ``(id, fine class, Box, asset_id)``.
        frame: frame id of every entity.
        ns: integer nanosecond timestamp.
    """
    return {"deletions": [{"timestamp": _time(ns), "type": 1, "id": ""}],
            "entities": [_entity(i, c, b, a, frame, ns, assets, meshes, alpha) for i, c, b, a in objects]}


def frame_transform(parent: str, child: str, ns: int, offset=(0.0, 0.0, 0.0)) -> dict:
    """One ``foxglove.FrameTransform`` (translation ``offset`` metres, no rotation)."""
    return {"timestamp": _time(ns), "parent_frame_id": parent, "child_frame_id": child,
            "translation": {"x": float(offset[0]), "y": float(offset[1]), "z": float(offset[2])},
            "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}


def export_session(path: str | os.PathLike, session, traces: dict[str, list], assets=None, meshes: bool = False,
                   side_by_side: bool = True) -> Path:
    """Write one evaluated session (ground truth and each method's trace) as a Foxglove MCAP.

    Args:
        path: output ``.mcap`` (written to a temporary name, then renamed).
        session: :class:`teleop_sim.evaluate.session.SessionData`.
        traces: method name -> :attr:`teleop_sim.evaluate.playback.UnitResult.trace`.
        assets: asset database (needed for ``meshes=True``).
        meshes: draw placed asset meshes instead of boxes.
        side_by_side: shift each method's frame along +y by the room width + 1 m.
    """
    from mcap.writer import CompressionType, Writer

    path = Path(path)
    gt = session.ground_truth
    gt_objs = [(o.id, o.cls, o.box, o.asset_id) for o in gt.objects]
    ys = [o.box.centre[1] for o in gt.objects]
    width = float(gt.floor[3] - gt.floor[1]) if gt.floor[3] > gt.floor[1] else (max(ys) - min(ys) + 2.0)
    times = sorted({t for tr in traces.values() for t, _ in tr}) or [a.arrival_time_ns for a in session.arrivals[:1]]
    tmp = path.with_name(path.name + f".tmp-{uuid.uuid4().hex[:8]}")
    with open(tmp, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="teleop-inc3d")
        su = w.register_schema(SCENE_UPDATE, "jsonschema", json.dumps(SCENE_UPDATE_SCHEMA).encode())
        ft = w.register_schema(FRAME_TRANSFORM, "jsonschema", json.dumps(FRAME_TRANSFORM_SCHEMA).encode())
        ch_gt = w.register_channel("/ground_truth", "json", su)
        ch_tf = w.register_channel("/tf", "json", ft)
        ch_m = {m: w.register_channel(f"/generated/{m}", "json", su) for m in traces}
        pending: list[tuple[int, int, int, dict]] = []

        def put(ch, ns, msg):
            pending.append((int(ns), len(pending), ch, msg))

        for ns in times:  # transforms at every step too, so that any seek finds them
            put(ch_tf, ns, frame_transform("world", "ground_truth", ns))
            for k, m in enumerate(traces):
                put(ch_tf, ns, frame_transform("world", f"generated/{m}", ns,
                                               (0.0, (k + 1) * (width + 1.0) if side_by_side else 0.0, 0.0)))
        for ns in times:
            put(ch_gt, ns, scene_update(gt_objs, "ground_truth", ns, assets, meshes, alpha=0.6))
        for m, tr in traces.items():
            for ns, scene in tr:
                objs = [(i, c, Box.from_array(b), a) for i, (c, b, a) in sorted(scene.items())]
                put(ch_m[m], ns, scene_update(objs, f"generated/{m}", ns, assets, meshes))
        for seq, (ns, _, ch, msg) in enumerate(sorted(pending, key=lambda p: (p[0], p[1]))):
            w.add_message(ch, log_time=ns, data=json.dumps(msg).encode(), publish_time=ns, sequence=seq)
        w.finish()
    os.replace(tmp, path)
    return path
