"""Training on what the robot perceives: `teleop-sim perceive`, the perceived-sequence format, the trainer."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from inc3d.datasets.perceived import (PerceivedRoom, done_scene_ids, read_perceived, split_file, training_pairs,
                                      write_manifest)
from inc3d.datasets.sgfront import load_split
from inc3d.graph import Box, IncrementalUpdate, Relation, SceneObject
from inc3d.assets import AssetDatabase
from inc3d.train.checkpoint import load_checkpoint
from inc3d.train.trainer import StepBatch, TrainConfig, run_batch, to_steps, train_from_config
from inc3d.train.losses import LossWeights
from teleop_sim.cli import main
from teleop_sim.world.command import WorldConfig, run_world
from test_rooms import box_asset_database

QUIET = lambda *a: None  # noqa: E731


@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """A tiny diningroom world (4 train, 1 val, 1 test rooms) and its perceived train/val sequences."""
    root = tmp_path_factory.mktemp("perceived")
    data = root / "world"
    run_world(WorldConfig(out=str(data), category="diningroom", rooms=4, seed=3), assets=box_asset_database(per_class=2),
              log=QUIET)
    out = root / "perceived"
    for split in ("train", "val"):
        assert main(["perceive", "--data", str(data), "--category", "diningroom", "--split", split,
                     "--out", str(out), "--quiet"]) == 0
    return data, out


def test_perceive_writes_every_room_with_true_ids(world):
    data, out = world
    assets = AssetDatabase.load(data / "assets")
    truth = load_split(data, "diningroom", "train", assets)
    sp = read_perceived(out, "diningroom", "train")
    assert sp.perception == "rendered" and sp.problems == []
    assert [r.scene_id for r in sp.rooms] == [s.scene_id for s in truth]
    for room, scene in zip(sp.rooms, truth):
        ids = {o.id for o in scene.objects}
        named = [t for step in room.true_ids for t in step if t is not None]
        assert named and set(named) <= ids and len(named) == len(set(named))  # each true object at most once
        for u in room.updates:
            assert all(o.asset_id is None for o in u.new_objects)  # the robot sends no asset id
    man = json.loads((out / "manifest.json").read_text())
    assert man["source"]["perception_config"]["stream_keyframe_interval_s"] == 0


def test_perceive_resumes_and_refuses_another_seed(world, capsys):
    data, out = world
    path = split_file(out, "diningroom", "train")
    before = path.read_bytes()
    assert main(["perceive", "--data", str(data), "--category", "diningroom", "--split", "train", "--out", str(out),
                 "--quiet"]) == 0
    assert path.read_bytes() == before  # every room was already there: nothing redone, nothing appended
    assert "0 to do" in capsys.readouterr().out
    assert main(["perceive", "--data", str(data), "--category", "diningroom", "--split", "train", "--out", str(out),
                 "--seed", "7", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "another perception configuration or seed" in err and "Traceback" not in err


def test_perceive_interrupted_keeps_the_finished_rooms_in_one_line(world, tmp_path, monkeypatch, capsys):
    """SIGTERM while the workers run: the rooms finished so far stay on disk, one line, exit 128 + 15."""
    import contextlib

    import teleop_sim.evaluate.workers as workers
    from teleop_sim.evaluate.workers import SweepInterrupted

    data, _ = world
    out = tmp_path / "perceived"

    class OneThenSigterm:
        def map(self, fn, jobs, chunksize=1):
            jobs = list(jobs)
            yield fn(jobs[0])
            raise SweepInterrupted(15)

    monkeypatch.setattr(workers, "local_pool", lambda n: contextlib.nullcontext(OneThenSigterm()))
    rc = main(["perceive", "--data", str(data), "--category", "diningroom", "--split", "train", "--out", str(out),
               "--quiet"])
    err = capsys.readouterr().err
    assert rc == 128 + 15 and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "interrupted by SIGTERM after 1 new rooms" in err and "run the same command again to resume" in err
    sp = read_perceived(out, "diningroom", "train")
    assert len(sp.rooms) == 1 and sp.problems == []


def _obj(i, size=1.0):
    return SceneObject(i, "chair", Box([i, 0, 0.5], [size, size, size], 0.0), np.zeros(4, np.float32))


def test_damaged_line_is_skipped_and_the_rest_kept(tmp_path):
    write_manifest(tmp_path, "rendered", {})
    rooms = [PerceivedRoom(f"r{k}", k, [IncrementalUpdate(f"r{k}", 0, [_obj(0), _obj(1)], [Relation(0, 1, 1)])],
                           [[5, None]]) for k in range(3)]
    lines = [r.to_json() for r in rooms]
    lines[1] = lines[1][: len(lines[1]) // 2]  # a room cut in the middle
    split_file(tmp_path, "diningroom", "train").write_text("\n".join(lines) + "\n")
    sp = read_perceived(tmp_path, "diningroom", "train")
    assert [r.scene_id for r in sp.rooms] == ["r0", "r2"]
    assert len(sp.problems) == 1 and ":2:" in sp.problems[0]
    assert done_scene_ids(split_file(tmp_path, "diningroom", "train")) == {"r0", "r2"}
    assert sp.rooms[0].updates[0].new_relations == [Relation(0, 1, 1)]


def test_missing_split_names_what_exists(tmp_path):
    from inc3d.errors import InputError

    write_manifest(tmp_path, "rendered", {})
    split_file(tmp_path, "bedroom", "val").write_text("")
    with pytest.raises(InputError, match=r"diningroom_train.jsonl does not exist.*bedroom_val"):
        read_perceived(tmp_path, "diningroom", "train")


def test_pairs_take_the_truth_and_ignore_false_nodes(world):
    data, out = world
    assets = AssetDatabase.load(data / "assets")
    truth = load_split(data, "diningroom", "train", assets)
    sp = read_perceived(out, "diningroom", "train")
    pairs, problems = training_pairs(sp.rooms, truth)
    assert problems == [] and set(pairs) == {s.scene_id for s in truth}
    for room, scene in zip(sp.rooms, truth):
        pair, objs = pairs[room.scene_id], scene.object_by_id()
        for u, g, tids in zip(pair.inputs, pair.targets, room.true_ids):
            for o, t, tid in zip(u.new_objects, g.new_objects, tids):
                assert t.id == o.id and t.cls == o.cls  # the robot's id and class stay
                if tid is None:
                    assert o.id in pair.ignore_ids
                else:
                    assert np.array_equal(t.box.as_array(), objs[tid].box.as_array())
                    assert t.asset_id == objs[tid].asset_id
    # a room naming an object its scene lacks is left out, named
    bad = PerceivedRoom(truth[0].scene_id, 0, [IncrementalUpdate(truth[0].scene_id, 0, [_obj(0)], [])], [[999]])
    got, problems = training_pairs([bad], truth)
    assert got == {} and "999" in problems[0]


def test_ignored_nodes_take_no_loss():
    """A false node's (placeholder) target cannot move the loss: changing it changes nothing."""
    from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
    from inc3d.vocab import DEFAULT_VOCABULARY

    torch.manual_seed(0)
    net = SceneGraphNet(ModelConfig(context="cls"), DEFAULT_VOCABULARY, 4, NormStats.identity(4))
    inputs = [IncrementalUpdate("s", 0, [_obj(0), _obj(1)], [Relation(0, 1, 1)])]
    losses = []
    for far in (1.0, 50.0):
        targets = [IncrementalUpdate("s", 0, [_obj(0, 1.2), _obj(1, far)], [Relation(0, 1, 1)])]
        steps = to_steps(inputs, targets, DEFAULT_VOCABULARY, 4, ignore_ids={1})
        loss, n, _ = run_batch(net, [steps], LossWeights(retrieval=0.0))
        losses.append(float(loss.detach()))
        assert n == 1
    assert losses[0] == losses[1]
    steps = to_steps(inputs, targets, DEFAULT_VOCABULARY, 4)  # not ignored: the far target counts
    assert float(run_batch(net, [steps], LossWeights(retrieval=0.0))[0]) > losses[0]


