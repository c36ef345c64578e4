"""Tests of session recording and the record / inspect commands."""

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from inc3d.datasets.fake import fake_scene
from inc3d.datasets.sgfront import write_sgfront
from teleop_sim.cli import main
from teleop_sim.link import LinkConfig
from teleop_sim.link.streams import StreamSpec
from teleop_sim.log import LogReader, topics
from teleop_sim.inspect import summarise_log
from teleop_sim.record import SessionConfig, record_session
from teleop_sim.robot import PerceptionNoise, RobotConfig

REPO = Path(__file__).resolve().parents[1]
SMALL_STREAMS = (StreamSpec("rgbd_raw", 1_536_000, 30.0), StreamSpec("pointcloud", 320_000, 10.0))


def _scene(seed=0, n=14):
    return fake_scene(seed=seed, n_objects=n, feature_dim=8, room_type="bedroom", relation_radius=3.0)


def _lossy_config(**kw):
    link = LinkConfig(model="netem", rate_mbps=2.0, delay_ms=30, jitter_ms=5, loss="bernoulli", loss_rate=0.3)
    return SessionConfig(link=link, perception_mode="oracle", streams=SMALL_STREAMS,
                         robot=RobotConfig(stress_rate_hz=30.0), **kw)


def test_session_round_trip_with_losses(tmp_path):
    scene = _scene()
    res = record_session(scene, tmp_path / "s.mcap", _lossy_config(), seed=4)
    r = LogReader(tmp_path / "s.mcap", validate_schema=True)
    assert r.problems == 0
    stats = r.link_stats()
    assert len(stats) == res.updates_sent >= 3  # every update has its statistics, lost ones too
    lost = {d["sequence"] for d in stats if d["lost"]}
    got = r.updates()
    assert len(got) == res.updates_delivered == res.updates_sent - len(lost)
    assert {g.sequence for g in got}.isdisjoint(lost)
    arrivals = [g.arrival_time_ns for g in got]
    assert arrivals == sorted(arrivals)
    by_seq = {d["sequence"]: d for d in stats}
    for g in got:
        d = by_seq[g.sequence]
        assert d["arrival_time_ns"] == g.arrival_time_ns and d["send_time_ns"] == g.send_time_ns
        assert d["delay_ns"] == g.arrival_time_ns - g.send_time_ns > 30_000_000 - 5_000_001
        assert d["wire_bytes"] == d["payload_bytes"] + 28 * d["packets"]
    for d in stats:
        if d["lost"]:
            assert d["arrival_time_ns"] is None and d["lost_packets"] >= 1
    gt = r.ground_truth
    assert gt.scene_id == scene.scene_id and len(gt) == len(scene)
    np.testing.assert_allclose(gt.objects[0].box.centre, scene.objects[0].box.centre, atol=1e-4)
    assert r.config["link"]["loss_rate"] == 0.3 and r.config["noise"]["position_sigma_m"] == 0.05
    assert r.config["robot"]["stress_rate_hz"] == 30.0 and r.config["source"] == "generated"
    frames = r.stream_frames()
    assert set(frames) == {"rgbd_raw", "pointcloud"}
    raw = frames["rgbd_raw"]
    assert (raw["frame_bytes"] == 1_536_000).all() and len(raw["send_time_ns"]) >= 3
    assert raw["lost"].mean() > 0.9  # 1045 packets at 30 % loss: essentially every raw frame is lost
    assert len(frames["pointcloud"]["send_time_ns"]) < len(raw["send_time_ns"])


def test_same_seed_same_bytes_other_seed_differs(tmp_path):
    scene = _scene(1)
    cfg = _lossy_config()
    record_session(scene, tmp_path / "a.mcap", cfg, seed=11)
    record_session(scene, tmp_path / "b.mcap", cfg, seed=11)
    record_session(scene, tmp_path / "c.mcap", cfg, seed=12)
    a, b, c = ((tmp_path / f"{x}.mcap").read_bytes() for x in "abc")
    assert a == b and a != c
    ma = [(m.topic, m.log_time_ns, m.data) for m in LogReader(tmp_path / "a.mcap").messages]
    mb = [(m.topic, m.log_time_ns, m.data) for m in LogReader(tmp_path / "b.mcap").messages]
    assert ma == mb


def test_interrupted_recording_leaves_no_file(tmp_path, monkeypatch):
    import teleop_sim.log.schemas as schemas  # record_session imports dumps from here when it runs

    calls = {"n": 0}
    real = schemas.dumps

    def flaky(obj):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(obj)

    monkeypatch.setattr(schemas, "dumps", flaky)
    with pytest.raises(KeyboardInterrupt):
        record_session(_scene(), tmp_path / "s.mcap", _lossy_config(), seed=0)
    assert list(tmp_path.iterdir()) == []


def test_reliable_transport_delivers_everything(tmp_path):
    cfg = SessionConfig(perception_mode="oracle", link=LinkConfig(model="netem", rate_mbps=5, delay_ms=20, loss="bernoulli", loss_rate=0.3,
                                        transport="reliable", rto_ms=50),
                        streams=(), robot=RobotConfig(stress_rate_hz=30.0), noise=PerceptionNoise.none())
    res = record_session(_scene(2), tmp_path / "s.mcap", cfg, seed=1)
    stats = LogReader(tmp_path / "s.mcap").link_stats()
    assert res.updates_delivered == res.updates_sent
    assert sum(d["retransmissions"] for d in stats) > 0


@pytest.fixture(scope="module")
def small_assets(tmp_path_factory):
    from teleop_sim.world.asset_library import build_asset_database

    d = tmp_path_factory.mktemp("assets")
    build_asset_database(0, per_class=1).save(d)
    return d


