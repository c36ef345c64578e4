import json
import math

import numpy as np
import pytest
import torch
import trimesh

from inc3d.assets import AssetDatabase, AssetRecord
from inc3d.datasets.fake import fake_scenes
from inc3d.datasets.sequences import build_sequence
from inc3d.graph import Box, IncrementalUpdate, SceneObject
from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
from inc3d.train.augment import InputNoiseConfig, perturb_object, perturb_sequence
from inc3d.train.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from inc3d.train.curriculum import CurriculumConfig, merge_steps, plan_epoch, step_cap
from inc3d.train.losses import LossWeights, layout_loss, shape_loss, total_loss
from inc3d.train.trainer import TrainConfig, Trainer, run_batch, to_steps, train_from_config
from inc3d.vocab import DEFAULT_VOCABULARY as VOCAB, Vocabulary

D = 4


@pytest.fixture(scope="module")
def tiny():
    scenes = fake_scenes(10, 3, (4, 8), feature_dim=D)
    return scenes, {s.scene_id: build_sequence(s) for s in scenes}


def test_layout_loss_wraps_yaw():
    a = torch.tensor([[0, 0, 0, 1, 1, 1, math.pi - 0.01]])
    b = torch.tensor([[0, 0, 0, 1, 1, 1, -math.pi + 0.01]])
    assert float(layout_loss(a, b)) == pytest.approx(0.02, abs=1e-5)
    with pytest.raises(ValueError, match=r"must both have shape \(n, 7\), got \(1, 7\) and \(1, 6\)"):
        layout_loss(a, b[:, :6])
    t = torch.tensor([[1.0, float("nan")], [1.0, 2.0]])
    assert float(shape_loss(torch.tensor([[0.0, 0.0], [1.0, 1.0]]), t)) == pytest.approx(0.5)
    loss, parts = total_loss(a, torch.zeros(1, 2), a, torch.ones(1, 2))
    assert float(loss) == pytest.approx(1.0) and parts["layout"] == 0.0


def test_augment_defaults_and_zero_noise():
    cfg = InputNoiseConfig()
    assert (cfg.position_sigma, cfg.size_sigma, cfg.yaw_sigma_deg, cfg.descriptor_sigma) == (0.05, 0.05, 5.0, 0.05)
    o = SceneObject(1, "chair", Box([1, 2, 0.4], [0.5, 0.6, 0.8], 0.3), np.ones(64), "chair-1")
    rng = np.random.default_rng(0)
    noisy = [perturb_object(o, cfg, rng) for _ in range(2000)]
    dc = np.stack([n.box.centre - o.box.centre for n in noisy])
    assert np.std(dc) == pytest.approx(0.05, rel=0.05)
    ds = np.stack([n.box.size / o.box.size - 1 for n in noisy])
    assert np.std(ds) == pytest.approx(0.05, rel=0.05)
    assert np.degrees(np.std([n.box.yaw - o.box.yaw for n in noisy])) == pytest.approx(5.0, rel=0.05)
    assert np.std(np.stack([n.shape_feature - 1 for n in noisy])) == pytest.approx(0.05, rel=0.05)
    assert all(n.asset_id is None for n in noisy[:5])
    same = perturb_object(o, InputNoiseConfig(0, 0, 0, 0), rng)
    np.testing.assert_allclose(same.box.as_array(), o.box.as_array(), atol=1e-12)
    with pytest.raises(ValueError, match="position_sigma must be >= 0, got -1"):
        InputNoiseConfig(position_sigma=-1)


def test_merge_steps_and_curriculum_schedule(tiny):
    scenes, seqs = tiny
    seq = max(seqs.values(), key=len)
    merged = merge_steps(seq, 2)
    assert len(merged) == 2 and [u.step for u in merged] == [0, 1]
    assert sorted(o.id for u in merged for o in u.new_objects) == sorted(o.id for u in seq for o in u.new_objects)
    assert sum(len(u.new_relations) for u in merged) == sum(len(u.new_relations) for u in seq)
    caps = [step_cap(e, 10, 8, CurriculumConfig()) for e in range(10)]
    assert caps[0] == 1 and caps[-1] == 8 and caps == sorted(caps) and caps[5] == 8
    rng = np.random.default_rng(0)
    lengths = [1, 5, 3, 8, 2, 6]
    batches = plan_epoch(lengths, 3, 10, 2, CurriculumConfig(), rng)
    eff = [max(min(lengths[i], cap) for i in idx) for idx, cap in batches]
    assert eff == sorted(eff)  # few -> many within the epoch
    random_steps = {s for _ in range(5) for _, s in plan_epoch(lengths, 0, 10, 2, CurriculumConfig(enabled=False), rng)}
    assert len(random_steps) > 2 and max(random_steps) <= 8
    with pytest.raises(ValueError, match="ramp_fraction must be in \\[0, 1\\], got 2"):
        CurriculumConfig(ramp_fraction=2)


