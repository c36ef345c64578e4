"""Value checks of decoded messages: well-typed JSON can still carry impossible values.

A message that parses is not yet a message that can be scored. This module checks each field of
the ``teleop_sim.RobotUpdate`` and ``teleop_sim.GroundTruth`` messages and says, by
:class:`~teleop_sim.log.problems.LogProblem` kind, what it refused:

- **message level** (the whole message is refused, :class:`BadMessageError`): a missing field,
  a field of the wrong type (a boolean or a fraction for ``step``, ``sequence`` or
  ``send_time_ns``, which must be integers >= 0), a message over :class:`LogLimits`;
- **object level** (that object is skipped, the rest of its message kept): an id that is not an
  integer (booleans, fractions and strings are refused; ``3.0`` is an integer, as in JSON Schema),
  a class outside the vocabulary, a size <= 0, NaN or infinity, a boolean where a number belongs,
  a bad shape feature or asset id, an id given twice in one message (the first is kept);
- **relation level** (that relation is skipped): not three integers, a predicate index outside
  ``[0, 15)``, a self-loop;
- **across messages** (:func:`screen_updates`, in arrival order): an object id already delivered
  by an earlier update, an object that is not in the ground truth, a relation naming an object
  that is not in the ground truth (an end that is in the ground truth but not delivered yet is
  fine: its update may be late or lost on the link, and the generator skips such an edge).

Limits (:class:`LogLimits`): real updates carry one cluster of a room (a few to a few tens of
objects, a few kilobytes); the defaults are far above any real message and only stop a message
that would exhaust memory or time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from inc3d.graph import Box, IncrementalUpdate, Relation, Scene, SceneObject
from inc3d.vocab import FINE_TO_COARSE, NUM_PREDICATES
from teleop_sim.log.errors import BadMessageError
from teleop_sim.log.problems import LogProblem

#: Types of a JSON number once decoded (a bool is an int subclass, so a type set excludes it).
_NUMBER_TYPES = {int, float}
#: Largest magnitude accepted for an id or an integer time (int64).
_INT64 = 2 ** 63


@dataclass(frozen=True)
class LogLimits:
    """Size limits on the messages of a log (anything larger is refused, counted and skipped).

    Attributes:
        max_message_bytes: bytes of one message's JSON (any channel), checked before parsing.
        max_objects_per_update: objects in one ``teleop_sim.RobotUpdate``.
        max_relations_per_update: relations in one ``teleop_sim.RobotUpdate``.
        max_scene_objects: objects (and, times 64, relations) in the ground truth.
    """

    max_message_bytes: int = 4 * 1024 * 1024  # bytes of one message (a real update is a few kB)
    max_objects_per_update: int = 256  # objects in one update (a real one carries one cluster)
    max_relations_per_update: int = 8192  # relations in one update
    max_scene_objects: int = 4096  # objects in the ground truth of one room

    def __post_init__(self):
        for name in ("max_message_bytes", "max_objects_per_update", "max_relations_per_update", "max_scene_objects"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")


DEFAULT_LIMITS = LogLimits()


class _Skip(Exception):
    """One object or relation is bad (kind, detail); internal to this module."""

    def __init__(self, kind: str, detail: str):
        super().__init__(detail)
        self.kind, self.detail = kind, detail


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _integer(v: Any, what: str, kind: str) -> int:
    """``v`` as an int: an int, or a float with an integral value; never a boolean or a string."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Skip(kind, f"{what} must be an integer, got {type(v).__name__} {v!r}")
    if isinstance(v, float) and not (math.isfinite(v) and v.is_integer()):
        raise _Skip(kind, f"{what} must be an integer, got {v!r}")
    iv = int(v)
    if not -_INT64 <= iv < _INT64:
        raise _Skip(kind, f"{what} must fit in 64 bits, got {iv}")
    return iv


