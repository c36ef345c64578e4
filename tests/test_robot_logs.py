"""Logs from another robot: the mcap-only example writer, and evaluation without ground truth."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from byo_helpers import EXAMPLES, robot_log_writer, tiny_assets
from teleop_sim.cli import main as cli
from teleop_sim.evaluate import EvalConfig, EvaluationError, SweepConfig, load_session, read_results, run_sweep

MS = 1_000_000
ACCURACY = ("e_pos_cm", "e_size_cm", "e_ang_deg", "cd", "fscore", "retrieval_acc")


def test_example_writer_uses_only_mcap_and_meets_the_project_schemas(tmp_path):
    import ast
    tree = ast.parse((EXAMPLES / "robot_log" / "write_robot_log.py").read_text())
    imported = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported == {"__future__", "argparse", "json", "math", "typing", "mcap"}  # only mcap outside the stdlib
    out = tmp_path / "demo.mcap"
    r = subprocess.run([sys.executable, str(EXAMPLES / "robot_log" / "write_robot_log.py"), str(out)],
                       capture_output=True, text=True, timeout=60)  # the script as a user runs it
    assert r.returncode == 0, r.stderr
    import jsonschema
    from mcap.reader import make_reader
    from teleop_sim.log.schemas import SCHEMAS
    seen = {}
    with open(out, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            jsonschema.validate(json.loads(message.data), SCHEMAS[schema.name])
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
    assert seen == {"/robot/updates": 3, "/world/ground_truth": 1}
    w = robot_log_writer()
    for name, s in w.SCHEMAS.items():  # the example's schemas ask for what the project's ask for
        assert s["required"] == SCHEMAS[name]["required"]
    ses = load_session(out)
    assert [a.sequence for a in ses.arrivals] == [0, 1, 2] and ses.problems == 0
    assert cli(["inspect", "--validate", str(out)]) == 0  # the log format's own checker finds no problem
    w.write_robot_log(str(tmp_path / "nogt.mcap"), "nogt", "diningroom", *w.demo_session(False))
    assert cli(["inspect", "--validate", str(tmp_path / "nogt.mcap")]) == 0
    assert [a.arrival_time_ns - a.send_time_ns for a in ses.arrivals] == [31 * MS, 55 * MS, 28 * MS]
    assert sorted(o.id for o in ses.ground_truth.objects) == [4, 9, 17, 31] and ses.room_type == "diningroom"


def test_without_ground_truth_timing_is_reported_and_accuracy_is_absent(tmp_path):
    w = robot_log_writer()
    log = tmp_path / "logs" / "field-run.mcap"
    log.parent.mkdir()
    w.write_robot_log(str(log), "field-run", "diningroom", *w.demo_session(False))
    ses = load_session(log)
    assert ses.ground_truth.objects == [] and "no ground truth" in ses.ground_truth_note
    msg_bytes = [a.wire_bytes for a in ses.arrivals]
    from mcap.reader import make_reader
    with open(log, "rb") as f:
        assert msg_bytes == [len(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/robot/updates"])]
    adir = str(tiny_assets().save(tmp_path / "assets"))
    out = tmp_path / "res"
    assert cli(["evaluate", str(log.parent), "--methods", "passthrough", "--out", str(out), "--assets", adir,
                "--workers", "0", "--points", "30"]) == 0
    t = read_results(out)
    s = t["sessions"].iloc[0]
    assert s["accuracy"] == "absent" and s["wire_bytes_source"] == "message_bytes"
    assert "no ground truth (/world/ground_truth)" in s["accuracy_note"]
    assert all(pd.isna(s[c]) for c in ACCURACY) and s["n_objects_gt"] == 0 and len(t["objects"]) == 0
    # timing, rate, latency and bandwidth: exact where the log fixes them
    assert s["n_updates"] == 3 and s["link_ms_p50"] == 31.0 and s["wire_bytes_total"] == sum(msg_bytes)
    span_s = (1128 - 100) / 1e3  # first send to last arrival
    assert s["bandwidth_kbps"] == pytest.approx(sum(msg_bytes) * 8 / 1e3 / span_s, rel=1e-12)
    u = t["updates"]
    assert list(u["link_ns"]) == [31 * MS, 55 * MS, 28 * MS] and (u["compute_ns"] > 0).all()
    assert list(u["n_placed"]) == [2, 1, 1]  # nothing skipped for want of a ground truth
    assert (u["latency_ns"] == u["finish_ns"] - u["send_ns"]).all() and np.isfinite(s["update_rate_hz"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["accuracy_absent"]["sessions"] == ["field-run"]
    assert cli(["report", str(out), "--name", "field", "--reports", str(tmp_path / "reports")]) == 0
    text = (tmp_path / "reports" / "field" / "README.md").read_text()
    assert "## Accuracy absent: sessions without ground truth" in text and "`field-run`" in text


def test_a_damaged_ground_truth_is_still_an_error(tmp_path):
    from mcap.writer import Writer
    path = tmp_path / "bad-gt.mcap"
    with open(path, "wb") as f:
        wr = Writer(f)
        wr.start()
        wr.add_metadata("teleop_sim.session", {"format": "teleop-inc3d-session", "format_version": "2"})
        sid = wr.register_schema("teleop_sim.GroundTruth", "jsonschema", b"{}")
        gt = wr.register_channel("/world/ground_truth", "json", sid)
        wr.add_message(gt, log_time=0, publish_time=0, data=b"{not json", sequence=0)
        uid = wr.register_schema("teleop_sim.RobotUpdate", "jsonschema", b"{}")
        up = wr.register_channel("/robot/updates", "json", uid)
        wr.add_message(up, log_time=5, publish_time=1, sequence=0, data=json.dumps(
            {"scene_id": "x", "step": 0, "sequence": 0, "send_time_ns": 1, "new_objects": [],
             "new_relations": []}).encode())
        wr.finish()
    with pytest.raises(EvaluationError, match="no ground truth could be read"):
        load_session(path)


def test_mixed_results_report_both_kinds(tmp_path):
    """A results directory with one session with and one without ground truth: the accuracy
    tables come from the first, the note names the second."""
    w = robot_log_writer()
    (tmp_path / "logs").mkdir()
    w.write_robot_log(str(tmp_path / "logs" / "a.mcap"), "a", "diningroom", *w.demo_session(True))
    w.write_robot_log(str(tmp_path / "logs" / "b.mcap"), "b", "diningroom", *w.demo_session(False))
    adir = str(tiny_assets().save(tmp_path / "assets"))
    res = run_sweep(SweepConfig([str(p) for p in sorted((tmp_path / "logs").glob("*.mcap"))], ["passthrough"],
                                tmp_path / "res", workers=0, eval=EvalConfig(n_points=30), assets_dir=adir))
    assert not res.failed
    s = read_results(tmp_path / "res")["sessions"].set_index("session")
    assert list(s["accuracy"]) == ["measured", "absent"] and np.isfinite(s.loc["a", "e_pos_cm"])
    from teleop_sim.report.builder import build_report
    text = build_report(tmp_path / "res", "mixed", tmp_path / "reports").read_text()
    assert "1 of 2 sessions have no accuracy columns (`b`)" in text and "topdown_a.png" in text
