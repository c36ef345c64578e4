"""``teleop-sim inspect``: every message decoded and checked; ``--validate`` names every problem."""

import json

import numpy as np
import pytest
from mcap.writer import Writer

from inc3d.datasets.fake import fake_scene
from inc3d.graph import Box, IncrementalUpdate, SceneObject
from teleop_sim.cli import main
from teleop_sim.inspect import summarise_log, validate_log
from teleop_sim.log import SessionWriter, encode_scene, encode_update, topics
from teleop_sim.log.schemas import schema_bytes
from teleop_sim.record import SessionConfig, record_session


def _update(step, ids):
    objs = [SceneObject(i, "chair", Box([i, 1.0, 0.45], [0.5, 0.5, 0.9], 0.1 * i), np.ones(4), None) for i in ids]
    return IncrementalUpdate("room-x", step, objs, [])


def _foreign_log(path):
    """A log written with the bare mcap package, as another robot stack would, with known defects."""
    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="their-robot", library="their-writer 0.1")
        w.add_metadata(topics.SESSION_METADATA, {"format": topics.FORMAT_NAME, "format_version": "1",
                                                 "room_type": "bedroom", "link": "{not json"})
        sid = w.register_schema("RobotUpdate", "jsonschema", schema_bytes("teleop_sim.RobotUpdate"))  # wrong name
        ch = w.register_channel(topics.UPDATES, "json", sid)
        ok = encode_update(_update(0, [5, 9]), 0, 1000)
        w.add_message(ch, log_time=2000, data=ok, publish_time=1000, sequence=0)
        w.add_message(ch, log_time=2500, data=encode_update(_update(1, [11]), 1, 3000), publish_time=3000,
                      sequence=1)  # arrives before it was sent
        bad = json.loads(encode_update(_update(2, [12, 13]), 2, 4000))
        bad["new_objects"][1]["box"]["size"][0] = -0.5
        w.add_message(ch, log_time=5000, data=json.dumps(bad).encode(), publish_time=4100, sequence=2)  # send time
        nan = json.loads(encode_update(_update(3, [14]), 2, 6000))
        nan["new_objects"][0]["box"]["yaw"] = float("nan")
        w.add_message(ch, log_time=7000, data=json.dumps(nan).encode(), publish_time=6000, sequence=2)  # repeats 2
        w.finish()
    return path


EXPECTED = [
    ("metadata", None, None, "metadata 'link' is not JSON"),
    ("bad_size", topics.UPDATES, 2, "object 13: size must be > 0 m"),
    ("non_finite", topics.UPDATES, 2, "object 14: yaw must be finite"),
    ("metadata", None, None, "required metadata key 'scene_id' is absent"),
    ("channel", topics.UPDATES, None, "schema name 'RobotUpdate', expected 'teleop_sim.RobotUpdate'"),
    ("malformed_json", topics.UPDATES, 2, "not RFC 8259 JSON"),
    ("time", topics.UPDATES, 1, "arrives at 2500 ns (log_time), before it was sent at 3000 ns"),
    ("time", topics.UPDATES, 2, "send_time_ns 4000 differs from the MCAP publish_time 4100"),
    ("sequence", topics.UPDATES, 2, "send counter 2 is used by 1 earlier updates"),
]