def test_train_from_perceived_writes_a_rendered_checkpoint(world, tmp_path):
    data, out = world
    cfg = TrainConfig(data=str(data), category="diningroom", method="incremental3d", epochs=2, seed=0,
                      out=str(tmp_path / "ck"), batch_size=2, perceived=str(out), progress=False)
    path = train_from_config(cfg)
    net, meta = load_checkpoint(path, method="incremental3d", category="diningroom")
    tc = meta["train_config"]
    assert tc["perception"] == "rendered" and tc["train_rooms"] == 4 and tc["val_rooms"] == 1
    log = json.loads(path.with_suffix(".log.json").read_text())
    assert len(log["history"]) == 2 and np.isfinite(log["history"][-1]["val_loss"])


def test_train_cli_bad_perceived_dir_is_one_line(world, tmp_path, capsys):
    from inc3d.cli import main as inc3d_main

    data, _ = world
    code = inc3d_main(["train", "--data", str(data), "--category", "diningroom", "--perceived", str(tmp_path / "none"),
                       "--epochs", "1", "--out", str(tmp_path / "ck"), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and "--perceived directory" in err and "Traceback" not in err


@pytest.mark.parametrize("method", ["incremental3d", "baseline1"])
def test_a_room_the_robot_sent_nothing_for_trains_as_empty(world, method):
    """The rendered robot sends no update in a few rooms (2 % of the dining rooms): such a room has
    an empty sequence, takes no loss, and breaks neither regime (Baseline 1 samples a prefix)."""
    from inc3d.datasets.perceived import TrainingPair
    from inc3d.train.trainer import Trainer

    data, out = world
    assets = AssetDatabase.load(data / "assets")
    train = load_split(data, "diningroom", "train", assets)
    val = load_split(data, "diningroom", "val", assets)
    pairs, _ = training_pairs(read_perceived(out, "diningroom", "train").rooms + read_perceived(out, "diningroom", "val").rooms,
                              train + val)
    pairs[train[0].scene_id] = TrainingPair([], [], set())
    cfg = TrainConfig(data=str(data), category="diningroom", method=method, epochs=2, seed=0, out="", batch_size=2,
                      perceived=str(out), progress=False)
    net, history = Trainer(cfg, train, val, assets.feature_dim, assets=assets, pairs=pairs).fit()
    assert len(history) == 2 and all(np.isfinite(h["train_loss"]) for h in history)


def test_perceive_out_that_is_a_file_is_one_line(world, tmp_path, capsys):
    data, _ = world
    f = tmp_path / "file"
    f.write_text("x")
    for out, msg in ((f, "exists and is not a directory"), (f / "sub", "is a file, not a directory")):
        assert main(["perceive", "--data", str(data), "--category", "diningroom", "--split", "train", "--out", str(out),
                     "--quiet"]) == 2
        err = capsys.readouterr().err
        assert f"--out directory {out}" in err and msg in err and "Traceback" not in err
