"""Values that are wrong but well-typed: each is counted by kind and skipped (per object or per
relation) or its message refused; the good objects of the same update are kept.

Fixture: a ground truth of 6 objects with ids that are not their positions (41, 7, 19, 3, 88, 12)
and a log whose updates each carry one defect among good objects.
"""

import json
import math
import warnings

import numpy as np
import pytest

from inc3d.assets import AssetDatabase
from inc3d.graph import Box, IncrementalUpdate, Relation, Scene, SceneObject
from teleop_sim.evaluate import Arrival, EvalConfig, SessionData, evaluate_session, load_session
from teleop_sim.log import LogReader, SessionWriter, decode_update, encode_scene, encode_update, topics
from teleop_sim.log.errors import BadMessageError, LogValueWarning
from teleop_sim.log.values import LogLimits
from received_box_generator import ReceivedBoxGenerator

IDS = (41, 7, 19, 3, 88, 12)
CLASSES = ("chair", "dining_table", "sofa", "lamp", "chair", "wardrobe")


def _gt():
    rng = np.random.default_rng(2)
    objs = [SceneObject(i, c, Box(rng.uniform(0, 4, 3), rng.uniform(0.3, 1.2, 3), rng.uniform(-3, 3)),
                        rng.normal(size=4).astype(np.float32), None) for i, c in zip(IDS, CLASSES)]
    rels = [Relation(41, 4, 7), Relation(19, 0, 3), Relation(88, 6, 12)]
    return Scene("room-9", "diningroom", objs, rels, [0, 0, 4, 4])


def _msg(ids, step, seq, rels=()):
    by = _gt().object_by_id()
    u = IncrementalUpdate("room-9", step, [by[i] for i in ids], [Relation(*r) for r in rels])
    return json.loads(encode_update(u, seq, 1000 * seq))


def _metadata():
    return {"format": topics.FORMAT_NAME, "format_version": str(topics.FORMAT_VERSION), "scene_id": "room-9",
            "room_type": "diningroom", "source": "test", "seed": "1", "link": json.dumps({"model": "ideal"}),
            "noise": "{}", "robot": "{}", "streams": "[]", "versions": "{}"}


def _write(path, messages, gt=None, limits_bytes=None):
    """Write ``messages`` (dicts, or raw bytes) as updates, sequence i, sent at 1000 i, arriving 10 later."""
    with SessionWriter(path) as w:
        w.write_metadata(_metadata())
        w.write(topics.GROUND_TRUTH, encode_scene(gt or _gt()), 0, 0)
        for i, m in enumerate(messages):
            data = m if isinstance(m, bytes) else json.dumps(m).encode()
            w.write(topics.UPDATES, data, log_time_ns=1000 * i + 10, publish_time_ns=1000 * i, sequence=i)
    return path


def _defects():
    """One update per defect class; returns (messages, expected kept ids per sequence, expected problems)."""
    msgs, kept, problems = [], {}, []

    def add(m, keep, *kinds):
        seq = len(msgs)
        m["sequence"], m["send_time_ns"] = seq, 1000 * seq
        msgs.append(m)
        if keep is not None:
            kept[seq] = keep
        problems.extend((k, seq) for k in kinds)

    m = _msg([41, 7], 0, 0)
    m["new_objects"][1]["box"]["size"][2] = -0.4  # negative size
    add(m, [41], "bad_size")
    m = _msg([19, 3], 1, 0)
    m["new_objects"][0]["box"]["size"][0] = 0  # zero size
    m["new_objects"][1]["box"]["size"][1] = True  # a boolean where a number belongs
    add(m, [], "bad_size", "bad_box")
    m = _msg([19, 3], 2, 0)
    m["new_objects"][0]["id"] = True  # boolean id
    m["new_objects"][1]["id"] = 3.0  # an integral float is an integer (as in JSON Schema)
    add(m, [3], "bad_id")
    m = _msg([19, 88], 3, 0)
    m["new_objects"][0]["id"] = 19.5  # fractional id
    m["new_objects"][1]["id"] = "88"  # string id
    add(m, [], "bad_id", "bad_id")
    m = _msg([19], 4, 0)
    m["step"] = -1  # negative step: the message is refused
    add(m, None, "bad_field")
    m = _msg([19], 5, 0)
    m["sequence"] = False  # boolean sequence: refused
    msgs.append(m)
    m["send_time_ns"] = 1000 * 5
    problems.append(("bad_field", 5))
    m = _msg([19, 19, 88], 6, 0)  # duplicated within the update; the first is kept
    add(m, [19, 88], "duplicate_id")
    m = _msg([41, 12], 7, 0)  # 41 was delivered by sequence 0
    add(m, [12], "redelivered_id")
    m = _msg([7], 8, 0)
    m["new_objects"].append(dict(m["new_objects"][0], id=500))  # not in the ground truth
    add(m, [7], "not_in_ground_truth")
    m = _msg([], 9, 0, rels=[(41, 4, 7)])
    m["new_relations"] += [[41, 15, 7], [7, 2, 7], [7, 1, 999], [7, True, 41], [1, 2]]
    add(m, [], "unknown_predicate", "self_loop", "bad_relation", "bad_relation", "dangling_relation")
    m = _msg([], 10, 0)
    m["new_objects"] = [dict(_msg([3], 0, 0)["new_objects"][0], id=i) for i in range(300)]  # far too large
    add(m, None, "too_many_objects")
    return msgs, kept, problems


