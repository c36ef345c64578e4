import json
import math
import os

import numpy as np
import pandas as pd
import pytest
import trimesh

from inc3d.assets import AssetDatabase, AssetRecord, normalise_to_unit_box
from inc3d.graph import Box, IncrementalUpdate, PlacedObject, Relation, Scene, SceneObject
from inc3d.metrics import chamfer_distance
from inc3d.noise import NoiseConfig
from teleop_sim.evaluate import (Arrival, EvalConfig, EvaluationError, SessionData, SweepConfig, evaluate_session,
                                 read_results, run_sweep)

MS = 1_000_000


def _assets():
    recs, meshes = [], {}
    shapes = {"chair": [trimesh.creation.box(extents=(0.5, 0.5, 0.9)), trimesh.creation.cylinder(0.3, 0.9)],
              "dining_table": [trimesh.creation.box(extents=(1.6, 0.9, 0.75)), trimesh.creation.cone(0.6, 0.75)],
              "sofa": [trimesh.creation.capsule(1.0, 0.4), trimesh.creation.box(extents=(0.9, 2.0, 0.8))]}
    for cls, ms in shapes.items():
        for k, m in enumerate(ms):
            unit, ext = normalise_to_unit_box(m)
            aid = f"{cls}-{k}"
            recs.append(AssetRecord(aid, cls, k, 0, ext, np.array([k, len(recs), 0, 1], dtype=np.float32)))
            meshes[aid] = unit
    return AssetDatabase(recs, meshes)


ASSETS = _assets()


def _scene():
    objs = []
    specs = [("dining_table", "dining_table-0", (2.0, 2.0), (1.6, 0.9, 0.75), 0.0),
             ("chair", "chair-0", (2.0, 1.2), (0.5, 0.5, 0.9), math.pi / 2),
             ("chair", "chair-1", (2.0, 2.8), (0.5, 0.5, 0.9), -math.pi / 2),
             ("sofa", "sofa-1", (4.0, 2.0), (0.9, 2.0, 0.8), math.pi),
             ("sofa", "sofa-0", (0.5, 0.5), (1.0, 1.8, 0.8), 0.0)]
    for i, (cls, aid, xy, size, yaw) in enumerate(specs):
        objs.append(SceneObject(i, cls, Box([xy[0], xy[1], size[2] / 2], size, yaw), ASSETS[aid].feature, aid))
    rels = [Relation(1, 4, 0), Relation(2, 4, 0), Relation(3, 2, 0), Relation(4, 0, 3)]
    return Scene("room-0", "diningroom", objs, rels, [0, 0, 5, 4])


def _session(arrive_ms=(0, 10, 20), send_ms=(0, 10, 20), drop=(), sid="s0"):
    gt = _scene()
    groups = [[0, 1], [2, 3], [4]]
    arrivals, seen = [], set()
    by = gt.object_by_id()
    for step, ids in enumerate(groups):
        if step in drop:
            continue
        rels = [r for r in gt.relations if {r.subject, r.object} & set(ids)
                and {r.subject, r.object} <= seen | set(ids)]
        u = IncrementalUpdate(gt.scene_id, step, [by[i] for i in ids], rels)
        seen |= set(ids)
        arrivals.append(Arrival(u, send_ms[step] * MS, arrive_ms[step] * MS, step, 100 + step))
    return SessionData(sid, gt, arrivals, {"category": "diningroom", "link": "ideal"}, sent=3)


class FakeClock:
    """Integer-nanosecond clock that only moves when a generator 'works'."""

    def __init__(self):
        self.now = 0

    def __call__(self):
        return self.now


class Passthrough:
    """The robot's estimates placed as they arrive, retrieval by the sent descriptor (test-only)."""

    def __init__(self, assets, clock=None, cost_ns=0):
        self.assets, self.clock, self.cost_ns = assets, clock, cost_ns
        self._scene = {}

    def reset(self, scene_id=None):
        self._scene = {}

    def apply(self, update):
        if self.clock is not None:
            self.clock.now += self.cost_ns
        out = []
        for o in update.new_objects:
            rec = self.assets.retrieve(o.cls, o.shape_feature)
            p = PlacedObject(o.id, o.cls, Box(o.box.centre.copy(), o.box.size.copy(), o.box.yaw),
                             None if rec is None else rec.asset_id)
            self._scene[o.id] = p
            out.append(p)
        return out

    def scene(self):
        return dict(self._scene)


