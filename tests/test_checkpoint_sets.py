"""Checkpoint sets for the oracle and the rendered robot: what a checkpoint says it was trained for,
loading against an expectation, and the evaluation picking the set of each log's perception mode."""

import json
import os

import numpy as np
import pandas as pd
import pytest
import torch

from inc3d.graph import IncrementalUpdate, SceneObject
from inc3d.methods import make_method, method_spec
from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
from inc3d.train.checkpoint import (CheckpointError, checkpoint_perception, load_checkpoint, read_checkpoint_meta,
                                    save_checkpoint, set_checkpoint_perception)
from inc3d.vocab import DEFAULT_VOCABULARY as VOCAB
from teleop_sim import resources

TRAINED = ("incremental3d", "incremental3d_nocurriculum", "baseline1", "baseline2")


def _updates(n=6):
    from inc3d.datasets.fake import fake_scene

    s = fake_scene(0, n, 4)
    by_id = s.object_by_id()
    ups = []
    for k in range(0, n, 3):
        chunk = list(range(k, min(n, k + 3)))
        rels = [r for r in s.relations if max(r.subject, r.object) < k + 3 and (r.subject in chunk or r.object in chunk)]
        objs = [SceneObject(by_id[i].id, by_id[i].cls, by_id[i].box, None, None) for i in chunk]  # no features
        ups.append(IncrementalUpdate(s.scene_id, k // 3, objs, rels))
    return ups


def _run(gen, ups):
    for u in ups:
        out = gen.apply(u)
        assert out and all(np.isfinite(p.transform).all() for p in out)
    return gen.scene()


def _tiny_trained(path, method, category, feature_dim, perception, steps=3):
    """A tiny network of ``method``, fitted for a few steps (sizes towards 1 m) and saved as ``path``."""
    torch.manual_seed(0)
    net = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4, context=method_spec(method).context), VOCAB,
                        feature_dim, NormStats.identity(feature_dim))
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    for _ in range(steps):
        opt.zero_grad()
        loss = sum(p.pow(2).mean() for p in net.parameters()) * 1e-3
        loss.backward()
        opt.step()
    net.eval()
    return save_checkpoint(path, net, method, category, NormStats.identity(feature_dim),
                           {"epochs": steps}, [{"epoch": 0, "loss": loss.item()}], perception=perception)


# -- a checkpoint of each set loads and runs ---------------------------------------------------------
def test_packaged_oracle_set_is_stamped_oracle_and_runs():
    root = resources.checkpoint_dir("oracle")
    paths = sorted(root.glob("*.pt"))
    assert len(paths) == 12
    ups = _updates()
    for path in paths:
        method, category = path.stem.rsplit("-", 1)
        assert read_checkpoint_meta(path)["perception"] == "oracle"
        gen = make_method(method, checkpoint_dir=root, category=category, perception="oracle")
        assert gen.checkpoint["perception"] == "oracle"
        assert len(_run(gen, ups)) == 6
    with pytest.raises(CheckpointError, match=r"incremental3d-bedroom.pt: checkpoint trained for the oracle robot, "
                                              r"but it is loaded for rendered perception"):
        make_method("incremental3d", checkpoint_dir=root, category="bedroom", perception="rendered")


def test_packaged_rendered_set_loads_and_runs():
    """The rendered set: 16 models (4 methods x 3 categories + all) and a second seed of
    Incremental3D and Baseline 2 per category, all trained on perceived inputs with relation pooling."""
    root = resources.checkpoint_dir("rendered")
    paths = sorted(root.glob("*.pt"))
    assert {p.stem for p in paths} == {f"{m}-{c}" for m in TRAINED for c in ("bedroom", "livingroom", "diningroom", "all")}
    seeds = sorted((root / "seed1").glob("*.pt"))
    assert {p.stem for p in seeds} == {f"{m}-{c}" for m in ("incremental3d", "baseline2")
                                       for c in ("bedroom", "livingroom", "diningroom")}
    ups = _updates()
    for path in paths + seeds:
        method, category = path.stem.rsplit("-", 1)
        meta = read_checkpoint_meta(path)
        assert meta["perception"] == "rendered" and meta["train_config"]["perceived"], path.name
        gen = make_method(method, checkpoint_dir=path.parent, category=category, perception="rendered")
        assert gen.checkpoint["perception"] == "rendered" and gen.net.config.relation_pool
        assert len(_run(gen, ups)) == 6
    with pytest.raises(CheckpointError, match=r"baseline2-all.pt: checkpoint trained for the rendered robot, "
                                              r"but it is loaded for oracle perception"):
        make_method("baseline2", checkpoint_dir=root, category="all", perception="oracle")


