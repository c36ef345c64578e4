"""JSON Schemas of the log channels and the JSON codecs of their messages.

Each channel's messages are UTF-8 JSON objects (``message_encoding`` ``json``) described by a JSON
Schema (draft 2020-12, ``schema_encoding`` ``jsonschema``) stored in the MCAP Schema record, so any
MCAP tool can decode them and a real robot stack can produce compatible logs.

Units: positions and sizes in metres (ROS REP-103 frame: x forward, y left, z up; a box position
is its centre), yaw in radians about +z, times in integer nanoseconds, sizes of data in bytes.

Floats are rounded on encoding to :data:`FLOAT_DECIMALS` decimals (0.1 mm for metres, 1e-4 rad,
1e-4 feature units), far below any perception noise, which keeps the messages (and so the bytes on
the link) compact. Encoding uses ``orjson`` (shortest round-trip float text, deterministic bytes,
about 5x faster than the standard library on float arrays); decoding accepts any JSON. The
recorder's encoders (:func:`encode_updates`, :func:`encode_scene`) format all floats of a batch in
one orjson call and assemble each message's text from the pieces: the bytes are exactly orjson's
for the message dicts (:func:`_update_dict`, :func:`_scene_dict`), which the tests check.
Non-finite numbers are refused on encoding (JSON has none).
"""

from __future__ import annotations

import functools
import json
import operator
from typing import Any, Sequence

import numpy as np
import orjson

from inc3d.graph import IncrementalUpdate, Relation, Scene, SceneObject
from teleop_sim.log import topics
from teleop_sim.log.errors import BadMessageError
from teleop_sim.log.values import DEFAULT_LIMITS, LogLimits, check_scene, check_update

#: Decimals kept for floats in encoded messages.
FLOAT_DECIMALS = 4

_DRAFT = "https://json-schema.org/draft/2020-12/schema"
_INT = {"type": "integer"}
_NS = {"type": "integer", "minimum": 0, "description": "integer nanoseconds"}
_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_BOX = {
    "type": "object",
    "description": "oriented box: centre (m), full size (m, object x/y/z), yaw (rad about +z)",
    "properties": {"centre": _VEC3, "size": _VEC3, "yaw": {"type": "number"}},
    "required": ["centre", "size", "yaw"],
}
_OBJECT = {
    "type": "object",
    "properties": {
        "id": _INT,
        "cls": {"type": "string", "description": "fine SG-FRONT class name"},
        "box": _BOX,
        "shape_feature": {"type": ["array", "null"], "items": {"type": "number"}},
        "asset_id": {"type": ["string", "null"]},
    },
    "required": ["id", "cls", "box"],
}
_TRIPLE = {"type": "array", "items": _INT, "minItems": 3, "maxItems": 3,
           "description": "[subject id, predicate index (0-based, inc3d.vocab.PREDICATES), object id]"}