class Shifted(Passthrough):
    def apply(self, update):
        out = super().apply(update)
        for p in out:
            p.box = Box(p.box.centre + [0.03, 0.04, 0.0], p.box.size, p.box.yaw + math.radians(10))
            p.transform = p.box.transform()
        return out


class Crashing(Passthrough):
    def apply(self, update):
        if update.step == 1:
            raise RuntimeError("bad tensor shape")
        return super().apply(update)


CALLS = []


def factory(name, *, assets, checkpoint_dir, category):
    CALLS.append(name)
    if name == "boom":
        raise KeyboardInterrupt("simulated interruption")
    return {"passthrough": Passthrough, "shifted": Shifted, "crashing": Crashing}[name](assets)


def test_passthrough_zero_noise_ideal_link_is_exact():
    res = evaluate_session(_session(), Passthrough(ASSETS), "passthrough", ASSETS, config=EvalConfig(n_points=500))
    s = res.summary
    assert s["e_pos_cm"] == 0 and s["e_size_cm"] == 0 and s["e_ang_deg"] == 0
    assert s["fscore"] == 1.0 and s["retrieval_acc"] == 1.0 and s["n_missing"] == 0
    assert s["cd"] == 0.0  # same placed mesh, same sampling seed
    assert list(res.updates["n_placed"]) == [2, 2, 1]
    assert res.objects["same_asset"].all()
    assert list(res.updates["n_scene"]) == [2, 4, 5]
    assert (res.updates["cd"] == 0).all() and (res.updates["scene_fscore"] == 1).all()


def test_layout_errors_of_a_shifted_method():
    res = evaluate_session(_session(), Shifted(ASSETS), "shifted", ASSETS, config=EvalConfig(n_points=300))
    assert res.summary["e_pos_cm"] == pytest.approx(5.0)
    assert res.summary["e_ang_deg"] == pytest.approx(10.0)
    np.testing.assert_allclose(res.updates["e_pos_cm"], 5.0)
    assert res.summary["fscore"] < 1.0
    # the final scene's shape scores are those of each object's last placement
    assert res.updates["scene_cd"].iloc[-1] == pytest.approx(res.objects["cd"].mean())
    assert res.updates["scene_fscore"].iloc[-1] == pytest.approx(res.summary["fscore"])


def test_realtime_virtual_clock_exact_numbers():
    clock = FakeClock()
    # sends at 0/10/20 ms, arrive 5 ms later; the method takes 30 ms per update: it falls behind
    ses = _session(arrive_ms=(5, 15, 25))
    res = evaluate_session(ses, Passthrough(ASSETS, clock, 30 * MS), "slow", ASSETS,
                           config=EvalConfig(n_points=50), clock=clock)
    u = res.updates
    assert list(u["compute_ns"]) == [30 * MS] * 3
    assert list(u["start_ns"]) == [5 * MS, 35 * MS, 65 * MS]
    assert list(u["finish_ns"]) == [35 * MS, 65 * MS, 95 * MS]
    assert list(u["queue_ns"]) == [0, 20 * MS, 40 * MS]
    assert list(u["latency_ns"]) == [35 * MS, 55 * MS, 75 * MS]
    assert list(u["link_ns"]) == [5 * MS] * 3
    assert u["rate_hz"].iloc[1] == pytest.approx(1e9 / (30 * MS))
    assert res.summary["update_rate_hz"] == pytest.approx(2 * 1e9 / (60 * MS))
    assert res.summary["compute_hz"] == pytest.approx(1 / 0.03)
    assert res.summary["latency_ms_p50"] == pytest.approx(55.0)

    clock = FakeClock()  # a fast method keeps up: latency = link delay + compute
    fast = evaluate_session(ses, Passthrough(ASSETS, clock, 2 * MS), "fast", ASSETS,
                            config=EvalConfig(n_points=50), clock=clock)
    assert list(fast.updates["latency_ns"]) == [7 * MS] * 3 and fast.updates["queue_ns"].sum() == 0

    clock = FakeClock()  # as fast as possible: back to back, latency without queueing
    afap = evaluate_session(ses, Passthrough(ASSETS, clock, 30 * MS), "slow", ASSETS,
                            config=EvalConfig(pacing="afap", n_points=50), clock=clock)
    assert list(afap.updates["start_ns"]) == [5 * MS, 35 * MS, 65 * MS]
    assert list(afap.updates["latency_ns"]) == [35 * MS] * 3
    assert afap.summary["update_rate_hz"] == pytest.approx(1 / 0.03)


