"""Exact tests of session playback: ids that are not positions, predictions that differ from the
truth by hand-computed amounts, one object lost on the link and one received but never placed,
and the session's bandwidth, latency and rate from a fake clock."""

import math

import numpy as np
import pytest

from inc3d.assets import AssetDatabase
from inc3d.graph import Box, IncrementalUpdate, PlacedObject, Relation, Scene, SceneObject
from teleop_sim.evaluate import Arrival, EvalConfig, SessionData, evaluate_session

MS = 1_000_000
EMPTY_ASSETS = AssetDatabase([], {})  # every object is a box (no asset): the unit cube is placed


def _scene():
    objs = [SceneObject(230, "chair", Box([3.0, 1.0, 0.45], [0.5, 0.6, 0.9], 0.3)),
            SceneObject(17, "sofa", Box([1.0, 2.0, 0.4], [2.0, 0.9, 0.8], 0.0)),
            SceneObject(9, "lamp", Box([0.5, 3.5, 0.8], [0.3, 0.3, 1.6], 0.0)),
            SceneObject(4, "dining_table", Box([2.0, 2.0, 0.375], [1.6, 0.9, 0.75], math.radians(-175)))]
    rels = [Relation(230, 4, 4), Relation(17, 2, 230)]
    return Scene("room-e", "diningroom", objs, rels, [0, 0, 5, 4])


class Scripted:
    """Places given boxes for given ids; drops the ids in ``skip``; costs 2 ms per apply."""

    def __init__(self, clock, boxes, skip=()):
        self.clock, self.boxes, self.skip = clock, boxes, set(skip)
        self._scene = {}

    def reset(self, scene_id=None):
        self._scene = {}

    def apply(self, update):
        self.clock.now += 2 * MS
        out = []
        for o in update.new_objects:
            if o.id in self.skip:
                continue
            b = self.boxes.get(o.id, o.box)
            p = PlacedObject(o.id, o.cls, Box(np.array(b.centre, float), np.array(b.size, float), b.yaw), None)
            self._scene[o.id] = p
            out.append(p)
        return out

    def scene(self):
        return dict(self._scene)


class Clock:
    def __init__(self):
        self.now = 0

    def __call__(self):
        return self.now


def _run(pacing="realtime"):
    gt = _scene()
    by = gt.object_by_id()
    # step 0: sofa 17 and table 4; step 1: chair 230; step 2 (lamp 9) is lost on the link
    u0 = IncrementalUpdate("room-e", 0, [by[17], by[4]], [])
    u1 = IncrementalUpdate("room-e", 1, [by[230]], [Relation(230, 4, 4), Relation(17, 2, 230)])
    arrivals = [Arrival(u1, 40 * MS, 45 * MS, 1, 2500), Arrival(u0, 0, 30 * MS, 0, 1000)]
    session = SessionData("s-e", gt, arrivals, {"link": "test"}, sent=3)
    # sofa: centre off by (3, 0, -4) cm, size by (0, 12, -5) cm, yaw by +20 deg; table exact
    boxes = {17: Box([1.03, 2.0, 0.36], [2.0, 1.02, 0.75], math.radians(20)), 4: by[4].box}
    clock = Clock()
    gen = Scripted(clock, boxes, skip={230})  # the chair is received but never placed
    return evaluate_session(session, gen, "scripted", EMPTY_ASSETS, config=EvalConfig(pacing=pacing, n_points=200),
                            clock=clock)


def test_per_object_rows_are_paired_by_id_with_exact_errors():
    res = _run()
    obj = res.objects.set_index("object_id")
    assert list(res.objects["object_id"]) == [230, 17, 9, 4]  # ground-truth order
    assert obj.loc[17, "e_pos_cm"] == pytest.approx(5.0, abs=1e-9)
    assert obj.loc[17, "e_size_cm"] == pytest.approx(13.0, abs=1e-9)
    assert obj.loc[17, "e_ang_deg"] == pytest.approx(20.0, abs=1e-9)
    assert (obj.loc[4, "e_pos_cm"], obj.loc[4, "e_size_cm"], obj.loc[4, "e_ang_deg"]) == (0.0, 0.0, 0.0)
    assert obj.loc[4, "cd"] == 0.0 and obj.loc[4, "fscore"] == 1.0  # same mesh, same points
    assert obj.loc[17, "cd"] > 0.0
    assert obj.loc[17, "pred_cx"] == pytest.approx(1.03) and obj.loc[17, "pred_sy"] == pytest.approx(1.02)
    for i in (230, 9):
        assert obj.loc[i, "missing"] and math.isnan(obj.loc[i, "e_pos_cm"]) and obj.loc[i, "fscore"] == 0.0
    assert [bool(obj.loc[i, "received"]) for i in (230, 17, 9, 4)] == [True, True, False, True]


