"""Every command with bad inputs: exit status 2, one line on stderr naming the value or path,
no traceback (``teleop-sim`` subcommands and ``inc3d train``)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from inc3d.cli import main as inc3d_main
from teleop_sim.cli import main as teleop_main

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def fx(tmp_path_factory):
    """Paths used by the table: a small world, a log, and broken files of every kind."""
    root = tmp_path_factory.mktemp("badinput")
    world = root / "world"
    assert teleop_main(["world", "--rooms", "2", "--out", str(world), "--assets-per-class", "1"]) == 0
    (root / "file.txt").write_text("not a directory\n")
    (root / "empty").mkdir()
    (root / "empty.mcap").write_bytes(b"")
    (root / "junk.mcap").write_bytes(bytes(range(256)) * 4)
    traces = {"empty.up": b"", "nonint.up": b"1\n2\nx3\n", "neg.up": b"-4\n5\n", "decr.up": b"1\n5\n3\n",
              "zero.up": b"0\n0\n", "latin1.up": b"1\n\xe9\n", "binary.up": bytes(range(256))}
    for name, data in traces.items():
        (root / name).write_bytes(data)
    # SG-FRONT directories, each broken in one way (relationships_bedroom_test.json + obj_boxes)
    rel = json.loads((world / "relationships_bedroom_test.json").read_text())
    box = json.loads((world / "obj_boxes_bedroom_test.json").read_text())
    scan = rel["scans"][0]["scan"]
    oid = next(iter(box[scan]))

    def sg(name, rel_text=None, box_text=None, split="test"):
        d = root / name
        d.mkdir()
        (d / f"relationships_bedroom_{split}.json").write_bytes(
            rel_text if isinstance(rel_text, bytes) else (rel_text or json.dumps(rel)).encode())
        (d / f"obj_boxes_bedroom_{split}.json").write_bytes(
            box_text if isinstance(box_text, bytes) else (box_text or json.dumps(box)).encode())
        (d / "assets").symlink_to(world / "assets")
        return d

    def with_box(value):
        b = json.loads(json.dumps(box))
        b[scan][oid]["param7"] = value
        return json.dumps(b)

    sg("sg_latin1", rel_text=json.dumps(rel).encode().replace(b'"scans"', b'"sc\xe9ans"', 1))
    sg("sg_notjson", box_text="{not json")
    sg("sg_train_latin1", rel_text=json.dumps(rel).encode().replace(b'"scans"', b'"sc\xe9ans"', 1), split="train")
    sg("sg_string", box_text=with_box(["1", 2, 3, 0, 0, 0, 0]))
    sg("sg_bool", box_text=with_box([True, 2, 3, 0, 0, 0, 0]))
    sg("sg_short", box_text=with_box([1, 2, 3]))
    sg("sg_nokeys", rel_text=json.dumps({"rooms": []}))
    sg("sg_idtype", rel_text=json.dumps({"scans": [{"scan": scan, "objects": {"x": "bed"},
                                                    "relationships": []}]}))
    return root


# (program, argv with {fx} for the fixture directory, text the error line must contain)
CASES = [
    # world
    ("teleop-sim", "world --rooms -1 --out {fx}/w1", "rooms must be an integer >= 0, got -1"),
    ("teleop-sim", "world --rooms 2 --out {fx}/file.txt", "{fx}/file.txt"),
    ("teleop-sim", "world --rooms 2 --out {fx}/file.txt/sub", "{fx}/file.txt"),
    ("teleop-sim", "world --rooms 2 --seed -1 --out {fx}/w2", "seed must be an integer >= 0, got -1"),
    ("teleop-sim", "world --rooms 2 --asset-seed -3 --out {fx}/w3", "asset_seed must be an integer >= 0, got -3"),
    ("teleop-sim", "world --rooms 2 --val-fraction nan --out {fx}/w4", "val_fraction must be a finite number in [0, 10], got nan"),
    ("teleop-sim", "world --rooms 2 --draw -2 --out {fx}/w5", "draw must be an integer >= 0, got -2"),
    ("teleop-sim", "world --rooms 2 --assets-per-class 0 --out {fx}/w6", "assets_per_class must be an integer >= 1, got 0"),
    # world-stats
    ("teleop-sim", "world-stats {fx}/missing", "{fx}/missing"),
    ("teleop-sim", "world-stats {fx}/file.txt", "{fx}/file.txt"),
    ("teleop-sim", "world-stats {fx}/sg_latin1", "{fx}/sg_latin1/relationships_bedroom_test.json: not UTF-8"),
    ("teleop-sim", "world-stats {fx}/sg_notjson", "{fx}/sg_notjson/obj_boxes_bedroom_test.json: not valid JSON"),
    ("teleop-sim", "world-stats {fx}/sg_string", "'param7' must be 7 finite numbers"),
    ("teleop-sim", "world-stats {fx}/sg_bool", "'param7' must be 7 finite numbers"),
    ("teleop-sim", "world-stats {fx}/sg_short", "'param7' must be 7 finite numbers"),
    ("teleop-sim", "world-stats {fx}/sg_nokeys", "expected an object with a 'scans' list"),
    ("teleop-sim", "world-stats {fx}/sg_idtype", "object ids must be non-negative integers, got 'x'"),
    ("teleop-sim", "world-stats {fx}/world --out {fx}/empty", "{fx}/empty"),
    # record
    ("teleop-sim", "record --quiet --sessions -3 --out {fx}/r", "sessions must be >= 1, got -3"),
    ("teleop-sim", "record --quiet --sessions 0 --out {fx}/r", "sessions must be >= 1, got 0"),
    ("teleop-sim", "record --quiet --seed -1 --out {fx}/r", "seed must be >= 0, got -1"),
    ("teleop-sim", "record --quiet --asset-seed -2 --out {fx}/r", "asset-seed must be >= 0, got -2"),
    ("teleop-sim", "record --quiet --sessions 1 --out {fx}/file.txt", "{fx}/file.txt"),
    ("teleop-sim", "record --quiet --sessions 1 --out {fx}/file.txt/sub", "{fx}/file.txt"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/missing.up", "{fx}/missing.up"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/empty", "trace '{fx}/empty' is a directory"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/empty.up", "{fx}/empty.up: empty trace"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/nonint.up", "{fx}/nonint.up:3: expected a non-negative integer millisecond, got 'x3'"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/neg.up", "{fx}/neg.up:1: expected a non-negative integer millisecond, got '-4'"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/decr.up", "{fx}/decr.up:3: timestamp 3 is smaller than the previous one (5)"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/zero.up", "{fx}/zero.up:2: last timestamp is 0"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/latin1.up", "{fx}/latin1.up:2: not a text trace (byte 0xe9"),
    ("teleop-sim", "record --quiet --link trace --trace {fx}/binary.up", "{fx}/binary.up:2: not a text trace"),
    ("teleop-sim", "record --quiet --link netem --rate-mbps nan", "rate_mbps must be a finite number >= 0, got nan"),
    ("teleop-sim", "record --quiet --link netem --rate-mbps -1", "rate_mbps must be a finite number >= 0, got -1.0"),
    ("teleop-sim", "record --quiet --link netem --rate-mbps 1e-7", "rate_mbps must be 0 (no limit) or >= 0.001"),
    ("teleop-sim", "record --quiet --link netem --delay-ms -5", "delay_ms must be a finite number >= 0, got -5.0"),
    ("teleop-sim", "record --quiet --link netem --delay-ms inf", "delay_ms must be a finite number >= 0, got inf"),
    ("teleop-sim", "record --quiet --link netem --trace verizon-lte-up", "--trace does not apply to this link: it needs --link trace (got --link netem)"),
    ("teleop-sim", "record --quiet --link trace --trace verizon-lte-up --rate-mbps 5", "--rate-mbps does not apply to this link: it needs --link netem (got --link trace)"),
    ("teleop-sim", "record --quiet --link netem --ge-p 0.1", "--ge-p does not apply to this link: it needs --loss gilbert (got --loss none)"),
    ("teleop-sim", "record --quiet --link trace --trace verizon-lte-up --rate-mbps 0", "--rate-mbps does not apply"),
    ("teleop-sim", "record --quiet --link ideal --no-in-order", "--in-order/--no-in-order does not apply to this link: it needs --link netem or --link trace (got --link ideal)"),
    ("teleop-sim", "record --quiet --link netem --rto-ms 200", "--rto-ms does not apply to this link: it needs --transport reliable (got --transport unreliable)"),
    ("teleop-sim", "record --quiet --link netem --loss bernoulli --loss-rate 1.5", "loss_rate must be a probability in [0, 1], got 1.5"),
    ("teleop-sim", "record --quiet --no-noise --position-sigma-m 0.1", "--no-noise makes every noise sigma 0"),
    ("teleop-sim", "record --quiet --perception oracle --position-sigma-m -0.1", "-0.1"),
    ("teleop-sim", "record --quiet --position-sigma-m 0.1", "--position-sigma-m set the oracle robot's noise and need --perception oracle"),
    ("teleop-sim", "record --quiet --perception oracle --frame-rate-hz 2", "--frame-rate-hz set the rendered robot and need --perception rendered"),
    ("teleop-sim", "record --quiet --frame-rate-hz -1", "frame_rate_hz must be > 0, got -1.0"),
    ("teleop-sim", "record --quiet --speed-mps nan", "speed_mps must be a finite number > 0, got nan"),
    ("teleop-sim", "record --quiet --streams ,", "--streams ',' names no stream"),
    ("teleop-sim", "record --quiet --start-time-ns -5", "start_time_ns must be an integer >= 0, got -5"),
    ("teleop-sim", "record --quiet --link netem --queue droptail", "queue_limit must be > 0 for a droptail queue, got 0"),
    ("teleop-sim", "record --quiet --link trace --trace verizon-lte-up --mtu-bytes 9000", "mtu_bytes must be <= 1500 with the trace model"),
    ("teleop-sim", "record --quiet --scenes {fx}/missing", "{fx}/missing"),
    ("teleop-sim", "record --quiet --scenes {fx}/file.txt", "{fx}/file.txt"),
    ("teleop-sim", "record --quiet --scenes {fx}/sg_latin1", "{fx}/sg_latin1/relationships_bedroom_test.json: not UTF-8"),
    ("teleop-sim", "record --quiet --scenes {fx}/sg_string", "'param7' must be 7 finite numbers"),
    ("teleop-sim", "record --quiet --assets {fx}/missing", "{fx}/missing"),
    ("teleop-sim", "record --quiet --assets {fx}/file.txt", "{fx}/file.txt"),
    # inspect
    ("teleop-sim", "inspect {fx}/missing.mcap", "{fx}/missing.mcap"),
    ("teleop-sim", "inspect {fx}/empty", "{fx}/empty"),
    ("teleop-sim", "inspect {fx}/empty.mcap", "{fx}/empty.mcap"),
    ("teleop-sim", "inspect {fx}/junk.mcap", "{fx}/junk.mcap"),
    # evaluate
    ("teleop-sim", "evaluate {fx}/missing.mcap --out {fx}/ev", "{fx}/missing.mcap"),
    ("teleop-sim", "evaluate {fx}/empty --out {fx}/ev", "directory {fx}/empty holds no .mcap log"),
    ("teleop-sim", "evaluate {fx}/junk.mcap --out {fx}/ev --methods passthrough --workers 0", "{fx}/junk.mcap"),
    ("teleop-sim", "evaluate {fx}/junk.mcap --out {fx}/file.txt --workers 0", "{fx}/file.txt"),
    ("teleop-sim", "evaluate {fx}/junk.mcap --out {fx}/ev --methods nope", "unknown method 'nope'"),
    ("teleop-sim", "evaluate {fx}/junk.mcap --out {fx}/ev --noise bogus:0.1", "bogus"),
    ("teleop-sim", "evaluate {fx}/junk.mcap --out {fx}/ev --points 0", "n_points must be >= 1, got 0"),
    ("teleop-sim", "evaluate {fx}/junk.mcap --out {fx}/ev --workers -1", "workers must be >= 0, got -1"),
    ("teleop-sim", "evaluate {fx}/junk.mcap --out {fx}/ev --seed -1", "seed must be >= 0, got -1"),
    ("teleop-sim", "evaluate {fx}/junk.mcap --out {fx}/ev --noise-seed -4", "noise-seed must be >= 0, got -4"),
    # score (predictions files), inc3d import-3dssg
    ("teleop-sim", "score {fx}/missing.parquet --logs {fx}/junk.mcap --out {fx}/sc", "predictions file {fx}/missing.parquet does not exist"),
    ("teleop-sim", "score {fx}/file.txt --logs {fx}/junk.mcap --out {fx}/sc", "predictions file {fx}/file.txt: not a readable Parquet file"),
    ("inc3d", "import-3dssg --relationships {fx}/missing.json --objects {fx}/file.txt --scans {fx}/empty --out {fx}/i3",
     "{fx}/missing.json does not exist"),
    ("inc3d", "import-3dssg --relationships {fx}/latin1.up --objects {fx}/file.txt --scans {fx}/empty --out {fx}/i3",
     "{fx}/latin1.up is not readable JSON"),
    # report
    ("teleop-sim", "report {fx}/missing --name x --reports {fx}/rep", "{fx}/missing"),
    ("teleop-sim", "report {fx}/file.txt --name x --reports {fx}/rep", "{fx}/file.txt"),
    ("teleop-sim", "report {fx}/empty --name x --reports {fx}/rep", "{fx}/empty"),
    ("teleop-sim", "report {fx}/empty --name x --scenes -1 --reports {fx}/rep", "scenes must be >= 0, got -1"),
    # run (only inputs refused before any work starts)
    ("teleop-sim", "run --sessions 0 --work {fx}/run --reports {fx}/rep", "sessions_per_category must be an integer >= 1, got 0"),
    ("teleop-sim", "run --sessions -3 --work {fx}/run --reports {fx}/rep", "sessions_per_category must be an integer >= 1, got -3"),
    ("teleop-sim", "run --seed -1 --work {fx}/run --reports {fx}/rep", "seed must be an integer >= 0, got -1"),
    ("teleop-sim", "run --workers -2 --work {fx}/run --reports {fx}/rep", "workers must be"),
    ("teleop-sim", "run --quick --work {fx}/file.txt --reports {fx}/rep", "{fx}/file.txt"),
    # inc3d train
    ("inc3d", "train --data {fx}/missing --out {fx}/ck", "{fx}/missing"),
    ("inc3d", "train --data {fx}/file.txt --out {fx}/ck", "{fx}/file.txt"),
    ("inc3d", "train --data {fx}/world --category bedroom --epochs 0 --out {fx}/ck", "epochs must be >= 1, got 0"),
    ("inc3d", "train --data {fx}/world --category bedroom --lr nan --out {fx}/ck", "lr must be a finite number > 0, got nan"),
    ("inc3d", "train --data {fx}/world --category bedroom --lr -1 --out {fx}/ck", "lr must be a finite number > 0, got -1.0"),
    ("inc3d", "train --data {fx}/world --category bedroom --batch-size 0 --out {fx}/ck", "batch_size must be >= 1, got 0"),
    ("inc3d", "train --data {fx}/world --category bedroom --seed -1 --out {fx}/ck", "seed must be an integer >= 0, got -1"),
    ("inc3d", "train --data {fx}/world --category bedroom --noise-scale -1 --out {fx}/ck", "--noise-scale must be >= 0, got -1.0"),
    ("inc3d", "train --data {fx}/world --category sofa --out {fx}/ck", "sofa"),
    ("inc3d", "train --data {fx}/sg_train_latin1 --category bedroom --out {fx}/ck",
     "{fx}/sg_train_latin1/relationships_bedroom_train.json: not UTF-8 (byte 0xe9"),
    ("inc3d", "train --data {fx}/empty --category bedroom --out {fx}/ck", "no asset database at {fx}/empty/assets"),
    ("inc3d", "train --data {fx}/world --category bedroom --epochs 1 --max-rooms 1 --no-progress --out {fx}/file.txt", "{fx}/file.txt"),
]


def _id(case):
    prog, argv, _ = case
    return f"{prog}-{argv}".replace("{fx}/", "").replace(" ", "_")[:80]


@pytest.mark.parametrize("prog,argv,expect", CASES, ids=[_id(c) for c in CASES])
def test_bad_input_one_line_exit_2(fx, capsys, prog, argv, expect):
    args = argv.format(fx=fx).split()
    main = teleop_main if prog == "teleop-sim" else inc3d_main
    rc = main(args)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert rc == 2, (rc, err)
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{prog} {args[0]}: error: "), lines[0]
    assert expect.format(fx=fx) in lines[0], lines[0]
    assert "Traceback" not in err


def test_no_traceback_from_the_installed_entry_point(fx):
    """The same in a subprocess (what a user runs): exit 2, one line, no traceback."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    for argv, expect in ((["record", "--quiet", "--link", "trace", "--trace", f"{fx}/decr.up"], f"{fx}/decr.up:3"),
                         (["world", "--rooms", "-1", "--out", f"{fx}/w9"], "got -1")):
        p = subprocess.run([sys.executable, "-m", "teleop_sim.cli", *argv], capture_output=True, text=True, env=env,
                           cwd=fx, timeout=120)
        assert p.returncode == 2 and "Traceback" not in p.stderr
        assert p.stderr.strip().count("\n") == 0 and expect in p.stderr, p.stderr


def test_read_only_output_directory(fx, capsys):
    ro = fx / "readonly"
    ro.mkdir(exist_ok=True)
    os.chmod(ro, 0o500)
    try:
        if os.access(ro, os.W_OK):
            pytest.skip("running as root: a read-only directory is writable")
        assert teleop_main(["world", "--rooms", "1", "--out", str(ro / "w")]) == 2
        err = capsys.readouterr().err
        assert f"{ro}" in err and "Permission denied" in err and "Traceback" not in err
    finally:
        os.chmod(ro, 0o755)


def test_a_genuine_bug_keeps_its_traceback(monkeypatch):
    """Not a catch-all: an unexpected exception type propagates."""
    import teleop_sim.world.command as world_command

    def boom(config, *a, **k):
        raise KeyError("a bug")

    monkeypatch.setattr(world_command, "run_world", boom)
    with pytest.raises(KeyError):
        teleop_main(["world", "--rooms", "1", "--out", "/tmp/never-written"])