def test_lost_update_objects_count_as_missing():
    res = evaluate_session(_session(drop=(1,)), Passthrough(ASSETS), "passthrough", ASSETS,
                           config=EvalConfig(n_points=200))
    obj = res.objects.set_index("object_id")
    assert res.summary["n_missing"] == 2 and res.summary["n_lost_link"] == 2
    assert obj.loc[2, "missing"] and obj.loc[2, "fscore"] == 0.0 and math.isnan(obj.loc[2, "e_pos_cm"])
    assert res.summary["fscore"] == pytest.approx(3 / 5)
    assert res.summary["e_pos_cm"] == 0.0  # layout errors over the objects that exist
    # the missing object's CD is the one-point-at-centre CD, far above a generated object's
    assert obj.loc[2, "cd"] > 5 * obj.loc[0, "cd"]


def test_noise_on_load_is_seeded_and_counts():
    ses = _session()
    cfg = EvalConfig(n_points=100)
    a = evaluate_session(ses, Passthrough(ASSETS), "p", ASSETS, NoiseConfig("missing_node", 0.4, seed=1), cfg)
    b = evaluate_session(ses, Passthrough(ASSETS), "p", ASSETS, NoiseConfig("missing_node", 0.4, seed=1), cfg)
    assert a.summary["n_removed_noise"] == 2 == a.summary["n_missing"] and a.summary["noise_corrupted"] == 2
    pd.testing.assert_frame_equal(a.objects, b.objects)
    lab = evaluate_session(ses, Passthrough(ASSETS), "p", ASSETS, NoiseConfig("node_label", 1.0, seed=1), cfg)
    assert (lab.objects["pred_cls"] != lab.objects["gt_cls"]).all()
    assert set(lab.objects["pred_cls"]) <= set(ASSETS.classes)  # labels drawn from what the assets know
    assert lab.summary["e_pos_cm"] == 0 and lab.summary["retrieval_acc"] == 0.0
    assert len(ses.arrivals[0].update.new_objects) == 2  # the session itself is untouched


def test_ground_truth_assets_must_be_in_the_database():
    other = AssetDatabase([r for r in ASSETS.records if r.cls != "sofa"], {r.asset_id: ASSETS.mesh(r.asset_id)
                                                                         for r in ASSETS.records if r.cls != "sofa"})
    with pytest.raises(EvaluationError, match=r"2 ground-truth assets are not in the asset database .* 'sofa-0'"):
        evaluate_session(_session(), Passthrough(other), "p", other)


def test_config_errors():
    with pytest.raises(ValueError, match="unknown pacing 'slow'; expected one of: realtime, afap"):
        EvalConfig(pacing="slow")
    with pytest.raises(ValueError, match="n_points must be >= 1, got 0"):
        EvalConfig(n_points=0)
    with pytest.raises(ValueError, match="at least one method"):
        SweepConfig([_session()], [], "out")
    a = _session()
    with pytest.raises(EvaluationError, match="before its send time"):
        SessionData("x", a.ground_truth, [Arrival(a.arrivals[0].update, 10, 5)])


@pytest.fixture(scope="module")
def assets_dir(tmp_path_factory):
    return str(ASSETS.save(tmp_path_factory.mktemp("assets")))