def test_session_summary_counts_and_units():
    s = _run().summary
    assert (s["n_objects_gt"], s["n_missing"], s["n_lost_link"], s["n_removed_noise"]) == (4, 2, 1, 0)
    assert (s["n_updates"], s["n_sent"]) == (2, 3)
    assert s["e_pos_cm"] == pytest.approx(2.5) and s["e_size_cm"] == pytest.approx(6.5)
    assert s["e_ang_deg"] == pytest.approx(10.0)
    assert s["wire_bytes_total"] == 3500 and s["bytes_per_update"] == 1750.0
    assert s["duration_s"] == pytest.approx(0.045)  # first send (0) to last arrival (45 ms)
    assert s["bandwidth_kbps"] == pytest.approx(3500 * 8 / 1e3 / 0.045)  # kilobits per second


def test_update_rows_realtime_timeline():
    u = _run().updates
    assert list(u["sequence"]) == [0, 1]  # arrival order
    assert list(u["start_ns"]) == [30 * MS, 45 * MS] and list(u["finish_ns"]) == [32 * MS, 47 * MS]
    assert list(u["latency_ns"]) == [32 * MS, 7 * MS] and list(u["queue_ns"]) == [0, 0]
    assert list(u["link_ns"]) == [30 * MS, 5 * MS]
    assert math.isnan(u["rate_hz"][0]) and u["rate_hz"][1] == pytest.approx(1e9 / (15 * MS))
    assert u["e_pos_cm"][0] == pytest.approx(2.5) and u["e_size_cm"][0] == pytest.approx(6.5)
    assert list(u["n_placed"]) == [2, 0] and list(u["n_scene"]) == [2, 2]
    afap = _run("afap").updates
    assert list(afap["start_ns"]) == [30 * MS, 32 * MS] and list(afap["latency_ns"]) == [32 * MS, 7 * MS]


def test_session_summary_timing_and_scene_means():
    res = _run()
    s, u = res.summary, res.updates
    assert s["compute_s_mean"] == pytest.approx(0.002) and s["compute_hz"] == pytest.approx(500.0)
    assert s["update_rate_hz"] == pytest.approx(1e9 / (15 * MS))
    assert s["latency_ms_p50"] == pytest.approx(19.5) and s["latency_ms_mean"] == pytest.approx(19.5)
    assert s["link_ms_p50"] == pytest.approx(17.5) and s["queue_ms_mean"] == 0.0
    obj = res.objects.set_index("object_id")
    # the scene means cover what has been placed (17 and 4), the object means every GT object
    assert u["scene_cd"][1] == pytest.approx((obj.loc[17, "cd"] + obj.loc[4, "cd"]) / 2)
    assert u["scene_fscore"][1] == pytest.approx((obj.loc[17, "fscore"] + 1.0) / 2)
    assert s["cd"] == pytest.approx(obj["cd"].mean()) and s["fscore"] == pytest.approx(obj["fscore"].mean())


def test_missing_node_noise_counts_exactly():
    from inc3d.noise import NoiseConfig

    gt = _scene()
    by = gt.object_by_id()
    u0 = IncrementalUpdate("room-e", 0, [by[17], by[4]], [])
    u1 = IncrementalUpdate("room-e", 1, [by[230]], [Relation(230, 4, 4)])
    session = SessionData("s-n", gt, [Arrival(u0, 0, 30 * MS, 0, 1000), Arrival(u1, 40 * MS, 45 * MS, 1, 2500)],
                          {}, sent=3)
    clock = Clock()
    res = evaluate_session(session, Scripted(clock, {}), "scripted", EMPTY_ASSETS, NoiseConfig("missing_node", 0.34),
                           EvalConfig(n_points=100), clock=clock)
    s, obj = res.summary, res.objects.set_index("object_id")
    assert (s["noise_items"], s["noise_corrupted"], s["n_removed_noise"]) == (3, 1, 1)  # floor(0.34 * 3)
    removed = [i for i in obj.index if obj.loc[i, "removed_by_noise"]]
    assert len(removed) == 1 and removed[0] in (17, 4, 230)
    assert obj.loc[removed[0], "missing"] and obj.loc[removed[0], "received"]
    assert (s["n_missing"], s["n_lost_link"]) == (2, 1)  # the removed one and the lamp never sent


def test_afap_rate_and_retrieval_accuracy():
    s = _run("afap").summary
    assert s["update_rate_hz"] == pytest.approx(500.0)  # 1 / mean compute (2 ms)
    r = _run().summary
    assert r["retrieval_acc"] == pytest.approx(0.5)  # 17 and 4 placed with the GT's (absent) asset; 2 missing
