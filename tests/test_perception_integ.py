"""Perception wired into recording, the log, the evaluator and the streams (issue 9 integration).

Pairing and counting are tested on hand-made sessions whose answer is known exactly; the
recording path on :mod:`fake_perception` (a stand-in with the pipeline's interface).
"""

import math
import warnings

import numpy as np
import pytest

import fake_perception
from inc3d.datasets.fake import fake_scene
from inc3d.graph import IncrementalUpdate
from inc3d.metrics import missing_object_metrics
from teleop_sim.evaluate import Arrival, SessionData, evaluate_session
from teleop_sim.evaluate.pairing import pair_nodes
from teleop_sim.evaluate.perception import drift_summary
from teleop_sim.evaluate.session import load_session
from teleop_sim.link.streams import MeasuredFrames, StreamSpec
from teleop_sim.log import LogReader, topics
from teleop_sim.log.perception import decode_depth_png, decode_png
from teleop_sim.record import PerceptionWarning, SessionConfig, record_session
from test_evaluate import ASSETS, MS, Passthrough, _scene

STREAMS = (StreamSpec("rgbd_raw", 1_536_000, 30.0), StreamSpec("pointcloud", 320_000, 30.0),
           StreamSpec("audio", 4000, 50.0))


@pytest.fixture
def fake_pipeline(monkeypatch):
    """Install the stand-in as ``teleop_sim.perception`` for the recorder."""
    monkeypatch.setitem(__import__("sys").modules, "teleop_sim.perception", fake_perception)
    return fake_perception


def _diag(node, true, t, cls="chair", est=None, vis=0.5):
    return {"node_id": node, "true_id": true, "true_class": None if true is None else cls, "est_class": est or cls,
            "visible_fraction": vis, "frames_seen": 3, "n_points": 100, "emit_frame": t, "emit_time_ns": t}


# -- pairing -------------------------------------------------------------------------------------
def test_pairing_counts_false_duplicate_and_missed_exactly():
    gt = [3, 7, 11, 20]
    diags = [_diag(50, 7, 10), _diag(42, 3, 10),  # same time: node id order, 42 first
             _diag(41, 7, 20),  # later node of object 7 (lower id, but later): duplicate
             _diag(60, None, 5),  # from no object
             _diag(61, 99, 30)]  # names an object the ground truth does not have
    p = pair_nodes(diags, gt)
    assert p.node_to_truth == {50: 7, 42: 3}
    assert p.duplicates == [41] and p.false_positives == [60, 61] and p.false_nodes == [41, 60, 61]
    assert p.missed == [11, 20]
    assert p.counts() == {"n_nodes_matched": 2, "n_false_positive": 2, "n_duplicate": 1, "n_false_nodes": 3,
                          "n_missed_perception": 2}
    assert p.truth_of(41) is None and p.truth_of(50) == 7 and p.truth_to_node == {7: 50, 3: 42}
    with pytest.raises(ValueError, match="node id 50 has two diagnostics"):
        pair_nodes(diags + [_diag(50, 11, 40)], gt)


def _rendered_session():
    """The evaluator's diningroom (GT ids 0..4) as a robot with its own ids saw it: object 4 never
    emitted, node 900 from nothing, node 905 a second node of object 1."""
    gt = _scene()
    by = gt.object_by_id()
    # robot ids: object 3 is node 2 and object 2 is node 77, so pairing by id would pair wrongly
    def node(t, nid):
        o = by[t]
        return type(o)(nid, o.cls, o.box, o.shape_feature, None)
    fp = type(by[0])(900, "chair", type(by[0].box)([9.0, 9.0, 0.45], [0.5, 0.5, 0.9], 0.0), by[1].shape_feature, None)
    dup = type(by[1])(905, "chair", type(by[1].box)(by[1].box.centre + 0.2, by[1].box.size, by[1].box.yaw),
                      by[1].shape_feature, None)
    ups = [IncrementalUpdate(gt.scene_id, 0, [node(0, 713), node(1, 402), fp], []),
           IncrementalUpdate(gt.scene_id, 1, [node(2, 77), node(3, 2), dup], [])]
    arrivals = [Arrival(u, k * 10 * MS, k * 10 * MS + 3 * MS, k, 100) for k, u in enumerate(ups)]
    diags = [_diag(713, 0, 0, "dining_table", vis=0.9), _diag(402, 1, 0, vis=0.4),
             _diag(900, None, 0), _diag(77, 2, 10 * MS, est="armchair", vis=0.2),
             _diag(2, 3, 10 * MS, "sofa", vis=1.0), _diag(905, 1, 10 * MS + 1, vis=0.1)]
    for d, o in zip(diags, [o for u in ups for o in u.new_objects]):
        d["est_box"] = {"centre": o.box.centre.tolist(), "size": o.box.size.tolist(), "yaw": o.box.yaw}
    frames = {"true_pose": np.array([[0, 0, 0], [3, 0, 0], [3, 4, 0]], float),
              "est_pose": np.array([[0, 0, 0], [3.1, 0, 0], [3.3, 4.4, 0.1]], float),
              "skipped": np.array([None, "inside object", None], dtype=object)}
    return SessionData("r0", gt, arrivals, {"category": "diningroom", "link": "ideal",
                                            "perception": {"mode": "rendered"}}, sent=2,
                       perception={"diagnostics": diags, "frames": frames})