def test_interrupted_sweep_resumes_without_recomputing(tmp_path, assets_dir):
    sessions = [_session(sid=f"s{i}") for i in range(3)]
    out = tmp_path / "res"
    CALLS.clear()
    # the second method of the second session interrupts the run
    interrupted = SweepConfig(sessions[:1], ["passthrough", "shifted"], out, eval=EvalConfig(n_points=50),
                              workers=0, method_factory=factory, assets_dir=assets_dir)
    run_sweep(interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(SweepConfig(sessions[1:2], ["passthrough", "boom"], out, eval=EvalConfig(n_points=50),
                              workers=0, method_factory=factory, assets_dir=assets_dir))
    done = sorted(p.name for p in (out / "units").iterdir())
    assert done == ["s0__passthrough__none__realtime", "s0__shifted__none__realtime",
                    "s1__passthrough__none__realtime"]  # no half-written unit
    mtimes = {p.name: (p / "session.json").stat().st_mtime_ns for p in (out / "units").iterdir()}
    CALLS.clear()
    full = SweepConfig(sessions, ["passthrough", "shifted"], out, eval=EvalConfig(n_points=50), workers=0,
                       method_factory=factory, assets_dir=assets_dir)
    res = run_sweep(full)
    assert sorted(res.skipped) == done and len(res.computed) == 3
    assert CALLS == ["shifted", "passthrough", "shifted"]
    for name, t in mtimes.items():
        assert (out / "units" / name / "session.json").stat().st_mtime_ns == t
    tables = read_results(out)
    assert len(tables["sessions"]) == 6 and len(tables["updates"]) == 18 and len(tables["objects"]) == 30
    summary = json.loads((out / "summary.json").read_text())
    assert summary["units"] == 6 and {g["method"] for g in summary["groups"]} == {"passthrough", "shifted"}
    assert pd.read_parquet(out / "sessions.parquet").shape[0] == 6
    CALLS.clear()
    again = run_sweep(full)
    assert again.computed == [] and CALLS == []


def test_sweep_on_local_processes(tmp_path, assets_dir):
    cfg = SweepConfig([_session(sid=f"p{i}") for i in range(2)], ["passthrough"], tmp_path, workers=2,
                      eval=EvalConfig(n_points=50), method_factory=factory, assets_dir=assets_dir)
    res = run_sweep(cfg)
    assert sorted(res.computed) == ["p0__passthrough__none__realtime", "p1__passthrough__none__realtime"]
    assert (read_results(tmp_path)["sessions"]["fscore"] == 1.0).all()


def test_sweep_on_local_dask_cluster(tmp_path, assets_dir):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(processes=False, n_workers=1, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        cfg = SweepConfig([_session(sid=f"d{i}") for i in range(2)], ["passthrough", "shifted"], tmp_path,
                          eval=EvalConfig(n_points=50), scheduler=cluster.scheduler_address, method_factory=factory,
                          assets_dir=assets_dir)
        res = run_sweep(cfg)
    assert len(res.computed) == 4 and not res.failed
    s = read_results(tmp_path)["sessions"].set_index(["session", "method"])
    assert s.loc[("d0", "shifted"), "e_pos_cm"] == pytest.approx(5.0)


def test_foxglove_export_full_scene_each_message(tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    from mcap.reader import make_reader

    from teleop_sim.evaluate.foxglove import export_session
    ses = _session()
    res = evaluate_session(ses, Passthrough(ASSETS), "passthrough", ASSETS,
                           config=EvalConfig(n_points=20, keep_trace=True))
    path = export_session(tmp_path / "s.mcap", ses, {"passthrough": res.trace}, ASSETS, meshes=True)
    schemas, counts = {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            schemas[schema.name] = json.loads(schema.data)
            msg = json.loads(message.data)
            jsonschema.validate(msg, schemas[schema.name])
            if channel.topic == "/generated/passthrough":
                counts.setdefault(channel.topic, []).append(len(msg["entities"]))
                assert msg["deletions"][0]["type"] == 1 and msg["entities"][0]["triangles"]
            elif channel.topic == "/ground_truth":
                assert len(msg["entities"]) == 5
    assert set(schemas) == {"foxglove.SceneUpdate", "foxglove.FrameTransform"}
    assert counts["/generated/passthrough"] == [2, 4, 5]  # the full current scene each time
    assert not list(tmp_path.glob("*.tmp-*"))


def _write_log(path, n_pad=0):
    from teleop_sim.log import SessionWriter, encode_scene, encode_update, topics
    ses = _session()
    md = {"format": topics.FORMAT_NAME, "format_version": str(topics.FORMAT_VERSION), "scene_id": "room-0",
          "room_type": "diningroom", "source": "test", "seed": "1", "link": json.dumps({"model": "ideal"}),
          "noise": "{}", "robot": "{}", "streams": "[]", "versions": "{}"}
    with SessionWriter(path, chunk_size=600) as w:  # tiny chunks: one or two messages each
        w.write_metadata(md)
        w.write(topics.GROUND_TRUTH, encode_scene(ses.ground_truth), 0, 0)
        for a in ses.arrivals:
            w.write(topics.UPDATES, encode_update(a.update, a.sequence, a.send_time_ns),
                    log_time_ns=a.arrival_time_ns, publish_time_ns=a.send_time_ns, sequence=a.sequence)
    return ses


def test_log_round_trip_and_truncated_log_yields_complete_part(tmp_path, assets_dir):
    from teleop_sim.evaluate import RecoveredLogWarning, load_session
    path = tmp_path / "full.mcap"
    _write_log(path)
    full = load_session(path)
    assert [a.sequence for a in full.arrivals] == [0, 1, 2] and full.problems == 0
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    part = full
    for n in range(len(data) - 1, 0, -60):  # cut from the end until an update is lost
        cut.write_bytes(data[:n])
        try:
            with pytest.warns(RecoveredLogWarning, match=r"recovered \d+ updates .* last complete chunk"):
                part = load_session(cut)
        except EvaluationError:
            continue
        if len(part.arrivals) < 3:
            break
    assert 1 <= len(part.arrivals) < 3
    assert [a.sequence for a in part.arrivals] == list(range(len(part.arrivals)))
    with pytest.warns(RecoveredLogWarning, match="recovered"):
        res = run_sweep(SweepConfig([str(cut)], ["passthrough"], tmp_path / "res", workers=0,
                                    eval=EvalConfig(n_points=30), method_factory=factory, assets_dir=assets_dir))
    s = read_results(tmp_path / "res")["sessions"].iloc[0]
    assert res.warnings and s["n_updates"] == len(part.arrivals) and s["n_missing"] > 0
    cut.write_bytes(data[:40])
    with pytest.raises(EvaluationError, match="nothing usable in log"):
        load_session(cut)
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(EvaluationError, match="nothing usable in log .*junk.mcap"):
        load_session(tmp_path / "junk.mcap")


def test_malformed_message_is_counted_and_skipped(tmp_path):
    from teleop_sim.evaluate import RecoveredLogWarning, load_session
    from teleop_sim.log import SessionWriter, encode_scene, encode_update, topics
    ses = _session()
    md = {"format": topics.FORMAT_NAME, "format_version": str(topics.FORMAT_VERSION), "scene_id": "room-0",
          "room_type": "diningroom", "source": "test", "seed": "1", "link": json.dumps({"model": "ideal"}),
          "noise": "{}", "robot": "{}", "streams": "[]", "versions": "{}"}
    with SessionWriter(tmp_path / "bad.mcap") as w:
        w.write_metadata(md)
        w.write(topics.GROUND_TRUTH, encode_scene(ses.ground_truth), 0, 0)
        for a in ses.arrivals:
            data = b"{not json" if a.sequence == 1 else encode_update(a.update, a.sequence, a.send_time_ns)
            w.write(topics.UPDATES, data, log_time_ns=a.arrival_time_ns, publish_time_ns=a.send_time_ns,
                    sequence=a.sequence)
    with pytest.warns(RecoveredLogWarning, match="recovered 2 updates .* 1 malformed"):
        got = load_session(tmp_path / "bad.mcap")
    assert [a.sequence for a in got.arrivals] == [0, 2] and got.problems == 1


def test_cli_evaluate_with_registered_passthrough(tmp_path, assets_dir):
    from teleop_sim.cli import main as cli_main
    _write_log(tmp_path / "a.mcap")
    out = tmp_path / "res"
    rc = cli_main(["evaluate", str(tmp_path), "--methods", "passthrough", "--out", str(out), "--assets", assets_dir,
                   "--workers", "0", "--points", "100", "--noise", "none", "--noise", "missing_node:0.4",
                   "--foxglove"])
    assert rc == 0
    s = read_results(out)["sessions"].set_index("noise")
    assert s.loc["none", "fscore"] == 1.0 and s.loc["none", "e_pos_cm"] == 0.0  # zero noise, ideal link
    assert s.loc["missing_node-0.40", "n_missing"] == 2
    assert (out / "foxglove" / "a__passthrough.mcap").is_file()
    assert cli_main(["evaluate", str(tmp_path / "nothing.mcap"), "--methods", "passthrough", "--out", str(out),
                     "--workers", "0"]) == 2
    assert cli_main(["evaluate", str(tmp_path), "--methods", "nope", "--out", str(tmp_path / "r2"),
                     "--assets", assets_dir, "--workers", "0"]) == 2
    assert not (tmp_path / "r2").exists()  # a bad method name fails before any unit runs


def test_units_of_another_results_version_are_recomputed(tmp_path, assets_dir):
    cfg = SweepConfig([_session(sid="v")], ["passthrough"], tmp_path, workers=0, eval=EvalConfig(n_points=20),
                      method_factory=factory, assets_dir=assets_dir)
    run_sweep(cfg)
    meta = tmp_path / "units" / "v__passthrough__none__realtime" / "session.json"
    d = json.loads(meta.read_text())
    meta.write_text(json.dumps({**d, "version": 0}))
    from teleop_sim.evaluate.sweep import load_units
    with pytest.warns(UserWarning, match="another results version"):
        assert load_units(tmp_path) == []
    res = run_sweep(cfg)
    assert res.computed == ["v__passthrough__none__realtime"]
    assert json.loads(meta.read_text())["version"] == d["version"]


def test_recorded_zero_noise_ideal_link_session_passthrough_is_exact(tmp_path):
    """End to end on the real recorder: perfect perception, ideal link -> zero layout error, F-score 1."""
    from teleop_sim.link import LinkConfig
    from teleop_sim.record import SessionConfig, record_session
    from teleop_sim.robot import PerceptionNoise
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_room
    db = build_asset_database(seed=0, per_class=2, classes=["double_bed", "nightstand", "wardrobe", "ceiling_lamp",
                                                            "lamp", "chair", "desk", "cabinet", "tv_stand"])
    scene = generate_room("bedroom", 3, db)
    log = tmp_path / "room.mcap"
    record_session(scene, log, SessionConfig(link=LinkConfig(model="ideal"), perception_mode="oracle", noise=PerceptionNoise.none(),
                                             streams=()), seed=1, assets=db)
    adir = str(db.save(tmp_path / "assets"))
    res = run_sweep(SweepConfig([str(log)], ["passthrough"], tmp_path / "res", workers=0, assets_dir=adir,
                                eval=EvalConfig(n_points=200)))
    assert not res.failed
    s = read_results(tmp_path / "res")["sessions"].iloc[0]
    assert s["link"] == "ideal" and s["n_objects_gt"] == len(scene.objects) and s["n_missing"] == 0
    assert s["e_pos_cm"] == pytest.approx(0, abs=0.01) and s["e_ang_deg"] == pytest.approx(0, abs=0.01)
    assert s["e_size_cm"] == pytest.approx(0, abs=0.01)  # the log stores 4 decimals
    assert s["fscore"] == 1.0 and s["retrieval_acc"] == 1.0 and s["latency_ms_p50"] < 5


def test_a_failing_method_fails_its_units_only(tmp_path, assets_dir):
    res = run_sweep(SweepConfig([_session(sid="c")], ["crashing", "passthrough"], tmp_path, workers=0,
                                eval=EvalConfig(n_points=20), method_factory=factory, assets_dir=assets_dir))
    assert res.computed == ["c__passthrough__none__realtime"]
    assert "method 'crashing' failed on c: RuntimeError: bad tensor shape" in res.failed["c__crashing__none__realtime"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert list(summary["failed"]) == ["c__crashing__none__realtime"]


def test_a_session_without_updates_collects_with_the_others(tmp_path, assets_dir):
    """A session that received no update (a rendered robot that emitted nothing) has an empty
    updates table whose identity columns keep their string dtype, so the sweep still collects."""
    full, empty = _session(sid="full-7"), _session(sid="empty-3")
    empty.arrivals = []
    res = run_sweep(SweepConfig([empty, full], ["passthrough"], tmp_path, eval=EvalConfig(n_points=50),
                                workers=0, method_factory=factory, assets_dir=assets_dir))
    assert not res.failed and len(res.computed) == 2
    tables = read_results(tmp_path)
    assert sorted(tables["sessions"]["session"]) == ["empty-3", "full-7"]
    assert list(tables["updates"]["session"].unique()) == ["full-7"] and len(tables["updates"]) == 3
    assert tables["objects"].groupby("session")["missing"].sum().to_dict() == {"empty-3": 5, "full-7": 0}
    assert pd.read_parquet(tmp_path / "updates.parquet")["session"].tolist() == ["full-7"] * 3