SCHEMAS: dict[str, dict] = {
    "teleop_sim.RobotUpdate": {
        "$schema": _DRAFT,
        "title": "teleop_sim.RobotUpdate",
        "description": "One incremental scene-graph update streamed by the robot (new nodes and edges).",
        "type": "object",
        "properties": {
            "scene_id": {"type": "string"},
            "step": {"type": "integer", "minimum": 0},
            "sequence": {"type": "integer", "minimum": 0, "description": "robot send counter"},
            "send_time_ns": _NS,
            "new_objects": {"type": "array", "items": _OBJECT},
            "new_relations": {"type": "array", "items": _TRIPLE},
        },
        "required": ["scene_id", "step", "sequence", "send_time_ns", "new_objects", "new_relations"],
    },
    "teleop_sim.LinkStats": {
        "$schema": _DRAFT,
        "title": "teleop_sim.LinkStats",
        "description": "What the link did with one robot update (delivered or lost).",
        "type": "object",
        "properties": {
            "stream": {"type": "string"},
            "sequence": {"type": "integer", "minimum": 0},
            "step": {"type": "integer", "minimum": 0},
            "payload_bytes": {"type": "integer", "minimum": 0},
            "wire_bytes": {"type": "integer", "minimum": 0,
                           "description": "payload plus per-packet headers, first transmission"},
            "packets": {"type": "integer", "minimum": 1},
            "send_time_ns": _NS,
            "arrival_time_ns": {"type": ["integer", "null"], "description": "null when lost"},
            "delay_ns": {"type": ["integer", "null"], "description": "arrival - send; null when lost"},
            "queue_delay_ns": {"type": ["integer", "null"],
                               "description": "send to departure of the last packet from the bottleneck"},
            "lost": {"type": "boolean"},
            "lost_packets": {"type": "integer", "minimum": 0, "description": "packets lost on the air"},
            "dropped_packets": {"type": "integer", "minimum": 0, "description": "packets dropped by the queue"},
            "retransmissions": {"type": "integer", "minimum": 0, "description": "packets sent again"},
        },
        "required": ["stream", "sequence", "payload_bytes", "wire_bytes", "packets", "send_time_ns",
                     "arrival_time_ns", "delay_ns", "lost", "lost_packets", "dropped_packets",
                     "retransmissions"],
    },
    "teleop_sim.GroundTruth": {
        "$schema": _DRAFT,
        "title": "teleop_sim.GroundTruth",
        "description": "The room as it really is: every object with its box, class, asset id and shape feature.",
        "type": "object",
        "properties": {
            "scene_id": {"type": "string"},
            "room_type": {"type": "string"},
            "floor": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4,
                      "description": "xmin, ymin, xmax, ymax (m); the floor is z = 0"},
            "objects": {"type": "array", "items": _OBJECT},
            "relations": {"type": "array", "items": _TRIPLE},
        },
        "required": ["scene_id", "room_type", "floor", "objects", "relations"],
    },
    "teleop_sim.StreamFrames": {
        "$schema": _DRAFT,
        "title": "teleop_sim.StreamFrames",
        "description": ("A batch of frames of a comparison stream (raw RGB-D, compressed RGB-D, point "
                        "cloud) sent over an identical copy of the session's link. Arrays are per frame."),
        "type": "object",
        "properties": {
            "stream": {"type": "string"},
            "rate_hz": {"type": "number"},
            "first_frame": {"type": "integer", "minimum": 0},
            "frame_bytes": {"type": "array", "items": {"type": "integer"}},
            "wire_bytes": {"type": "array", "items": {"type": "integer"}},
            "packets": {"type": "array", "items": {"type": "integer"}},
            "send_time_ns": {"type": "array", "items": {"type": "integer"}},
            "arrival_time_ns": {"type": "array", "items": {"type": ["integer", "null"]}},
            "lost": {"type": "array", "items": {"type": "boolean"}},
        },
        "required": ["stream", "rate_hz", "first_frame", "frame_bytes", "wire_bytes", "packets",
                     "send_time_ns", "arrival_time_ns", "lost"],
    },
    "teleop_sim.NodeDiagnostic": {
        "$schema": _DRAFT,
        "title": "teleop_sim.NodeDiagnostic",
        "description": ("Simulator-side diagnostics of one node the robot emitted (never sent to the operator): "
                        "where it came from and how well it was seen when it was emitted."),
        "type": "object",
        "properties": {
            "node_id": {"type": "integer", "description": "the id the robot sent (its own numbering)"},
            "true_id": {"type": ["integer", "null"],
                        "description": "ground-truth object id it came from; null = false positive"},
            "true_class": {"type": ["string", "null"]},
            "est_class": {"type": "string", "description": "the class the robot sent"},
            "visible_fraction": {"type": "number", "minimum": 0, "maximum": 1,
                                 "description": "fraction of the true object visible at emission time"},
            "frames_seen": {"type": "integer", "minimum": 0},
            "n_points": {"type": "integer", "minimum": 0, "description": "fused points at emission"},
            "emit_frame": {"type": "integer", "minimum": 0, "description": "camera frame index of emission"},
            "emit_time_ns": _NS,
            "est_box": {**_BOX, "description": "the robot's estimate as emitted (robot's world frame)"},
            "step": {"type": ["integer", "null"], "minimum": 0,
                     "description": "the update step that carried the node (null if not sent)"},
        },
        "required": ["node_id", "true_id", "true_class", "est_class", "visible_fraction", "frames_seen",
                     "n_points", "emit_frame", "emit_time_ns"],
    },
    "teleop_sim.PerceptionFrames": {
        "$schema": _DRAFT,
        "title": "teleop_sim.PerceptionFrames",
        "description": ("A batch of the robot's processed camera frames: true and estimated pose (odometry "
                        "drift) and why a frame was skipped. Arrays are per frame."),
        "type": "object",
        "properties": {
            "first_frame": {"type": "integer", "minimum": 0},
            "index": {"type": "array", "items": {"type": "integer"}},
            "time_ns": {"type": "array", "items": _NS},
            "true_pose": {"type": "array", "items": _VEC3, "description": "x, y (m), yaw (rad)"},
            "est_pose": {"type": "array", "items": _VEC3, "description": "x, y (m), yaw (rad)"},
            "skipped": {"type": "array", "items": {"type": ["string", "null"]},
                        "description": "null = processed, else the reason it was skipped"},
        },
        "required": ["first_frame", "index", "time_ns", "true_pose", "est_pose", "skipped"],
    },
}