def _vector(v: Any, what: str) -> list[float]:
    if not isinstance(v, list) or len(v) != 3:
        raise _Skip("bad_box", f"{what} must be a list of 3 numbers, got {v!r}")
    if not all(_is_number(x) for x in v):
        raise _Skip("bad_box", f"{what} must be a list of 3 numbers, got {v!r}")
    if not all(math.isfinite(x) for x in v):
        raise _Skip("non_finite", f"{what} must be finite, got {v!r}")
    return [float(x) for x in v]


def check_object(d: Any) -> SceneObject:
    """A :class:`SceneObject` from one decoded object dict; raises ``_Skip(kind, detail)``."""
    if not isinstance(d, dict) or not all(k in d for k in ("id", "cls", "box")):
        keys = sorted(d) if isinstance(d, dict) else type(d).__name__
        raise _Skip("bad_object", f"an object must be a JSON object with id, cls and box, got {keys}")
    oid = _integer(d["id"], "object id", "bad_id")
    cls = d["cls"]
    if not isinstance(cls, str) or cls not in FINE_TO_COARSE:
        raise _Skip("unknown_class", f"object {oid}: class {cls!r} is not in the SG-FRONT vocabulary")
    b = d["box"]
    if not isinstance(b, dict) or not all(k in b for k in ("centre", "size", "yaw")):
        raise _Skip("bad_box", f"object {oid}: box must have centre, size and yaw, got {b!r}")
    try:
        centre = _vector(b["centre"], "centre")
        size = _vector(b["size"], "size")
        yaw = b["yaw"]
        if not _is_number(yaw):
            raise _Skip("bad_box", f"yaw must be a number, got {type(yaw).__name__} {yaw!r}")
        if not math.isfinite(yaw):
            raise _Skip("non_finite", f"yaw must be finite, got {yaw!r}")
    except _Skip as e:
        raise _Skip(e.kind, f"object {oid}: {e.detail}") from None
    if not all(s > 0 for s in size):
        raise _Skip("bad_size", f"object {oid}: size must be > 0 m on every axis, got {size}")
    feature = d.get("shape_feature")
    if feature is not None:
        if not isinstance(feature, list) or not set(map(type, feature)) <= _NUMBER_TYPES:
            raise _Skip("bad_feature", f"object {oid}: shape_feature must be null or a list of numbers, "
                                       f"got {str(feature)[:60]}")
        feature = np.asarray(feature, dtype=np.float64)
        if not np.isfinite(feature).all():
            raise _Skip("non_finite", f"object {oid}: shape_feature has NaN or infinite values")
    asset = d.get("asset_id")
    if asset is not None and not isinstance(asset, str):
        raise _Skip("bad_asset_id", f"object {oid}: asset_id must be null or a string, got {asset!r}")
    return SceneObject(oid, cls, Box(centre, size, float(yaw)), feature, asset)


def check_relation(v: Any) -> Relation:
    """A :class:`Relation` from ``[subject, predicate, object]``; raises ``_Skip(kind, detail)``."""
    if not isinstance(v, list) or len(v) != 3:
        raise _Skip("bad_relation", f"a relation must be [subject id, predicate index, object id], got {v!r}")
    try:
        s, p, o = (_integer(x, "relation field", "bad_relation") for x in v)
    except _Skip as e:
        raise _Skip("bad_relation", f"relation {v!r}: {e.detail}") from None
    if not 0 <= p < NUM_PREDICATES:
        raise _Skip("unknown_predicate", f"relation {v!r}: predicate index must be in [0, {NUM_PREDICATES}), got {p}")
    if s == o:
        raise _Skip("self_loop", f"relation {v!r}: a relation needs two distinct objects, got {s} twice")
    return Relation(s, p, o)


def _field(d: dict, key: str, what: str = "") -> Any:
    if key not in d:
        raise BadMessageError("missing_field", f"required field {key!r} is absent{what}")
    return d[key]


