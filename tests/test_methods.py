import numpy as np
import pytest
import torch
import trimesh

from inc3d.assets import AssetDatabase, AssetRecord
from inc3d.datasets.fake import fake_scene
from inc3d.graph import Box, IncrementalUpdate, Relation, SceneObject
from inc3d.methods import (METHODS, FullRegenerationGenerator, IncrementalGenerator, PassthroughGenerator,
                           make_method, method_spec)
from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
from inc3d.train.checkpoint import CheckpointError, save_checkpoint
from inc3d.train.evaluate import evaluate_generator
from inc3d.vocab import DEFAULT_VOCABULARY as VOCAB, FINE_CLASSES, Vocabulary

D = 4


def _assets():
    recs = []
    for ci, cls in enumerate(FINE_CLASSES):
        for k in range(3):
            f = np.zeros(D, dtype=np.float32)
            f[k] = 1.0
            f[3] = ci / 10
            recs.append(AssetRecord(f"{cls}-{k}", cls, k, 0, [1, 1, 1], f))
    return AssetDatabase(recs, {r.asset_id: trimesh.creation.box() for r in recs})


def _updates(n=12, seed=0, assets=None):
    s = fake_scene(seed, n, D)
    if assets is not None:  # give each object a real asset and its feature
        for o in s.objects:
            rec = assets.by_class(o.cls)[o.id % 3]
            o.asset_id, o.shape_feature = rec.asset_id, rec.feature.copy()
    by_id, seen, ups = s.object_by_id(), set(), []
    for k in range(0, n, 3):
        chunk = list(range(k, min(n, k + 3)))
        seen |= set(chunk)
        rels = [r for r in s.relations if (r.subject in chunk or r.object in chunk)
                and r.subject in seen and r.object in seen]
        ups.append(IncrementalUpdate(s.scene_id, k // 3, [by_id[i] for i in chunk], rels))
    return s, ups


def _net(context):
    torch.manual_seed(0)
    return SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4, context=context), VOCAB, D, NormStats.identity(D))


def test_registry_names_and_bad_name():
    assert set(METHODS) == {"incremental3d", "incremental3d_nocurriculum", "baseline1", "baseline2", "passthrough"}
    with pytest.raises(ValueError, match="unknown method 'b3'; expected one of: incremental3d, .*passthrough"):
        method_spec("b3")
    assert method_spec("baseline1").regime == "full" and method_spec("baseline2").context == "none"
    assert not method_spec("incremental3d_nocurriculum").curriculum


def test_missing_checkpoint_says_how_to_train(tmp_path):
    with pytest.raises(CheckpointError, match="expected .*incremental3d-bedroom.pt; train one with `inc3d train"):
        make_method("incremental3d", checkpoint_dir=tmp_path, category="bedroom")


def test_passthrough_places_estimates_and_retrieves_by_descriptor():
    db = _assets()
    scene, ups = _updates(assets=db)
    gen = make_method("passthrough", assets=db)
    out = gen.apply(ups[0])
    assert [p.id for p in out] == [o.id for o in ups[0].new_objects]
    for p, o in zip(out, ups[0].new_objects):
        np.testing.assert_array_equal(p.box.centre, o.box.centre)
        assert p.asset_id == o.asset_id
        np.testing.assert_allclose(p.transform, o.box.transform())
    rep = evaluate_generator(gen, "passthrough", [scene], [ups])
    assert rep.objects == 12 and rep.missing == 0 and rep.pos_cm == 0.0 and rep.retrieval == 1.0


