"""Checkpoints are loaded only under their own method and category; a resumed sweep sees changed inputs."""

import json
import shutil

import numpy as np
import pytest
import torch

from inc3d.methods import make_method
from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
from inc3d.noise import NoiseConfig
from inc3d.train.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from inc3d.vocab import DEFAULT_VOCABULARY as VOCAB
from teleop_sim.evaluate import EvalConfig, SweepConfig, run_sweep
from teleop_sim.world import asset_cache
from teleop_sim.world.asset_library import build_asset_database


def _net(seed, feature_dim):
    torch.manual_seed(seed)
    return SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4), VOCAB, feature_dim, NormStats.identity(feature_dim))


def test_checkpoint_must_match_the_name_it_is_loaded_under(tmp_path):
    d = tmp_path / "ck"
    save_checkpoint(d / "incremental3d-bedroom.pt", _net(0, 4), "incremental3d", "bedroom", NormStats.identity(4))
    net, meta = load_checkpoint(d / "incremental3d-bedroom.pt", method="incremental3d", category="bedroom")
    assert (meta["method"], meta["category"]) == ("incremental3d", "bedroom")
    shutil.copy(d / "incremental3d-bedroom.pt", d / "baseline2-bedroom.pt")
    with pytest.raises(CheckpointError) as e:
        make_method("baseline2", checkpoint_dir=d, category="bedroom")
    msg = str(e.value)
    assert "baseline2-bedroom.pt" in msg and "'incremental3d'" in msg and "'baseline2'" in msg
    shutil.copy(d / "incremental3d-bedroom.pt", d / "incremental3d-livingroom.pt")
    with pytest.raises(CheckpointError, match="category 'bedroom', but it is loaded as method 'incremental3d', "
                                              "category 'livingroom'"):
        make_method("incremental3d", checkpoint_dir=d, category="livingroom")
    # the all-categories model stands in for a missing per-category one, and says so
    save_checkpoint(d / "incremental3d-all.pt", _net(1, 4), "incremental3d", "all", NormStats.identity(4))
    gen = make_method("incremental3d", checkpoint_dir=d, category="diningroom")
    assert gen.checkpoint == {"path": str(d / "incremental3d-all.pt"), "category": "all", "fallback": True,
                              "perception": "oracle"}  # no perception key: a legacy oracle checkpoint
    gen = make_method("incremental3d", checkpoint_dir=d, category="bedroom")
    assert gen.checkpoint["fallback"] is False and gen.checkpoint["category"] == "bedroom"
    shutil.copy(d / "incremental3d-bedroom.pt", d / "baseline1-all.pt")  # a per-category file renamed to -all
    with pytest.raises(CheckpointError, match="category 'bedroom'.*category 'all'"):
        make_method("baseline1", checkpoint_dir=d, category="diningroom")


def test_resumed_sweep_recomputes_units_whose_inputs_changed(tmp_path, monkeypatch):
    from teleop_sim.record import record_session
    from teleop_sim.world.rooms import generate_split

    monkeypatch.setenv("TELEOP_CACHE_DIR", str(tmp_path / "cache"))
    asset_cache.clear_memory()
    lib = build_asset_database(seed=2, per_class=1)
    scenes = generate_split("bedroom", "test", 2, 5, lib)
    logs = [record_session(s, tmp_path / "logs" / f"{s.scene_id}.mcap", seed=i, assets=lib).path
            for i, s in enumerate(scenes)]
    ck = tmp_path / "ck"
    save_checkpoint(ck / "incremental3d-bedroom.pt", _net(0, lib.feature_dim), "incremental3d", "bedroom",
                    NormStats.identity(lib.feature_dim), perception="rendered")  # the logs' robot
    out = tmp_path / "res"

    def sweep(ev=EvalConfig(n_points=40), noises=(NoiseConfig(),)):
        return run_sweep(SweepConfig([str(p) for p in logs], ["incremental3d", "passthrough"], out, eval=ev,
                                     noises=noises, checkpoint_dir=str(ck), workers=0))

    first = sweep()
    assert len(first.computed) == 4 and first.failed == {}
    assert sweep().skipped and sweep().computed == []
    key = f"{logs[0].stem}__incremental3d__none__realtime"
    info = json.loads((out / "units" / key / "session.json").read_text())
    assert info["inputs"]["checkpoint"]["name"] == "incremental3d-bedroom.pt"
    assert info["inputs"]["checkpoint"]["fallback"] is False

    # a retrained checkpoint: only the units of that method are recomputed, and the sweep says why
    save_checkpoint(ck / "incremental3d-bedroom.pt", _net(1, lib.feature_dim), "incremental3d", "bedroom",
                    NormStats.identity(lib.feature_dim), perception="rendered")  # the logs' robot
    res = sweep()
    assert sorted(res.computed) == sorted(f"{p.stem}__incremental3d__none__realtime" for p in logs)
    assert any(f"unit {key} recomputed: its checkpoint changed" in w for w in res.warnings)

    # a re-recorded log: both methods' units of that log
    record_session(scenes[1], logs[1], seed=99, assets=lib)
    res = sweep()
    assert sorted(res.computed) == sorted(f"{logs[1].stem}__{m}__none__realtime" for m in ("incremental3d", "passthrough"))
    assert any("its log changed" in w for w in res.warnings)

    # another evaluation config: every unit
    res = sweep(EvalConfig(n_points=41))
    assert len(res.computed) == 4 and any("its eval changed" in w for w in res.warnings)
    assert sweep(EvalConfig(n_points=41)).computed == []

    # another asset database (same ids, one feature moved) given with --assets: every unit
    moved = build_asset_database(seed=2, per_class=1)
    moved.library = None
    moved.records[0].feature[0] += 0.5
    where = moved.save(tmp_path / "moved")
    meta_logs = []
    for i, s in enumerate(scenes):  # logs recorded with that database, so the identity check passes
        meta_logs.append(record_session(s, tmp_path / "logs2" / f"{s.scene_id}.mcap", seed=i, assets=moved).path)
    out2 = tmp_path / "res2"
    base = dict(checkpoint_dir=str(ck), workers=0, eval=EvalConfig(n_points=40))
    assert len(run_sweep(SweepConfig([str(p) for p in meta_logs], ["passthrough"], out2, assets_dir=str(where),
                                     **base)).computed) == 2
    unit = out2 / "units" / f"{meta_logs[0].stem}__passthrough__none__realtime" / "session.json"
    stored = json.loads(unit.read_text())
    stored["inputs"]["assets"] = "f" * 64  # as if computed with another database
    unit.write_text(json.dumps(stored))
    res = run_sweep(SweepConfig([str(p) for p in meta_logs], ["passthrough"], out2, assets_dir=str(where), **base))
    assert res.computed == [f"{meta_logs[0].stem}__passthrough__none__realtime"]
    assert any("its assets changed" in w for w in res.warnings)
    assert json.loads(unit.read_text())["inputs"]["assets"] == moved.content_hash()
    asset_cache.clear_memory()