def schema_bytes(name: str) -> bytes:
    """The canonical UTF-8 JSON text of a schema (sorted keys; deterministic)."""
    try:
        return json.dumps(SCHEMAS[name], sort_keys=True, separators=(",", ":")).encode()
    except KeyError:
        raise KeyError(f"unknown schema {name!r}; expected one of: {', '.join(SCHEMAS)}") from None


def schema_for_topic(topic: str) -> str:
    """Schema name of a log topic; raises KeyError listing the topics."""
    try:
        return topics.SCHEMA_NAMES[topic]
    except KeyError:
        raise KeyError(f"unknown topic {topic!r}; expected one of: {', '.join(topics.TOPICS)}") from None


@functools.lru_cache(maxsize=None)
def _validator(schema_name: str):
    import jsonschema

    return jsonschema.Draft202012Validator(SCHEMAS[schema_name])


def schema_errors(schema_name: str, message: Any) -> list[str]:
    """Every way ``message`` breaks its JSON Schema, one line each (``path: reason``); empty when valid."""
    out = []
    for e in sorted(_validator(schema_name).iter_errors(message), key=lambda e: list(map(str, e.absolute_path))):
        where = "/".join(map(str, e.absolute_path)) or "(message)"
        out.append(f"{where}: {e.message}")
    return out


def validate_message(schema_name: str, message: dict) -> None:
    """Validate a decoded message against its JSON Schema (raises ValueError naming every error)."""
    errors = schema_errors(schema_name, message)
    if errors:
        raise ValueError(f"does not match {schema_name}: " + "; ".join(errors))


def dumps(obj: Any) -> bytes:
    """Compact deterministic JSON bytes (numpy arrays allowed, non-finite floats refused)."""
    try:
        return orjson.dumps(obj, option=orjson.OPT_SERIALIZE_NUMPY)
    except TypeError as e:
        raise ValueError(f"cannot encode message as JSON: {e}") from None


def loads(data: bytes | str) -> Any:
    """Parse JSON bytes. Strict JSON first (orjson); a text that only a lenient encoder writes
    (``NaN``, ``Infinity``, as Python's ``json.dumps`` does) is parsed too, so that the value
    checks can skip the objects that carry them instead of losing the whole message."""
    try:
        return orjson.loads(data)
    except orjson.JSONDecodeError:
        try:
            return json.loads(data)
        except (ValueError, TypeError):
            pass
        raise


def loads_strict(data: bytes | str) -> Any:
    """Parse JSON bytes as RFC 8259 JSON (no NaN or Infinity); raises ValueError."""
    return orjson.loads(data)


def _rounded_boxes(objects: Sequence[SceneObject]) -> np.ndarray:
    """(n, 7) float64 boxes (centre, size, yaw) rounded to :data:`FLOAT_DECIMALS`."""
    bx = [o.box for o in objects]
    boxes = np.empty((len(objects), 7))
    boxes[:, :3] = [b.centre for b in bx]
    boxes[:, 3:6] = [b.size for b in bx]
    boxes[:, 6] = [b.yaw for b in bx]
    return np.round(boxes, FLOAT_DECIMALS)


def _uniform_features(objects: Sequence[SceneObject]) -> np.ndarray | None:
    """(n, D) float64 rounded shape features when every object has one of one length, else None."""
    try:
        farr = np.round(np.array([o.shape_feature for o in objects], dtype=np.float64), FLOAT_DECIMALS)
    except (ValueError, TypeError):
        return None
    return farr if farr.ndim == 2 else None


def _check_finite(objects: Sequence[SceneObject], boxes: np.ndarray, farr: np.ndarray) -> None:
    if not (np.isfinite(boxes).all() and np.isfinite(farr).all()):
        bad = [o.id for o in objects if not np.isfinite(o.box.as_array()).all()
               or (o.shape_feature is not None and not np.isfinite(o.shape_feature).all())]
        raise ValueError(f"objects {bad} have non-finite box or shape-feature values; JSON cannot carry them")