def test_incremental_generator_places_only_new_nodes_and_keeps_the_scene():
    db = _assets()
    scene, ups = _updates(assets=db)
    gen = IncrementalGenerator(_net("cls"), db)
    placed = []
    for u in ups:
        out = gen.apply(u)
        assert sorted(p.id for p in out) == sorted(o.id for o in u.new_objects)
        placed += out
    assert sorted(gen.scene()) == list(range(12))
    # untrained residual heads: the input boxes come back, and the assets by retrieval
    for p in placed:
        o = scene.object_by_id()[p.id]
        np.testing.assert_allclose(p.box.centre, o.box.centre, atol=1e-5)
        np.testing.assert_allclose(p.transform, p.box.transform())
        assert p.asset_id == o.asset_id
    assert len(gen._cache) == 12 and gen.scene_embedding.shape == (16,)
    gen.reset("again")
    assert gen.scene() == {} and gen.apply(IncrementalUpdate("x", 0, [], [])) == []


def test_baseline1_returns_every_object_each_step():
    scene, ups = _updates()
    gen = FullRegenerationGenerator(_net("mean"), None)
    sizes = [len(gen.apply(u)) for u in ups]
    assert sizes == [3, 6, 9, 12]
    with pytest.raises(ValueError, match="context 'mean', got 'cls'"):
        FullRegenerationGenerator(_net("cls"))
    with pytest.raises(ValueError, match="got 'mean'"):
        IncrementalGenerator(_net("mean"))


def test_make_method_loads_checkpoints_and_checks_vocabulary(tmp_path):
    db = _assets()
    _, ups = _updates(assets=db)
    for name in ("incremental3d", "baseline1", "baseline2"):
        net = _net(method_spec(name).context)
        save_checkpoint(tmp_path / f"{name}-all.pt", net, name, "all", NormStats.identity(D))
        gen = make_method(name, checkpoint_dir=tmp_path, category="all", assets=db)
        assert gen.name == name
        out = gen.apply(ups[0])
        assert len(out) == 3 and all(p.asset_id is not None for p in out)
    other = Vocabulary(classes=VOCAB.classes[1:])
    with pytest.raises(ValueError, match="different class vocabulary"):
        make_method("incremental3d", checkpoint_dir=tmp_path, assets=db, vocab=other)


def test_robot_edges_to_unknown_objects_are_ignored():
    gen = IncrementalGenerator(_net("cls"))
    o = SceneObject(3, "chair", Box([0, 0, 0.4], [0.5, 0.5, 0.8], 0.0), np.zeros(D), None)
    out = gen.apply(IncrementalUpdate("s", 0, [o], [Relation(3, 0, 77)]))
    assert len(out) == 1 and out[0].asset_id is None


def test_incremental_per_update_work_does_not_scan_the_scene():
    # the cache is never iterated: a cache that raises on iteration still works
    class NoScan(dict):
        def __iter__(self):
            raise AssertionError("scanned")

        def values(self):
            raise AssertionError("scanned")

    gen = IncrementalGenerator(_net("cls"))
    _, ups = _updates(n=30)
    gen.apply(ups[0])
    gen._cache = NoScan(gen._cache)
    for u in ups[1:]:
        gen.apply(u)
    assert len(gen.scene()) == 30


def test_passthrough_without_descriptor_uses_best_fit():
    db = _assets()
    o = SceneObject(1, "chair", Box([0, 0, 0.4], [0.5, 0.5, 0.8], 0.0), None, None)
    out = PassthroughGenerator(db).apply(IncrementalUpdate("s", 0, [o], []))
    assert out[0].asset_id.startswith("chair-")


def test_committed_checkpoints_load_and_run():
    from teleop_sim.resources import checkpoint_dir

    root = checkpoint_dir()
    paths = sorted(root.glob("*.pt"))
    assert len(paths) == 12  # 4 trained methods x 3 categories ship with the package
    _, ups = _updates(n=6)
    for path in paths:
        method, category = path.stem.rsplit("-", 1)
        gen = make_method(method, checkpoint_dir=root, category=category)
        for u in ups:  # 4-d features here, the checkpoints use the asset library's: drop them
            u = IncrementalUpdate(u.scene_id, u.step, [SceneObject(o.id, o.cls, o.box, None, None)
                                                       for o in u.new_objects], u.new_relations)
            out = gen.apply(u)
            assert all(np.isfinite(p.transform).all() for p in out)
        assert len(gen.scene()) == 6