def test_evaluation_pairs_through_diagnostics_not_ids():
    res = evaluate_session(_rendered_session(), Passthrough(ASSETS), "passthrough", ASSETS)
    s = res.summary
    assert (s["n_false_positive"], s["n_duplicate"], s["n_false_nodes"], s["n_missed_perception"]) == (1, 1, 2, 1)
    assert s["n_nodes_matched"] == 4 and s["n_nodes_emitted"] == 6 and s["n_missing"] == 1 and s["n_lost_link"] == 0
    o = res.objects.set_index("object_id")
    assert o["node_id"].tolist()[:4] == [713, 402, 77, 2] and o.loc[4, "node_id"] is __import__("pandas").NA
    assert not o.loc[4, "perceived"] and o.loc[4, "missing"] and not o.loc[4, "received"]
    # misses follow the missing-object rule: one point at the GT centre, F-score 0
    assert o.loc[4, "fscore"] == 0.0 and math.isnan(o.loc[4, "e_pos_cm"])
    assert o.loc[4, "cd"] > 0
    # matched nodes carry the exact estimates: zero layout error, the same asset, CD 0
    for t in range(4):
        assert o.loc[t, "e_pos_cm"] == 0.0 and o.loc[t, "e_ang_deg"] == 0.0 and o.loc[t, "cd"] == 0.0
    assert s["e_pos_cm"] == 0.0  # the duplicate (20 cm off) and the false node are scored against nothing
    n = res.nodes.set_index("node_id")
    assert n.loc[905, "status"] == "duplicate" and n.loc[900, "status"] == "false_positive"
    assert n.loc[77, "misclassified"] and not n.loc[402, "misclassified"]
    assert n.loc[905, "e_pos_cm"] == pytest.approx(100 * 0.2 * math.sqrt(3), abs=1e-6)
    assert s["perc_misclass_rate"] == 0.25  # 1 of 4 matched nodes
    assert s["perc_drift_final_m"] == pytest.approx(0.5) and s["perc_path_m"] == pytest.approx(7.0)
    assert s["perc_drift_per_m"] == pytest.approx(0.5 / 7.0) and s["perc_n_frames_skipped"] == 1
    assert s["perc_drift_final_deg"] == pytest.approx(math.degrees(0.1))


def test_missing_rule_value_of_a_miss_is_the_metrics_one():
    res = evaluate_session(_rendered_session(), Passthrough(ASSETS), "passthrough", ASSETS)
    from teleop_sim.evaluate.playback import EvalConfig, _gt_points
    cfg = EvalConfig()
    gt4 = _scene().object_by_id()[4]
    cd, f = missing_object_metrics(_gt_points(gt4, ASSETS, cfg.n_points, cfg.seed), gt4.box.centre)
    row = res.objects.set_index("object_id").loc[4]
    assert row["cd"] == pytest.approx(cd) and row["fscore"] == f == 0.0


def test_oracle_session_keeps_identity_pairing():
    from test_evaluate import _session
    res = evaluate_session(_session(), Passthrough(ASSETS), "passthrough", ASSETS)
    s = res.summary
    assert s["perception"] == "oracle" and s["n_false_nodes"] == 0 and s["n_missed_perception"] == 0
    assert res.objects["node_id"].tolist() == res.objects["object_id"].tolist() and res.nodes.empty


def test_drift_summary_without_frames_is_nan():
    d = drift_summary({})
    assert math.isnan(d["drift_final_m"]) and d["n_frames"] == 0