def test_a_tiny_rendered_checkpoint_loads_and_runs(tmp_path):
    for method in TRAINED:
        _tiny_trained(tmp_path / f"{method}-all.pt", method, "all", 4, "rendered")
        gen = make_method(method, checkpoint_dir=tmp_path, category="bedroom", perception="rendered")
        assert gen.checkpoint == {"path": str(tmp_path / f"{method}-all.pt"), "category": "all", "fallback": True,
                                  "perception": "rendered"}
        assert len(_run(gen, _updates())) == 6
        with pytest.raises(CheckpointError, match=rf"{method}-all.pt: checkpoint trained for the rendered robot, but "
                                                  r"it is loaded for oracle perception; use a checkpoint trained for "
                                                  r"oracle perception"):
            make_method(method, checkpoint_dir=tmp_path, category="bedroom", perception="oracle")
    # without an expectation anything loads (the evaluator's --allow-perception-mismatch)
    assert make_method("incremental3d", checkpoint_dir=tmp_path, category="all").checkpoint["perception"] == "rendered"


def test_perception_metadata_legacy_train_config_and_stamping(tmp_path):
    _tiny_trained(tmp_path / "legacy.pt", "incremental3d", "all", 4, None)
    meta = read_checkpoint_meta(tmp_path / "legacy.pt")
    assert "perception" not in meta and checkpoint_perception(meta) == "oracle"  # legacy = oracle
    with pytest.raises(CheckpointError, match=r"legacy.pt: checkpoint trained for the oracle robot \(no 'perception' "
                                              r"in its metadata: a legacy oracle checkpoint\), but it is loaded for "
                                              r"rendered perception"):
        load_checkpoint(tmp_path / "legacy.pt", perception="rendered")
    # a trainer that writes it into the config it saves: lifted to the top level
    net, _ = load_checkpoint(tmp_path / "legacy.pt")
    save_checkpoint(tmp_path / "cfg.pt", net, "incremental3d", "all", NormStats.identity(4), {"perception": "rendered"})
    assert read_checkpoint_meta(tmp_path / "cfg.pt")["perception"] == "rendered"
    with pytest.raises(CheckpointError, match="perception: expected one of 'oracle', 'rendered', got 'lidar'"):
        save_checkpoint(tmp_path / "bad.pt", net, "incremental3d", "all", NormStats.identity(4), perception="lidar")
    before = torch.load(tmp_path / "legacy.pt", weights_only=True)
    set_checkpoint_perception(tmp_path / "legacy.pt", "rendered")
    after = torch.load(tmp_path / "legacy.pt", weights_only=True)
    assert after["perception"] == "rendered"
    assert all(torch.equal(before["state_dict"][k], v) for k, v in after["state_dict"].items())
    assert {k: v for k, v in before.items() if k != "state_dict"} == \
        {k: v for k, v in after.items() if k not in ("state_dict", "perception")}
    assert load_checkpoint(tmp_path / "legacy.pt", perception="rendered")[1]["perception"] == "rendered"


# -- the evaluation picks the set of each log's mode -------------------------------------------------
@pytest.fixture(scope="module")
def world(tmp_path_factory):
    """``root/logs/{rendered,oracle}.mcap`` (the same bedroom, the two robots, ideal link), the
    ``assets/`` they were recorded with, and ``rendered-set/``: a tiny Incremental3D checkpoint
    trained for the rendered robot (``incremental3d-all.pt``, the all-categories fallback)."""
    from teleop_sim.link import LinkConfig
    from teleop_sim.record import SessionConfig, record_session
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_split

    root = tmp_path_factory.mktemp("sets")
    assets = build_asset_database(seed=0, per_class=2)
    assets.save(root / "assets")
    room = generate_split("bedroom", "test", 4, 0, assets)[3]
    for mode in ("rendered", "oracle"):
        record_session(room, root / "logs" / f"{mode}.mcap",
                       SessionConfig(link=LinkConfig(model="ideal"), streams=(), perception_mode=mode),
                       seed=3, assets=assets)
    _tiny_trained(root / "rendered-set" / "incremental3d-all.pt", "incremental3d", "all", assets.feature_dim,
                  "rendered")
    return root