def _integer_field(d: dict, key: str, minimum: int | None = 0) -> int:
    v = _field(d, key)
    try:
        iv = _integer(v, key, "bad_field")
    except _Skip as e:
        raise BadMessageError("bad_field", e.detail) from None
    if minimum is not None and iv < minimum:
        raise BadMessageError("bad_field", f"{key} must be an integer >= {minimum}, got {iv}")
    return iv


def _list_field(d: dict, key: str, limit: int, kind: str) -> list:
    v = _field(d, key)
    if not isinstance(v, list):
        raise BadMessageError("bad_field", f"{key} must be a list, got {type(v).__name__}")
    if len(v) > limit:
        raise BadMessageError(kind, f"{key} has {len(v)} entries, over the limit of {limit} (LogLimits)")
    return v


def _items(raw: list, check, problems: list | None, make_problem) -> list:
    """Checked items of a list; a bad one raises (``problems is None``) or is recorded and skipped."""
    out = []
    for v in raw:
        try:
            out.append(check(v))
        except _Skip as e:
            if problems is None:
                raise ValueError(e.detail) from None
            problems.append(make_problem(e.kind, e.detail))
    return out


def _unique(objects: list[SceneObject], problems: list | None, make_problem) -> list[SceneObject]:
    seen: set[int] = set()
    out = []
    for o in objects:
        if o.id in seen:
            detail = f"object id {o.id} is given more than once in this message; the first is kept"
            if problems is None:
                raise ValueError(detail)
            problems.append(make_problem("duplicate_id", detail))
            continue
        seen.add(o.id)
        out.append(o)
    return out


def _problem_maker(topic: str, sequence):
    return lambda kind, detail: LogProblem(kind, detail, topic, sequence)


def check_update(d: Any, problems: list | None = None, limits: LogLimits = DEFAULT_LIMITS,
                 topic: str = "/robot/updates") -> tuple[IncrementalUpdate, int, int]:
    """Check a decoded ``teleop_sim.RobotUpdate`` dict -> (update, sequence, send_time_ns).

    Args:
        d: the decoded JSON object.
        problems: where bad objects and relations are recorded (and skipped); None: strict, the
            first bad one raises ValueError.
        limits: size limits.
        topic: the topic named in the problems.

    Raises:
        BadMessageError: the message as a whole is unusable (kind, detail).
    """
    if not isinstance(d, dict):
        raise BadMessageError("malformed_json", f"a message must be a JSON object, got {type(d).__name__}")
    sequence = _integer_field(d, "sequence")
    make = _problem_maker(topic, sequence)
    scene_id = _field(d, "scene_id")
    if not isinstance(scene_id, str):
        raise BadMessageError("bad_field", f"scene_id must be a string, got {type(scene_id).__name__} {scene_id!r}")
    step = _integer_field(d, "step")
    send = _integer_field(d, "send_time_ns")
    raw_objects = _list_field(d, "new_objects", limits.max_objects_per_update, "too_many_objects")
    raw_relations = _list_field(d, "new_relations", limits.max_relations_per_update, "too_many_relations")
    objects = _unique(_items(raw_objects, check_object, problems, make), problems, make)
    relations = _items(raw_relations, check_relation, problems, make)
    return IncrementalUpdate(scene_id, step, objects, relations), sequence, send