# -- recording a rendered session ---------------------------------------------------------------
def _room():
    return fake_scene(seed=2, n_objects=9, feature_dim=8, room_type="bedroom", relation_radius=3.0)


def test_rendered_log_round_trips_diagnostics_frames_sample_and_measured_streams(tmp_path, fake_pipeline):
    scene = _room()
    cfg = SessionConfig(perception_mode="rendered", streams=STREAMS)
    perceived = fake_pipeline.perceive_session(scene, None, seed=11)
    record_session(scene, tmp_path / "r.mcap", cfg, seed=5, perceived=perceived)
    r = LogReader(tmp_path / "r.mcap", validate_schema=True)
    assert r.problems == 0 and r.config["format_version"] == topics.FORMAT_VERSION == 2
    meta = r.config["perception"]
    assert meta["mode"] == "rendered" and meta["config"] == fake_pipeline.PerceptionConfig().to_dict()
    assert meta["counters"] == {"frames_skipped_inside_object": 1} and meta["n_nodes"] == len(perceived.diagnostics)
    nodes = r.perception_nodes()
    assert len(nodes) == len(perceived.diagnostics) == 10
    sent = {o.id: (o, u.step) for u in (s.update for s in perceived.updates) for o in u.new_objects}
    for d, want in zip(nodes, sorted(perceived.diagnostics, key=lambda d: (d.emit_time_ns, d.node_id))):
        for k in ("node_id", "true_id", "true_class", "est_class", "frames_seen", "n_points", "emit_frame",
                  "emit_time_ns"):
            assert d[k] == getattr(want, k), k
        assert d["visible_fraction"] == round(want.visible_fraction, 4)
        o, step = sent[want.node_id]
        assert d["step"] == step
        np.testing.assert_allclose(d["est_box"]["centre"], o.box.centre, atol=5e-5)
    assert sum(d["true_id"] is None for d in nodes) == 1
    fr = r.perception_frames()
    assert fr["index"].tolist() == [f.index for f in perceived.frames]
    np.testing.assert_allclose(fr["est_pose"], [f.est_pose for f in perceived.frames], atol=5e-5)
    assert fr["skipped"].tolist() == [f.skipped for f in perceived.frames]
    depth = decode_depth_png(r.attachments[topics.SAMPLE_DEPTH_ATTACHMENT][1])
    want = perceived.sample_frame["depth"]
    assert np.isnan(depth[0, 0]) and np.nanmax(np.abs(depth - want)) <= 0.0005 + 1e-7
    assert np.array_equal(decode_png(r.attachments[topics.SAMPLE_COLOUR_ATTACHMENT][1]), perceived.sample_frame["colour"])
    ins = decode_png(r.attachments[topics.SAMPLE_INSTANCE_ATTACHMENT][1]).astype(np.int64) - 1
    assert np.array_equal(ins, perceived.sample_frame["instance"])
    # streams: measured per-frame bytes at the measured times and rate; a stream the robot did not
    # measure keeps its nominal size
    sf = r.stream_frames()
    for name in ("rgbd_raw", "pointcloud"):
        assert sf[name]["frame_bytes"].tolist() == perceived.stream_frame_bytes[name].tolist()
        assert sf[name]["send_time_ns"].tolist() == perceived.stream_frame_times_ns.tolist()
        assert float(sf[name]["rate_hz"]) == 10.0
    assert set(sf["audio"]["frame_bytes"].tolist()) == {4000} and float(sf["audio"]["rate_hz"]) == 50.0
    meta_streams = {d["name"]: d for d in r.config["streams"]}
    assert meta_streams["pointcloud"]["frame_bytes_source"] == "measured"
    assert meta_streams["pointcloud"]["frame_bytes"] == round(perceived.stream_frame_bytes["pointcloud"].mean())
    assert meta_streams["audio"]["frame_bytes_source"] == "nominal"
    # the operator's updates carry robot ids only
    got = {o.id for u in r.updates() for o in u.update.new_objects}
    assert got == set(sent) and not got & {o.id for o in scene.objects}


def test_rendered_recording_is_deterministic_and_evaluable(tmp_path, fake_pipeline):
    scene = _room()
    cfg = SessionConfig(perception_mode="rendered", streams=STREAMS[:1])
    record_session(scene, tmp_path / "a.mcap", cfg, seed=5)
    record_session(scene, tmp_path / "b.mcap", cfg, seed=5)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    s = load_session(tmp_path / "a.mcap")
    assert s.perception_mode == "rendered" and len(s.perception["diagnostics"]) == 10
    p = s.pairing()
    assert p.counts() == {"n_nodes_matched": 8, "n_false_positive": 1, "n_duplicate": 1, "n_false_nodes": 2,
                          "n_missed_perception": 1}