def test_training_clearly_reduces_the_loss(tiny):
    # the autoencoder (no input noise) with absolute decoders: a few hundred Adam steps
    scenes, seqs = tiny
    cfg = TrainConfig(method="incremental3d", epochs=50, batch_size=2, lr=3e-3, progress=False,
                      model=ModelConfig(hidden_dim=16, class_dim=8, num_layers=1, residual=False),
                      noise=InputNoiseConfig(0, 0, 0, 0), loss=LossWeights(retrieval=0.0))
    two_step = {k: merge_steps(v, 2) for k, v in seqs.items()}  # fewer forward passes per Adam step
    tr = Trainer(cfg, scenes[:8], scenes[:2], D, sequences=two_step)
    first = tr.validate()["val_loss"]
    net, hist = tr.fit()
    assert len(hist) == 50  # 50 epochs x 4 batches = 200 Adam steps
    assert hist[-1]["train_loss"] < 0.4 * hist[0]["train_loss"]
    assert tr.validate()["val_loss"] < 0.4 * first


def test_every_trainable_method_runs_one_epoch(tiny):
    scenes, seqs = tiny
    for method in ("incremental3d_nocurriculum", "baseline1", "baseline2"):
        cfg = TrainConfig(method=method, epochs=1, batch_size=4, progress=False, loss=LossWeights(retrieval=0.0))
        net, hist = Trainer(cfg, scenes[:6], scenes[6:], D, sequences=seqs).fit()
        assert math.isfinite(hist[0]["val_loss"]) and net.config.context in ("cls", "mean", "none")
    with pytest.raises(ValueError, match="method 'passthrough' has nothing to train"):
        TrainConfig(method="passthrough")
    with pytest.raises(ValueError, match="unknown method 'nope'"):
        TrainConfig(method="nope")
    with pytest.raises(ValueError, match="epochs must be >= 1, got 0"):
        TrainConfig(epochs=0)


def test_checkpoint_round_trip_and_errors(tmp_path, tiny):
    scenes, seqs = tiny
    torch.manual_seed(0)
    stats = NormStats.from_scenes(scenes, D)
    net = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4), VOCAB, D, stats)
    for p in net.parameters():  # make the heads non-trivial
        torch.nn.init.normal_(p, 0, 0.1)
    path = save_checkpoint(tmp_path / "m.pt", net, "incremental3d", "all", stats, {"epochs": 1}, [{"epoch": 1}])
    raw = torch.load(path, weights_only=True)
    assert raw["format"] == "inc3d-checkpoint" and raw["vocabulary"]["classes"] == list(VOCAB.classes)
    back, meta = load_checkpoint(path, feature_dim=D)
    assert meta["method"] == "incremental3d" and meta["history"] == [{"epoch": 1}]
    seq = [to_steps(perturb_sequence(seqs[s.scene_id], InputNoiseConfig(), 0), seqs[s.scene_id], VOCAB, D)
           for s in scenes[:2]]
    with torch.no_grad():
        a, _, _ = run_batch(net.eval(), seq, LossWeights(retrieval=0.0))
        b, _, _ = run_batch(back, seq, LossWeights(retrieval=0.0))
    assert float(a) == pytest.approx(float(b), rel=1e-6)
    with pytest.raises(ValueError, match="checkpoint m.pt was trained with a different class vocabulary"):
        load_checkpoint(path, vocab=Vocabulary(classes=VOCAB.classes[:-1]))
    with pytest.raises(CheckpointError, match="shape features of length 4, but the asset database has length 7"):
        load_checkpoint(path, feature_dim=7)
    torch.save({"format": "other"}, tmp_path / "x.pt")
    with pytest.raises(CheckpointError, match="expected format 'inc3d-checkpoint', got 'other'"):
        load_checkpoint(tmp_path / "x.pt")


def test_train_command_end_to_end(tmp_path):
    from inc3d.cli import main
    from inc3d.datasets.sgfront import write_sgfront

    scenes = fake_scenes(8, 5, (4, 7), feature_dim=D)
    recs = {}
    for s in scenes:
        for o in s.objects:
            aid = f"{o.cls}-{o.id % 2}"
            if aid not in recs:
                recs[aid] = AssetRecord(aid, o.cls, 0, 0, o.box.size, o.shape_feature)
            o.asset_id = aid
    AssetDatabase(list(recs.values()), {a: trimesh.creation.box() for a in recs}).save(tmp_path / "assets")
    write_sgfront(scenes[:6], tmp_path, "bedroom", "train")
    write_sgfront(scenes[6:], tmp_path, "bedroom", "val")
    rc = main(["train", "--data", str(tmp_path), "--category", "bedroom", "--method", "incremental3d",
               "--epochs", "2", "--out", str(tmp_path / "ck"), "--hidden", "16", "--no-progress"])
    assert rc == 0
    ck = tmp_path / "ck" / "incremental3d-bedroom.pt"
    net, meta = load_checkpoint(ck)
    assert meta["category"] == "bedroom" and meta["train_config"]["train_rooms"] == 6
    assert (tmp_path / "ck" / "incremental3d-bedroom.log.csv").read_text().startswith("epoch,train_loss")
    assert len(json.loads((tmp_path / "ck" / "incremental3d-bedroom.log.json").read_text())["history"]) == 2