def _evaluate(world, out, *extra):
    from teleop_sim.cli import main

    return main(["evaluate", str(world / "logs"), "--methods", "passthrough,incremental3d", "--out", str(out),
                 "--assets", str(world / "assets"), "--workers", "0", "--points", "50", *extra])


def test_each_log_is_evaluated_with_the_set_of_its_perception(world, tmp_path, monkeypatch, capsys):
    from teleop_sim.evaluate import read_results

    monkeypatch.setenv("TELEOP_SIM_CHECKPOINTS_RENDERED", str(world / "rendered-set"))
    assert _evaluate(world, tmp_path / "out") == 0
    stdout = capsys.readouterr().out.splitlines()
    s = read_results(tmp_path / "out")["sessions"].set_index(["session", "method"])
    oracle_dir = str(resources.checkpoint_dir("oracle"))
    assert s.loc[("rendered", "incremental3d"), ["perception", "checkpoint_set", "checkpoint_dir",
                                                  "checkpoint_perception"]].tolist() == \
        ["rendered", "rendered", str(world / "rendered-set"), "rendered"]
    assert s.loc[("oracle", "incremental3d"), ["perception", "checkpoint_set", "checkpoint_dir",
                                                "checkpoint_perception"]].tolist() == \
        ["oracle", "oracle", oracle_dir, "oracle"]
    assert pd.isna(s.loc[("oracle", "passthrough"), "checkpoint_set"])  # an untrained method uses none
    units = {json.loads(p.read_text())["key"]: json.loads(p.read_text())
             for p in (tmp_path / "out" / "units").glob("*/session.json")}
    assert units["rendered__incremental3d__none__realtime"]["inputs"]["checkpoint"]["name"] == "incremental3d-all.pt"
    assert units["oracle__incremental3d__none__realtime"]["inputs"]["checkpoint"]["name"] == "incremental3d-bedroom.pt"
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert [(r["checkpoint_set"], r["log_perception"], r["checkpoint_perception"], r["units"])
            for r in summary["checkpoint_sets"]] == [("oracle", "oracle", "oracle", 1), ("rendered", "rendered", "rendered", 1)]
    assert {(g["method"], g["perception"], g["checkpoint_set"]) for g in summary["groups"]} == {
        ("passthrough", "oracle", None), ("passthrough", "rendered", None),
        ("incremental3d", "oracle", "oracle"), ("incremental3d", "rendered", "rendered")}
    line = [ln for ln in stdout if ln.startswith("checkpoints: ")]
    assert line == [f"checkpoints: set 'oracle' ({oracle_dir}) on oracle logs (1 units); "
                    f"set 'rendered' ({world / 'rendered-set'}) on rendered logs (1 units)"]


def test_a_checkpoint_of_the_wrong_set_is_refused_in_one_line(world, tmp_path, capsys):
    oracle_dir = resources.checkpoint_dir("oracle")
    rc = _evaluate(world, tmp_path / "out", "--checkpoints", "oracle")
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert err == (f"teleop-sim evaluate: error: checkpoint {oracle_dir / 'incremental3d-bedroom.pt'} was trained "
                   f"for the oracle robot (set 'oracle'), but log rendered.mcap was recorded with rendered perception; "
                   f"use the 'rendered' set (leave out --checkpoints) or pass --allow-perception-mismatch\n")
    assert not (tmp_path / "out" / "units").exists() or not list((tmp_path / "out" / "units").iterdir())
    # a user's own directory: the same refusal, without a set name
    rc = _evaluate(world, tmp_path / "out2", "--checkpoints", str(world / "rendered-set"))
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert f"checkpoint {world / 'rendered-set' / 'incremental3d-all.pt'} was trained for the rendered robot, but " \
           f"log oracle.mcap was recorded with oracle perception; use the 'oracle' set" in err


def test_allow_perception_mismatch_evaluates_oracle_checkpoints_on_rendered_logs(world, tmp_path, capsys):
    from teleop_sim.evaluate import read_results

    assert _evaluate(world, tmp_path / "out", "--checkpoints", "oracle", "--allow-perception-mismatch") == 0
    out = capsys.readouterr().out
    s = read_results(tmp_path / "out")["sessions"].set_index(["session", "method"])
    assert s.loc[("rendered", "incremental3d"), ["perception", "checkpoint_set", "checkpoint_perception"]].tolist() \
        == ["rendered", "oracle", "oracle"]
    assert "on rendered logs (1 units, trained for oracle perception)" in out