def check_scene(d: Any, problems: list | None = None, limits: LogLimits = DEFAULT_LIMITS,
                topic: str = "/world/ground_truth") -> Scene:
    """Check a decoded ``teleop_sim.GroundTruth`` dict -> :class:`Scene`; bad objects and
    relations (also relations naming an object that is not in the scene) are recorded in
    ``problems`` and skipped (None: strict, the first raises ValueError).

    Raises:
        BadMessageError: the message as a whole is unusable.
    """
    if not isinstance(d, dict):
        raise BadMessageError("malformed_json", f"a message must be a JSON object, got {type(d).__name__}")
    make = _problem_maker(topic, None)
    for key in ("scene_id", "room_type"):
        if not isinstance(_field(d, key), str):
            raise BadMessageError("bad_field", f"{key} must be a string, got {d[key]!r}")
    floor = _field(d, "floor")
    if (not isinstance(floor, list) or len(floor) != 4 or not all(_is_number(x) for x in floor)
            or not all(math.isfinite(x) for x in floor)):
        raise BadMessageError("bad_field", f"floor must be 4 finite numbers (xmin, ymin, xmax, ymax), got {floor!r}")
    raw_objects = _list_field(d, "objects", limits.max_scene_objects, "too_many_objects")
    raw_relations = _list_field(d, "relations", 64 * limits.max_scene_objects, "too_many_relations")
    objects = _unique(_items(raw_objects, check_object, problems, make), problems, make)
    ids = {o.id for o in objects}
    relations = []
    for r in _items(raw_relations, check_relation, problems, make):
        if r.subject in ids and r.object in ids:
            relations.append(r)
            continue
        detail = f"relation {r.to_list()} names object {r.subject if r.subject not in ids else r.object}, " \
                 f"which is not in the scene"
        if problems is None:
            raise ValueError(detail)
        problems.append(make("dangling_relation", detail))
    return Scene(d["scene_id"], d["room_type"], objects, relations, floor)


def screen_updates(updates: list[IncrementalUpdate], sequences: list[int], ground_truth_ids: set[int] | None,
                   problems: list, topic: str = "/robot/updates") -> list[IncrementalUpdate]:
    """Cross-message checks of ``updates`` (in arrival order; ``sequences`` names them in the
    problems): an object id delivered by an earlier update is skipped (``redelivered_id``); with
    a ground truth (``ground_truth_ids`` not None) an object that is not in it
    (``not_in_ground_truth``) and a relation naming an object that is not in it
    (``dangling_relation``) are skipped. Returns the screened updates (an unchanged update is
    returned as is); the problems are appended to ``problems``.
    """
    delivered: set[int] = set()
    out = []
    for u, sequence in zip(updates, sequences):
        make = _problem_maker(topic, sequence)
        objects = []
        for o in u.new_objects:
            if o.id in delivered:
                problems.append(make("redelivered_id", f"object {o.id} was already delivered by an earlier "
                                                       f"update; the earlier one is kept"))
            elif ground_truth_ids is not None and o.id not in ground_truth_ids:
                problems.append(make("not_in_ground_truth", f"object {o.id} ({o.cls}) is not in the ground truth"))
            else:
                objects.append(o)
        relations = u.new_relations
        if ground_truth_ids is not None:
            relations = []
            for rel in u.new_relations:
                if rel.subject in ground_truth_ids and rel.object in ground_truth_ids:
                    relations.append(rel)
                else:
                    end = rel.subject if rel.subject not in ground_truth_ids else rel.object
                    problems.append(make("dangling_relation", f"relation {rel.to_list()} names object {end}, "
                                                              f"which is not in the ground truth"))
        delivered.update(o.id for o in objects)
        if len(objects) != len(u.new_objects) or len(relations) != len(u.new_relations):
            u = IncrementalUpdate(u.scene_id, u.step, objects, relations)
        out.append(u)
    return out


def check_link_stats(d: Any) -> dict:
    """Check the fields of a ``teleop_sim.LinkStats`` dict that the evaluator reads (``sequence``,
    ``payload_bytes`` and ``wire_bytes`` integers >= 0, ``packets`` >= 1, ``lost`` a boolean);
    returns ``d``. Raises :class:`BadMessageError` (the record is refused)."""
    if not isinstance(d, dict):
        raise BadMessageError("malformed_json", f"a message must be a JSON object, got {type(d).__name__}")
    for key, minimum in (("sequence", 0), ("payload_bytes", 0), ("wire_bytes", 0), ("packets", 1)):
        _integer_field(d, key, minimum)
    if not isinstance(_field(d, "lost"), bool):
        raise BadMessageError("bad_field", f"lost must be a boolean, got {d['lost']!r}")
    return d