def _objects_to_json(objects: Sequence[SceneObject]) -> list[dict]:
    """Encode objects as JSON-ready dicts with vectorised rounding (one numpy call per batch, not
    per float). This is the reference encoding; :func:`_encode_objects` gives its exact bytes faster."""
    if not objects:
        return []
    boxes = _rounded_boxes(objects)
    farr = _uniform_features(objects)
    flist = None if farr is None else list(farr)
    if flist is None:
        flist = [None if o.shape_feature is None else np.round(o.shape_feature.astype(np.float64), FLOAT_DECIMALS)
                 for o in objects]
        farr = np.concatenate([f for f in flist if f is not None] or [np.zeros(0)])
    _check_finite(objects, boxes, farr)
    bl = boxes.tolist()
    return [{"id": o.id, "cls": o.cls, "box": {"centre": b[:3], "size": b[3:6], "yaw": b[6]},
             "shape_feature": f, "asset_id": o.asset_id} for o, b, f in zip(objects, bl, flist)]


_OBJECT_JSON = (b'{"id":%d,"cls":%b,"box":{"centre":[%b,%b,%b],"size":[%b,%b,%b],"yaw":%b},'
                b'"shape_feature":%b,"asset_id":%b}')


def _feature_texts(farr: np.ndarray, dedupe: bool) -> list[bytes]:
    """JSON text of each row of a rounded (n, D) feature array; with ``dedupe``, rows that repeat
    (ground-truth objects of one asset carry its feature) are formatted once."""
    if not dedupe:
        return _row_texts(farr)
    first: dict[bytes, int] = {}
    index = [first.setdefault(r.tobytes(), len(first)) for r in farr]  # exact bits: -0.0 != 0.0
    if len(first) < len(index):
        uniq = np.unique(np.array(index), return_index=True)[1]
        rows = _row_texts(farr[uniq])
        return [rows[i] for i in index]
    return _row_texts(farr)


def _row_texts(farr: np.ndarray) -> list[bytes]:
    text = dumps(farr)  # b"[[a,b],[c,d]]": one orjson call formats every float
    return [b"[" + r + b"]" for r in text[2:-2].split(b"],[")]


def _encode_objects(objects: Sequence[SceneObject], dedupe_features: bool = False) -> list[bytes]:
    """Per object, the exact bytes ``dumps`` gives for its :func:`_objects_to_json` dict, built
    from one orjson call per column group instead of one dict and one call per object."""
    if not objects:
        return []
    farr = _uniform_features(objects)
    if farr is None:  # missing or ragged features: the reference path
        return [dumps(d) for d in _objects_to_json(objects)]
    boxes = _rounded_boxes(objects)
    _check_finite(objects, boxes, farr)
    tok = dumps(boxes.ravel().tolist())[1:-1].split(b",")
    feats = _feature_texts(farr, dedupe_features)
    try:
        cls = {c: dumps(c) for c in {o.cls for o in objects}}
        asset = {a: dumps(a) for a in {o.asset_id for o in objects}}
        return [_OBJECT_JSON % (o.id, cls[o.cls], *tok[7 * k:7 * k + 7], f, asset[o.asset_id])
                for k, (o, f) in enumerate(zip(objects, feats))]
    except TypeError:  # an unhashable class or asset id, or a non-integer id: the reference path
        return [dumps(d) for d in _objects_to_json(objects)]


_REL_JSON = b"[%d,%d,%d]"
_REL_FIELDS = operator.attrgetter("subject", "predicate", "object")


def _relations_text(relations: Sequence[Relation]) -> bytes:
    """JSON text of ``[[subject, predicate, object], ...]`` (integers)."""
    try:
        return b"[" + b",".join([_REL_JSON % _REL_FIELDS(r) for r in relations]) + b"]"
    except TypeError:  # a non-numeric field: the reference path
        return dumps([[int(r.subject), int(r.predicate), int(r.object)] for r in relations])


_UPDATE_JSON = b'{"scene_id":%b,"step":%d,"sequence":%d,"send_time_ns":%d,"new_objects":[%b],"new_relations":%b}'


def encode_update(update: IncrementalUpdate, sequence: int, send_time_ns: int) -> bytes:
    """JSON bytes of a ``teleop_sim.RobotUpdate`` message.

    Args:
        update: the incremental update.
        sequence: robot send counter.
        send_time_ns: robot send time, integer nanoseconds.
    """
    return encode_updates([update], [sequence], [send_time_ns])[0]