def test_each_bad_value_is_counted_by_kind_and_only_it_is_skipped(tmp_path):
    msgs, kept, expected = _defects()
    r = LogReader(_write(tmp_path / "v.mcap", msgs))
    with pytest.warns(LogValueWarning, match=r"bad values skipped in the updates \(.*bad_size: 2"):
        got = r.updates()
    assert {g.sequence: [o.id for o in g.update.new_objects] for g in got} == kept
    assert sorted((p.kind, p.sequence) for p in r.problem_list) == sorted(expected)
    assert r.problem_counts() == {"bad_field": 2, "too_many_objects": 1, "bad_id": 3, "bad_box": 1, "bad_size": 2,
                                  "duplicate_id": 1, "redelivered_id": 1, "not_in_ground_truth": 1,
                                  "bad_relation": 2, "unknown_predicate": 1, "self_loop": 1,
                                  "dangling_relation": 1}
    rel = {g.sequence: g.update.new_relations for g in got}[9]
    assert rel == [Relation(41, 4, 7)]  # the good relation of the update survives its bad ones


def test_nan_and_infinity_from_a_lenient_encoder_skip_only_their_objects(tmp_path):
    m = _msg([41, 7, 19], 0, 0)
    m["new_objects"][0]["box"]["centre"][1] = float("nan")
    m["new_objects"][2]["shape_feature"][0] = float("inf")
    data = json.dumps(m).encode()  # Python's json writes NaN and Infinity (not JSON)
    assert b"NaN" in data and b"Infinity" in data
    r = LogReader(_write(tmp_path / "n.mcap", [data]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = r.updates()
    assert [o.id for o in got[0].update.new_objects] == [7]
    assert [(p.kind, p.sequence) for p in r.problem_list] == [("non_finite", 0), ("non_finite", 0)]


def test_message_byte_limit_is_configurable_and_refuses_unparsed(tmp_path):
    small, large = _msg([41], 0, 0), _msg([41, 7, 19, 3], 1, 1)
    path = _write(tmp_path / "l.mcap", [small, large])
    limit = len(json.dumps(small).encode()) + 1
    r = LogReader(path, limits=LogLimits(max_message_bytes=limit))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = r.updates()
    assert [g.sequence for g in got] == [0]
    assert [(p.kind, p.topic, p.sequence) for p in r.problem_list] == [
        ("message_too_large", topics.GROUND_TRUTH, 0), ("message_too_large", topics.UPDATES, 1)]
    assert f"over the limit of {limit}" in r.problem_list[1].detail
    with pytest.raises(ValueError, match="max_objects_per_update must be an integer >= 1, got 0"):
        LogLimits(max_objects_per_update=0)
    with pytest.raises(ValueError, match="got True"):
        LogLimits(max_message_bytes=True)


def test_bad_ground_truth_objects_and_relations_are_skipped(tmp_path):
    gt = json.loads(encode_scene(_gt()))
    gt["objects"][2]["box"]["size"] = [0.5, -1.0, 0.5]  # id 19
    gt["objects"].append(dict(gt["objects"][0]))  # id 41 again
    gt["relations"].append([41, 3, 1234])
    path = tmp_path / "g.mcap"
    with SessionWriter(path) as w:
        w.write_metadata(_metadata())
        w.write(topics.GROUND_TRUTH, json.dumps(gt).encode(), 0, 0)
    r = LogReader(path)
    with pytest.warns(LogValueWarning, match="in the ground truth"):
        scene = r.ground_truth
    assert [o.id for o in scene.objects] == [41, 7, 3, 88, 12]
    assert [rel.to_list() for rel in scene.relations] == [[41, 4, 7], [88, 6, 12]]  # 19-3 lost its end
    assert [p.kind for p in r.problem_list] == ["bad_size", "duplicate_id", "dangling_relation", "dangling_relation"]


def test_strict_decoding_raises_and_names_the_value():
    m = _msg([41, 7], 0, 0)
    m["new_objects"][1]["box"]["size"][0] = -2
    with pytest.raises(ValueError, match=r"object 7: size must be > 0 m on every axis, got \[-2.0"):
        decode_update(m)
    problems = []
    u, seq, t = decode_update(m, problems)
    assert [o.id for o in u.new_objects] == [41] and [p.kind for p in problems] == ["bad_size"]
    m["step"] = 2.5
    with pytest.raises(BadMessageError, match="step must be an integer, got 2.5"):
        decode_update(m, [])
    with pytest.raises(BadMessageError, match="malformed_json"):
        decode_update(b"[1, 2")


def test_evaluator_counts_what_was_skipped_and_never_scores_it(tmp_path):
    msgs, kept, expected = _defects()
    with pytest.warns(UserWarning, match=r"bad_size: 2"):
        ses = load_session(_write(tmp_path / "v.mcap", msgs))
    res = evaluate_session(ses, ReceivedBoxGenerator(), "place", AssetDatabase([]), config=EvalConfig(n_points=10, warmup=False))
    s = res.summary
    assert s["problems"] == len(expected)
    assert s["n_messages_refused"] == 3 and s["n_objects_skipped"] == 9 and s["n_relations_skipped"] == 5
    assert s["problem_kinds"].startswith("bad_field:2,too_many_objects:1,bad_id:3")
    assert set(res.updates["sequence"]) == set(kept)
    assert sorted(res.updates["n_placed"]) == sorted(len(v) for v in kept.values())
    placed = {i for v in kept.values() for i in v}
    assert set(res.objects.loc[~res.objects["missing"], "object_id"]) == placed  # 500 is never scored


def test_hand_built_session_screens_objects_outside_the_ground_truth():
    gt = _gt()
    by = gt.object_by_id()
    stray = SceneObject(77, "chair", Box([1, 1, 0.5], [0.5, 0.5, 1.0], 0.0))
    arrivals = [Arrival(IncrementalUpdate("room-9", 0, [by[41], stray], [Relation(41, 0, 77)]), 0, 5, 0),
                Arrival(IncrementalUpdate("room-9", 1, [by[41], by[7]], []), 10, 15, 1)]
    with pytest.warns(UserWarning, match="3 objects or relations skipped"):
        ses = SessionData("s", gt, arrivals)
    assert [[o.id for o in a.update.new_objects] for a in ses.arrivals] == [[41], [7]]
    assert ses.arrivals[0].update.new_relations == []
    assert ses.problem_counts == {"redelivered_id": 1, "not_in_ground_truth": 1, "dangling_relation": 1}


def test_summary_counters_are_zero_for_a_clean_session():
    gt = _gt()
    by = gt.object_by_id()
    ses = SessionData("s", gt, [Arrival(IncrementalUpdate("room-9", 0, [by[41]], []), 0, 5, 0)], sent=1)
    s = evaluate_session(ses, ReceivedBoxGenerator(), "place", AssetDatabase([]), config=EvalConfig(n_points=10, warmup=False)).summary
    assert (s["problems"], s["problem_kinds"], s["n_objects_skipped"]) == (0, "", 0)
    assert s["n_sent"] == 1 and s["link_stats_complete"] is True and not math.isnan(s["link_lost_fraction"])