def test_record_and_inspect_commands(tmp_path, small_assets, capsys):
    out = tmp_path / "logs"
    rc = main(["record", "--perception", "oracle", "--category", "bedroom", "--sessions", "2", "--link", "trace", "--trace",
               str(_small_trace(tmp_path)), "--delay-ms", "20", "--seed", "3", "--out", str(out),
               "--assets", str(small_assets), "--streams", "rgbd_compressed", "--quiet"])
    assert rc == 0
    files = sorted(out.glob("*.mcap"))
    assert len(files) == 2 and "bedroom-test-00000" in files[0].name
    assert not list(out.glob("*.partial"))
    capsys.readouterr()
    assert main(["inspect", str(files[0])]) == 0
    text = capsys.readouterr().out
    for needle in ("/robot/updates", "teleop_sim.RobotUpdate", "json", "/link/stats",
                   "stream rgbd_compressed", "updates:", "duration:"):
        assert needle in text
    assert main(["inspect", "--json", str(files[0])]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["topics"]["/robot/updates"]["messages"] == s["updates"]["delivered"] > 0
    assert s["link"]["trace"].endswith("small.up") and s["problems"] == 0


def _small_trace(tmp_path):
    p = tmp_path / "small.up"
    p.write_text("\n".join(str(v) for v in range(1, 101)))  # 1 opportunity per ms, 12 Mbit/s
    return p


def test_record_from_sgfront_files_fills_assets_by_best_fit(tmp_path, small_assets, capsys):
    scenes = [_scene(s, 8) for s in range(2)]
    for s in scenes:
        for o in s.objects:
            o.asset_id, o.shape_feature = None, None
    write_sgfront(scenes, tmp_path / "sg", "bedroom", "test")
    rc = main(["record", "--perception", "oracle", "--scenes", str(tmp_path / "sg"), "--assets", str(small_assets), "--category", "bedroom",
               "--sessions", "0", "--link", "netem", "--rate-mbps", "8", "--streams", "none", "--no-noise",
               "--out", str(tmp_path / "logs"), "--quiet"])
    assert rc == 0
    files = sorted((tmp_path / "logs").glob("*.mcap"))
    assert len(files) == 2
    r = LogReader(files[0])
    assert r.config["source"] == "sgfront"
    assert all(o.asset_id is not None and o.shape_feature is not None for o in r.ground_truth.objects)
    # zero noise: the received shape features are the best-fit assets' features
    by_id = {o.id: o for o in r.ground_truth.objects}
    for g in r.updates():
        for o in g.update.new_objects:
            np.testing.assert_allclose(o.shape_feature, by_id[o.id].shape_feature, atol=1e-4)
    rc = main(["record", "--scenes", str(tmp_path / "nothing"), "--out", str(tmp_path / "x"), "--quiet"])
    assert rc == 2 and "does not exist" in capsys.readouterr().err


def test_help_lists_generated_options(capsys):
    for cmd in ("record", "inspect"):
        with pytest.raises(SystemExit) as e:
            main([cmd, "--help"])
        assert e.value.code == 0
    text = capsys.readouterr().out
    for flag in ("--trace", "--delay-ms", "--ge-p", "--queue-limit", "--transport", "--no-in-order",
                 "--position-sigma-m", "--size-sigma-rel", "--stress-rate-hz", "--relation-scope", "--json"):
        assert flag in text


def test_record_rejects_bad_options(tmp_path, capsys):
    assert main(["record", "--link", "netem", "--delay-ms", "-3", "--out", str(tmp_path), "--quiet"]) == 2
    assert "delay_ms must be a finite number >= 0, got -3" in capsys.readouterr().err
    assert main(["record", "--streams", "video", "--out", str(tmp_path), "--quiet"]) == 2
    assert "unknown stream(s) ['video']" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["record", "--link", "wifi"])
    assert "invalid choice: 'wifi'" in capsys.readouterr().err
    assert main(["inspect", str(tmp_path / "missing.mcap")]) == 2


def test_summary_counts_match_reader(tmp_path):
    record_session(_scene(), tmp_path / "s.mcap", _lossy_config(), seed=2)
    s = summarise_log(tmp_path / "s.mcap")
    r = LogReader(tmp_path / "s.mcap")
    assert s["updates"]["sent"] == len(r.link_stats())
    assert s["topics"][topics.STREAM_FRAMES]["messages"] == sum(1 for _ in r.iter_raw(topics.STREAM_FRAMES))
    assert s["streams"]["rgbd_raw"]["frames"] == len(r.stream_frames()["rgbd_raw"]["lost"])


CHECKER = REPO / "tools" / "mcap_check"


@pytest.mark.skipif(not (CHECKER / "node_modules" / "@mcap" / "core").is_dir() or shutil.which("node") is None,
                    reason="tools/mcap_check/node_modules not installed (run: cd tools/mcap_check && npm install)")
def test_independent_node_reader_checks_the_log(tmp_path):
    record_session(_scene(), tmp_path / "s.mcap", _lossy_config(), seed=5)
    out = subprocess.run(["node", str(CHECKER / "check.mjs"), str(tmp_path / "s.mcap")], capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["crc_ok"] is True
    assert report["profile"] == topics.PROFILE
    chans = {c["topic"]: c for c in report["channels"]}
    for topic, schema in topics.SCHEMA_NAMES.items():
        assert chans[topic]["schema_name"] == schema
        assert chans[topic]["schema_encoding"] == "jsonschema" and chans[topic]["message_encoding"] == "json"
    r = LogReader(tmp_path / "s.mcap")
    assert chans[topics.UPDATES]["messages"] == len(r.updates())