def test_nothing_confirmed_records_an_empty_session_with_a_warning(tmp_path, fake_pipeline):
    scene = _room()
    cfg = SessionConfig(perception_mode="rendered", perception=fake_pipeline.PerceptionConfig(confirm_nothing=True),
                        streams=())
    with pytest.warns(PerceptionWarning, match="no node was ever confirmed"):
        res = record_session(scene, tmp_path / "e.mcap", cfg, seed=1)
    assert res.updates_sent == 0
    r = LogReader(tmp_path / "e.mcap")
    assert r.updates() == [] and r.config["perception"]["warnings"] == ["no node was ever confirmed: empty session"]
    s = load_session(tmp_path / "e.mcap")  # an empty rendered session is evaluable: everything missed
    assert s.arrivals == [] and s.pairing().missed == sorted(o.id for o in scene.objects)


def test_perception_config_needs_rendered_mode_and_modes_are_checked():
    with pytest.raises(ValueError, match="perception mode must be one of: rendered, oracle; got 'lidar'"):
        SessionConfig(perception_mode="lidar")
    with pytest.raises(ValueError, match="applies to rendered perception only"):
        SessionConfig(perception_mode="oracle", perception=fake_perception.PerceptionConfig())


def test_measured_frames_are_checked():
    with pytest.raises(ValueError, match=r"frame_bytes\['x'\] must be \(2,\) integers >= 0, got shape \(2,\) "
                                         r"dtype int64, min -1"):
        MeasuredFrames(np.array([0, 10]), {"x": np.array([5, -1])})
    with pytest.raises(ValueError, match=r"must be \(2,\) integers >= 0, got shape \(3,\)"):
        MeasuredFrames(np.array([0, 10]), {"x": np.array([5, 1, 2])})
    MeasuredFrames(np.array([0, 10]), {"x": np.array([5, 0])})  # an empty point cloud is a frame
    with pytest.raises(ValueError, match="non-decreasing"):
        MeasuredFrames(np.array([10, 0]), {})
    assert MeasuredFrames(np.array([0, 100_000_000, 200_000_000]), {}).rate_hz() == 10.0