def encode_updates(updates: Sequence[IncrementalUpdate], sequences: Sequence[int],
                   send_times_ns: Sequence[int]) -> list[bytes]:
    """:func:`encode_update` for many updates at once (the recorder's fast path): one vectorised
    rounding pass and one float-formatting call over all their objects, and each message's text
    assembled from the pieces. The bytes are exactly those of ``dumps`` on the message dict
    (key order scene_id, step, sequence, send_time_ns, new_objects, new_relations), as the
    tests check against :func:`_update_dict`."""
    encoded = _encode_objects([o for u in updates for o in u.new_objects])
    scene_ids: dict = {}
    out, i = [], 0
    for u, seq, t in zip(updates, sequences, send_times_ns):
        n = len(u.new_objects)
        sid = scene_ids.get(u.scene_id)
        if sid is None:
            sid = scene_ids[u.scene_id] = dumps(u.scene_id)
        out.append(_UPDATE_JSON % (sid, int(u.step), int(seq), int(t), b",".join(encoded[i:i + n]),
                                   _relations_text(u.new_relations)))
        i += n
    return out


def _update_dict(update: IncrementalUpdate, sequence: int, send_time_ns: int) -> dict:
    """The ``teleop_sim.RobotUpdate`` message as a dict (the reference :func:`encode_update` encodes)."""
    return {
        "scene_id": update.scene_id,
        "step": int(update.step),
        "sequence": int(sequence),
        "send_time_ns": int(send_time_ns),
        "new_objects": _objects_to_json(update.new_objects),
        "new_relations": [[int(r.subject), int(r.predicate), int(r.object)] for r in update.new_relations],
    }


def decode_update(data: bytes | dict, problems: list | None = None,
                  limits: LogLimits = DEFAULT_LIMITS) -> tuple[IncrementalUpdate, int, int]:
    """Decode a ``teleop_sim.RobotUpdate`` message -> (update, sequence, send_time_ns).

    Every value is checked (:mod:`teleop_sim.log.values`). With ``problems`` (a list), a bad
    object or relation is skipped and a :class:`~teleop_sim.log.problems.LogProblem` appended
    (the good ones of the update are kept); without, the first bad one raises ValueError.

    Raises:
        BadMessageError (a ValueError): the message as a whole is unusable (not JSON, a missing
            or mistyped field, a negative step, over ``limits``).
    """
    return check_update(_parse(data, limits), problems, limits)


def _parse(data, limits: LogLimits):
    if isinstance(data, (bytes, bytearray, memoryview, str)):
        if len(data) > limits.max_message_bytes:
            raise BadMessageError("message_too_large", f"{len(data)} bytes, over the limit of "
                                                       f"{limits.max_message_bytes} (LogLimits.max_message_bytes)")
        try:
            return loads(data)
        except ValueError as e:
            raise BadMessageError("malformed_json", f"not JSON: {e}") from None
    return data


_SCENE_JSON = b'{"scene_id":%b,"room_type":%b,"floor":%b,"objects":[%b],"relations":%b}'


def encode_scene(scene: Scene) -> bytes:
    """JSON bytes of a ``teleop_sim.GroundTruth`` message (exactly ``dumps`` of :func:`_scene_dict`)."""
    return _SCENE_JSON % (dumps(scene.scene_id), dumps(scene.room_type),
                          dumps(np.round(scene.floor, FLOAT_DECIMALS).tolist()),
                          b",".join(_encode_objects(scene.objects, dedupe_features=True)), _relations_text(scene.relations))


def _scene_dict(scene: Scene) -> dict:
    """The ``teleop_sim.GroundTruth`` message as a dict (the reference :func:`encode_scene` encodes)."""
    return {
        "scene_id": scene.scene_id,
        "room_type": scene.room_type,
        "floor": np.round(scene.floor, FLOAT_DECIMALS).tolist(),
        "objects": _objects_to_json(scene.objects),
        "relations": [r.to_list() for r in scene.relations],
    }


def decode_scene(data: bytes | dict, problems: list | None = None, limits: LogLimits = DEFAULT_LIMITS) -> Scene:
    """Decode a ``teleop_sim.GroundTruth`` message into a :class:`inc3d.graph.Scene`, checking
    every value as :func:`decode_update` does (``problems``: skip and record bad objects and
    relations; None: raise ValueError on the first)."""
    return check_scene(_parse(data, limits), problems, limits)