def _chair_db():
    feats = {"chair-0": [0.0, 0.0, 0.0, 0.0], "chair-1": [1.0, 0.0, 0.0, 0.0], "chair-2": [0.0, 1.0, 0.0, 0.0],
             "sofa-0": [0.0, 0.0, 1.0, 1.0]}
    recs = [AssetRecord(a, a.split("-")[0], 0, 0, [1, 1, 1], f) for a, f in feats.items()]
    return AssetDatabase(recs, {r.asset_id: trimesh.creation.box() for r in recs})


def test_retrieval_loss_lowest_at_the_true_asset():
    from inc3d.train.retrieval import AssetTable, retrieval_loss

    db = _chair_db()
    table = AssetTable(db, VOCAB)
    chair, sofa = VOCAB.class_index("chair"), VOCAB.class_index("sofa")
    t = table.targets([chair, chair, sofa, chair], ["chair-1", None, "sofa-0", "bed-9"])
    assert t.tolist() == [1, -1, 0, -1]
    cls = torch.tensor([chair])
    target = torch.tensor([1])
    true = torch.tensor([[1.0, 0.0, 0.0, 0.0]])
    at_true = float(retrieval_loss(true, cls, target, table, 0.1))
    # any other prediction costs more: another asset, the class mean, or halfway to a wrong asset
    for other in ([0.0, 0.0, 0.0, 0.0], [1 / 3, 1 / 3, 0.0, 0.0], [0.5, 0.5, 0.0, 0.0], [0.6, 0.0, 0.0, 0.0]):
        assert float(retrieval_loss(torch.tensor([other]), cls, target, table, 0.1)) > at_true + 1e-3
    # the sofa has one asset: its cross-entropy is 0 wherever the prediction is (padding is masked)
    assert float(retrieval_loss(torch.tensor([[5.0, 5, 5, 5]]), torch.tensor([sofa]), torch.tensor([0]), table,
                                0.1)) == pytest.approx(0.0, abs=1e-6)
    # rows without a known asset are ignored; none known -> 0 with a gradient path
    both = retrieval_loss(torch.cat([true, torch.zeros(1, 4)]), torch.tensor([chair, chair]),
                          torch.tensor([1, -1]), table, 0.1)
    assert float(both) == pytest.approx(at_true)
    assert float(retrieval_loss(true, cls, torch.tensor([-1]), table, 0.1)) == 0.0
    with pytest.raises(ValueError, match="tau must be > 0, got 0"):
        retrieval_loss(true, cls, target, table, 0.0)
    with pytest.raises(ValueError, match=r"expected pred \(n, 4\)"):
        retrieval_loss(true[:, :3], cls, target, table, 0.1)


def test_trainer_with_retrieval_loss():
    scenes = fake_scenes(10, 3, (4, 8), feature_dim=D)
    recs = {}
    for s in scenes:
        for o in s.objects:
            aid = f"{o.cls}-{o.id % 3}"
            if aid not in recs:
                recs[aid] = AssetRecord(aid, o.cls, 0, 0, o.box.size, o.shape_feature)
            o.asset_id = aid
    seqs = {s.scene_id: build_sequence(s) for s in scenes}
    db = AssetDatabase(list(recs.values()), {a: trimesh.creation.box() for a in recs})
    assert LossWeights().retrieval > 0  # on by default (docs/model.md)
    cfg = TrainConfig(epochs=1, batch_size=4, progress=False, model=ModelConfig(hidden_dim=16),
                      loss=LossWeights(retrieval=1.0))
    with pytest.raises(ValueError, match="needs the asset database"):
        Trainer(cfg, scenes[:6], scenes[6:], D, sequences=seqs)
    with pytest.raises(ValueError, match="retrieval_tau must be > 0, got -1"):
        LossWeights(retrieval=1.0, retrieval_tau=-1)
    tr = Trainer(cfg, scenes[:6], scenes[6:], D, sequences=seqs, assets=db)
    _, hist = tr.fit()
    assert hist[0]["val_retrieval"] > 0 and math.isfinite(hist[0]["val_loss"])
    # the validation loss is the paper's terms plus the retrieval term
    assert hist[0]["val_loss"] == pytest.approx(5 * hist[0]["val_layout"] + hist[0]["val_shape"]
                                                + hist[0]["val_retrieval"], rel=1e-4)