def test_version_1_log_still_reads_as_oracle(tmp_path):
    from test_log import _metadata
    from inc3d.datasets.fake import fake_scene as fs
    from teleop_sim.log import SessionWriter
    from teleop_sim.log.schemas import encode_scene, encode_update
    sc = fs(seed=1, n_objects=4, feature_dim=8)
    with SessionWriter(tmp_path / "v1.mcap") as w:
        w.write_metadata(_metadata(version=1))
        w.write(topics.GROUND_TRUTH, encode_scene(sc), 0, 0)
        w.write(topics.UPDATES, encode_update(IncrementalUpdate(sc.scene_id, 0, sc.objects, []), 0, 5), 9, 5, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = load_session(tmp_path / "v1.mcap")
    assert s.config["format_version"] == 1 and s.perception_mode == "oracle"
    assert s.perception["diagnostics"] == [] and s.pairing().identity


# -- the report --------------------------------------------------------------------------------------
def test_report_has_a_perception_section_from_the_results(tmp_path):
    from teleop_sim.evaluate import EvalConfig, SweepConfig, read_results, run_sweep
    from teleop_sim.log.perception import encode_sample_frame
    from teleop_sim.report import build_report
    from teleop_sim.report.perception import counts_table, visibility_table
    from test_evaluate import _session

    rendered = _rendered_session()
    sample = fake_perception.perceive_session(_room(), None).sample_frame
    rendered.perception["attachments"] = {k: ("image/png", v) for k, v in encode_sample_frame(sample).items()}
    rendered.config["streams"] = [{"name": "rgbd_raw", "frame_bytes": 9000, "rate_hz": 10.0,
                                   "frame_bytes_source": "measured"}]
    rendered.streams = {"rgbd_raw": {"bytes_per_msg": 9000.0, "wire_bytes_per_msg": 9200.0, "rate_hz": 10.0,
                                     "frames": 4, "lost": 0, "offered_kbps": 700.0, "latencies_ns": [MS, 2 * MS]}}
    oracle = _session(sid="o0")
    oracle.config["link"] = "other"
    out = tmp_path / "results"
    assets_dir = str(ASSETS.save(tmp_path / "assets"))
    factory = lambda name, **kw: Passthrough(kw["assets"])  # noqa: E731
    run_sweep(SweepConfig([rendered, oracle], ["passthrough", "incremental3d"], out, eval=EvalConfig(n_points=50),
                          workers=0, method_factory=factory, assets_dir=assets_dir))
    t = read_results(out)
    assert len(t["nodes"]) == 6 and set(t["nodes"]["session"]) == {"r0"}  # one copy per session
    vt = visibility_table(t["nodes"]).set_index("visible fraction")
    # matched nodes: visible 0.9 / 0.4 / 0.2 / 1.0 -> bins [0.75, 1] x2, [0.25, 0.5) x1, [0, 0.25) x1
    assert vt["nodes"].tolist() == [1, 1, 0, 2, 4]
    assert vt.loc["[0.00, 0.25)", "misclassified %"] == 100.0 and vt.loc["all", "misclassified %"] == 25.0
    ct = counts_table(t["sessions"], t["nodes"]).iloc[0]
    assert (ct["GT objects"], ct["nodes emitted"], ct["matched"], ct["false positives"], ct["duplicates"],
            ct["missed"]) == (5, 6, 4, 1, 1, 1)
    assert ct["drift final cm"] == pytest.approx(50.0) and ct["drift cm/m"] == pytest.approx(50.0 / 7.0)
    readme = build_report(out, "perc", tmp_path / "reports")
    text = readme.read_text()
    assert "| ideal | raw RGB-D 10 Hz (measured) | 9000.0 |" in text
    assert "## Perception (the robot side)" in text and "trained on sequences of the **oracle** robot" in text
    assert "1 sessions recorded with `--perception rendered` (of 2)" in text
    for fn in ("perception_errors.png", "perception_colour.png", "perception_depth.png"):
        assert f"]({fn})" in text and (readme.parent / fn).stat().st_size > 50
    assert (readme.parent / "perception_colour.png").read_bytes() == \
        rendered.perception["attachments"][topics.SAMPLE_COLOUR_ATTACHMENT][1]


def test_report_of_oracle_sessions_says_there_is_no_perception(tmp_path):
    from teleop_sim.evaluate import EvalConfig, SweepConfig, run_sweep
    from teleop_sim.report import build_report
    from test_evaluate import _session

    out = tmp_path / "results"
    run_sweep(SweepConfig([_session(sid="o1")], ["passthrough"], out, eval=EvalConfig(n_points=30), workers=0,
                          method_factory=lambda name, **kw: Passthrough(kw["assets"]),
                          assets_dir=str(ASSETS.save(tmp_path / "assets"))))
    text = build_report(out, "o", tmp_path / "reports").read_text()
    assert "All 1 sessions used the oracle robot" in text


# -- command line ------------------------------------------------------------------------------------
def test_record_cli_perception_options_and_refusals(tmp_path, capsys, fake_pipeline):
    from teleop_sim.cli import main
    from teleop_sim.world.asset_library import build_asset_database

    with pytest.raises(SystemExit):
        main(["record", "--help"])
    text = capsys.readouterr().out
    for flag in ("--perception {rendered,oracle}", "--stream-rate-hz", "--drop-objects", "--confirm-nothing",
                 "--position-sigma-m", "rendered perception (--perception rendered)"):
        assert flag in text
    assert main(["record", "--perception", "oracle", "--drop-objects", "2", "--out", str(tmp_path), "--quiet"]) == 2
    assert ("--drop-objects set the rendered robot and need --perception rendered (got --perception oracle)"
            in capsys.readouterr().err)
    assert main(["record", "--position-sigma-m", "0.1", "--out", str(tmp_path), "--quiet"]) == 2
    assert "--position-sigma-m set the oracle robot's noise and need --perception oracle" in capsys.readouterr().err
    assert main(["record", "--no-noise", "--out", str(tmp_path), "--quiet"]) == 2
    assert "--no-noise set the oracle robot's noise" in capsys.readouterr().err
    assert main(["record", "--stream-rate-hz", "-1", "--out", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "stream_rate_hz must be > 0, got -1.0" in err
    with pytest.raises(SystemExit):
        main(["record", "--perception", "lidar"])
    assert "invalid choice: 'lidar'" in capsys.readouterr().err
    assets = build_asset_database(0, per_class=1).save(tmp_path / "assets")
    rc = main(["record", "--category", "bedroom", "--sessions", "1", "--drop-objects", "2", "--stream-rate-hz", "5",
               "--assets", str(assets), "--out", str(tmp_path / "logs"), "--quiet"])
    assert rc == 0
    (log,) = sorted((tmp_path / "logs").glob("*.mcap"))
    r = LogReader(log)
    assert r.config["perception"]["mode"] == "rendered"
    assert r.config["perception"]["config"]["drop_objects"] == 2 and r.config["perception"]["config"]["stream_rate_hz"] == 5
    assert {d["name"]: d["rate_hz"] for d in r.config["streams"]} == {"rgbd_raw": 5.0, "rgbd_compressed": 5.0,
                                                                      "pointcloud": 5.0}
    assert load_session(log).pairing().counts()["n_missed_perception"] == 2


def test_option_types_of_optional_and_compound_fields():
    from dataclasses import dataclass as dc
    from dataclasses import fields

    from teleop_sim.record import _option_type

    @dc
    class C:
        a: float | None = None
        b: int | None = None
        c: tuple = (1, 2)
        d: bool = False
        e: str = "x"

    assert [_option_type(f) for f in fields(C)] == [float, int, None, bool, str]


def test_run_perception_flag_and_check():
    from teleop_sim.cli import build_parser
    from teleop_sim.run import RunConfig, config_from_args

    args = build_parser().parse_args(["run", "--quick", "--perception", "oracle"])
    assert config_from_args(args).perception == "oracle"
    assert config_from_args(build_parser().parse_args(["run", "--quick"])).perception == "rendered"
    with pytest.raises(ValueError, match="unknown perception 'lidar'; expected one of: rendered, oracle"):
        RunConfig(perception="lidar")


def test_inspect_shows_the_perception(tmp_path, fake_pipeline, capsys):
    from teleop_sim.cli import main

    record_session(_room(), tmp_path / "r.mcap", SessionConfig(perception_mode="rendered", streams=STREAMS[:1]), seed=5)
    assert main(["inspect", str(tmp_path / "r.mcap")]) == 0
    text = capsys.readouterr().out
    assert "perception: rendered; 10 nodes emitted (1 from no object)" in text
    assert "sample_frame/colour.png" in text and "/perception/nodes" in text


def test_sweep_and_report_over_an_empty_rendered_session_and_a_normal_one(tmp_path, fake_pipeline):
    """A rendered session where nothing was confirmed has no updates: its units still concatenate
    with the others (same column types) and the report builds, every object of it missed."""
    from teleop_sim.evaluate import EvalConfig, SweepConfig, read_results, run_sweep
    from teleop_sim.report import build_report
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_split

    lib = build_asset_database(seed=1, per_class=1)
    rooms = generate_split("bedroom", "test", 2, 5, lib)
    empty = SessionConfig(perception_mode="rendered", streams=(),
                          perception=fake_pipeline.PerceptionConfig(confirm_nothing=True))
    with pytest.warns(PerceptionWarning):
        record_session(rooms[0], tmp_path / "logs" / "empty.mcap", empty, seed=1, assets=lib)
    record_session(rooms[1], tmp_path / "logs" / "full.mcap", SessionConfig(perception_mode="rendered", streams=()),
                   seed=2, assets=lib)
    out = tmp_path / "results"
    res = run_sweep(SweepConfig([tmp_path / "logs" / "empty.mcap", tmp_path / "logs" / "full.mcap"],
                                ["passthrough"], out, eval=EvalConfig(n_points=30), workers=0,
                                assets_dir=str(lib.save(tmp_path / "assets"))))
    assert res.failed == {}
    t = read_results(out)
    s = t["sessions"].set_index("session")
    assert s.loc["empty", "n_updates"] == 0 and s.loc["empty", "n_missing"] == len(rooms[0].objects)
    assert s.loc["empty", "n_missed_perception"] == len(rooms[0].objects) and s.loc["empty", "fscore"] == 0.0
    # nothing was sent, so its link statistics are complete (not reported as missing in the link table)
    assert bool(s.loc["empty", "link_stats_complete"]) and s.loc["empty", "n_sent"] == 0
    assert bool(s.loc["full", "link_stats_complete"]) and s.loc["full", "n_sent"] == s.loc["full", "n_updates"]
    assert set(t["updates"]["session"]) == {"full"} and len(t["objects"]) == len(rooms[0]) + len(rooms[1])
    assert "## Perception (the robot side)" in build_report(out, "e", tmp_path / "reports").read_text()