def test_a_missing_set_is_named_with_its_directory(world, tmp_path, monkeypatch, capsys):
    missing = tmp_path / "no-rendered-set"
    monkeypatch.setenv("TELEOP_SIM_CHECKPOINTS_RENDERED", str(missing))
    rc = _evaluate(world, tmp_path / "out")
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith(f"teleop-sim evaluate: error: checkpoint set 'rendered' (for rendered logs such as "
                          f"rendered.mcap) is not installed: no directory {missing}; ")
    # --checkpoints rendered names the set too
    assert _evaluate(world, tmp_path / "out2", "--checkpoints", "rendered") == 2
    assert f"checkpoint set 'rendered' (models trained for the rendered robot) is not installed: no directory " \
           f"{missing}" in capsys.readouterr().err
    # an untrained method alone needs no set
    from teleop_sim.cli import main
    assert main(["evaluate", str(world / "logs" / "rendered.mcap"), "--methods", "passthrough", "--out",
                 str(tmp_path / "out3"), "--assets", str(world / "assets"), "--workers", "0", "--points", "50"]) == 0
    assert "checkpoints: none used (no trained method evaluated)" in capsys.readouterr().out


def test_the_worker_refuses_a_mismatch_too(world, tmp_path):
    """Through the API (no command-line precheck) the unit fails with the same message; passthrough runs."""
    from teleop_sim.evaluate import EvalConfig, SweepConfig, run_sweep

    res = run_sweep(SweepConfig([world / "logs" / "oracle.mcap"], ["incremental3d", "passthrough"], tmp_path,
                                eval=EvalConfig(n_points=50), assets_dir=world / "assets",
                                checkpoint_dir=world / "rendered-set", workers=0))
    assert res.computed == ["oracle__passthrough__none__realtime"]
    (err,) = res.failed.values()
    assert err.startswith(f"checkpoint {world / 'rendered-set' / 'incremental3d-all.pt'} was trained for the rendered "
                          f"robot, but log oracle.mcap was recorded with oracle perception")


def test_log_head_gives_the_perception_mode(world, tmp_path):
    from teleop_sim.evaluate.checkpoint_sets import head_perception_mode, read_log_head

    for mode in ("rendered", "oracle"):
        md = read_log_head(world / "logs" / f"{mode}.mcap")
        assert head_perception_mode(md) == mode and md["room_type"] == "bedroom"
    assert head_perception_mode({}) == "oracle"  # a log without perception metadata is an oracle log
    (tmp_path / "x.mcap").write_bytes(b"not an mcap")
    assert read_log_head(tmp_path / "x.mcap") is None
    assert os.path.getsize(world / "logs" / "rendered.mcap") > 0


def test_run_chooses_the_set_of_its_robot_and_refuses_the_other(tmp_path, monkeypatch, capsys):
    from teleop_sim.cli import main
    from teleop_sim.run import RunConfig, available_methods, checkpoint_dir_for

    oracle = str(resources.checkpoint_dir("oracle"))
    monkeypatch.setenv("TELEOP_SIM_CHECKPOINTS_RENDERED", str(tmp_path / "absent"))
    d, name = checkpoint_dir_for(RunConfig())  # the rendered robot by default: the rendered set
    assert (d, name) == (str(tmp_path / "absent"), "rendered")
    ok, skipped = available_methods(["passthrough", "incremental3d"], ["bedroom"], d, "rendered", False, name)
    assert ok == ["passthrough"]
    assert skipped["incremental3d"].startswith(f"no checkpoint set 'rendered' installed (no directory {d})")
    assert available_methods(["incremental3d"], ["bedroom"], oracle, "oracle", False, "oracle")[0] == ["incremental3d"]
    with pytest.raises(ValueError, match=r"incremental3d-bedroom.pt was trained for the oracle robot \(set 'oracle'\), "
                                         r"but every session of this job \(--perception rendered\) was recorded with "
                                         r"rendered perception; use the 'rendered' set \(leave out --checkpoints\) or "
                                         r"pass --allow-perception-mismatch"):
        available_methods(["incremental3d"], ["bedroom"], oracle, "rendered", False, "oracle")
    assert available_methods(["incremental3d"], ["bedroom"], oracle, "rendered", True, "oracle")[0] == ["incremental3d"]
    # the command line: one line, exit 2, before anything is recorded
    rc = main(["run", "--quick", "--checkpoints", "oracle", "--work", str(tmp_path / "w"),
               "--reports", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err[-1].startswith("teleop-sim run: error: checkpoint ") and "Traceback" not in "".join(err)
    assert not list((tmp_path / "w").glob("logs/*.mcap"))