def test_validate_names_every_problem_of_a_foreign_log(tmp_path, capsys):
    path = _foreign_log(tmp_path / "theirs.mcap")
    problems = validate_log(path)
    assert len(problems) == len(EXPECTED)
    for p, (kind, topic, seq, text) in zip(problems, EXPECTED):
        assert (p.kind, p.topic, p.sequence) == (kind, topic, seq) and text in p.detail, str(p)
    assert main(["inspect", "--validate", str(path)]) == 1
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(EXPECTED) + 1 and out[-1].endswith("9 problems (metadata: 2, malformed_json: 1, "
                                                              "bad_size: 1, non_finite: 1, channel: 1, time: 2, "
                                                              "sequence: 1)")
    assert main(["inspect", "--validate", "--json", str(path)]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["valid"] is False and [p["kind"] for p in report["problems"]] == [e[0] for e in EXPECTED]


def test_a_recorded_log_is_valid_and_a_minimal_one_without_ground_truth_too(tmp_path, capsys):
    scene = fake_scene(seed=1, n_objects=9, feature_dim=8, room_type="bedroom", relation_radius=3.0)
    record_session(scene, tmp_path / "ours.mcap", SessionConfig(perception_mode="oracle", chunk_size=2000), seed=3)
    assert validate_log(tmp_path / "ours.mcap") == []
    assert main(["inspect", "--validate", str(tmp_path / "ours.mcap")]) == 0
    assert capsys.readouterr().out.strip().endswith("ours.mcap: valid")
    path = tmp_path / "minimal.mcap"
    with SessionWriter(path) as w:  # updates only: the ground truth is optional
        w.write_metadata({"format": topics.FORMAT_NAME, "format_version": "1", "scene_id": "room-x"})
        for k in range(3):
            w.write(topics.UPDATES, encode_update(_update(k, [10 + k]), k, 100 * k), 100 * k + 7, 100 * k, k)
    assert validate_log(path) == []


def test_validate_reports_damage_and_exit_status_two_for_unreadable_paths(tmp_path, capsys):
    scene = fake_scene(seed=2, n_objects=9, feature_dim=8, room_type="bedroom", relation_radius=3.0)
    record_session(scene, tmp_path / "s.mcap", SessionConfig(perception_mode="oracle", chunk_size=800), seed=1)
    data = (tmp_path / "s.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) * 2 // 3])
    kinds = [p.kind for p in validate_log(tmp_path / "cut.mcap")]
    assert kinds == ["truncated"]
    assert main(["inspect", "--validate", str(tmp_path / "cut.mcap")]) == 1
    capsys.readouterr()
    for bad in (tmp_path / "absent.mcap", tmp_path):
        assert main(["inspect", "--validate", str(bad)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and str(bad) in err and "Traceback" not in err
    (tmp_path / "junk.mcap").write_bytes(b"no mcap here")
    assert main(["inspect", "--validate", str(tmp_path / "junk.mcap")]) == 2
    assert "not an MCAP file" in capsys.readouterr().err


def test_inspect_decodes_every_message_so_its_problem_count_is_true(tmp_path):
    path = tmp_path / "s.mcap"
    gt = fake_scene(seed=4, n_objects=4, feature_dim=4, room_type="bedroom")
    ids = [o.id for o in gt.objects]
    with SessionWriter(path) as w:
        w.write_metadata({"format": topics.FORMAT_NAME, "format_version": "1", "scene_id": gt.scene_id})
        w.write(topics.GROUND_TRUTH, encode_scene(gt), 0, 0)
        m = json.loads(encode_update(IncrementalUpdate(gt.scene_id, 0, gt.objects[:2], []), 0, 10))
        m["new_objects"][0]["id"] = str(ids[0])  # a string id: one object skipped
        w.write(topics.UPDATES, json.dumps(m).encode(), 20, 10, 0)
        w.write(topics.LINK_STATS, json.dumps({"stream": "updates", "sequence": 0}).encode(), 20, 10, 0)
    s = summarise_log(path)
    assert s["problem_counts"] == {"missing_field": 1, "bad_id": 1} and s["problems"] == 2
    assert s["topics"][topics.UPDATES]["messages"] == 1


@pytest.mark.parametrize("argv", [["inspect", "--help"]])
def test_inspect_help_lists_validate(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 0 and "--validate" in capsys.readouterr().out


def test_a_rendered_log_with_its_own_node_ids_is_valid(tmp_path, monkeypatch):
    """A rendered robot numbers its nodes itself: they need not be ground-truth ids."""
    import sys

    import fake_perception

    monkeypatch.setitem(sys.modules, "teleop_sim.perception", fake_perception)
    scene = fake_scene(seed=2, n_objects=9, feature_dim=8, room_type="bedroom", relation_radius=3.0)
    cfg = SessionConfig(perception_mode="rendered", streams=())
    perceived = fake_perception.perceive_session(scene, None, seed=11)
    record_session(scene, tmp_path / "r.mcap", cfg, seed=5, perceived=perceived)
    assert validate_log(tmp_path / "r.mcap") == []
