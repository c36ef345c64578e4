"""Relation pooling (inc3d.nn.relation_pool) and loading of checkpoints saved before it existed."""

import numpy as np
import pytest
import torch

from inc3d.graph import Box, Relation, SceneObject
from inc3d.methods.incremental3d import forward_step
from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
from inc3d.train.checkpoint import load_checkpoint, save_checkpoint
from inc3d.vocab import DEFAULT_VOCABULARY as VOCAB

D = 4

#: Outputs of the packaged oracle checkpoints on the scene of ``_objects`` (two steps), computed
#: with the network as it was before the relation options existed (main at e36d332).
OLD_BOXES = {
    "incremental3d-diningroom": [
        [-0.006985, -0.000975, 0.438255, 0.499197, 0.494296, 0.877440, -0.004927],
        [0.985827, 0.292360, 0.440299, 0.495836, 0.496441, 0.875462, -0.004218],
        [0.498675, 0.579680, 0.416490, 0.529914, 0.562656, 0.859603, -0.003940],
        [0.188967, 0.887217, 0.446070, 0.505168, 0.502605, 0.897473, 0.245088],
    ],
    "baseline2-bedroom": [
        [0.000739, 0.002869, 0.457113, 0.493270, 0.486275, 0.904098, 0.000715],
        [1.000694, 0.303012, 0.455046, 0.493903, 0.485979, 0.903213, 0.000593],
        [0.502476, 0.602140, 0.484413, 0.477950, 0.506234, 0.876830, 0.000896],
        [0.200847, 0.902583, 0.452447, 0.493901, 0.486852, 0.904983, 0.000285],
    ],
}
OLD_FEATURE_ABS_SUM = {"incremental3d-diningroom": 26.4802, "baseline2-bedroom": 25.6195}


def _objects(feature_dim):
    rng = np.random.default_rng(0)
    out = []
    for i, (cls, x) in enumerate([("dining_chair", 0.0), ("dining_chair", 1.0), ("dining_table", 0.5),
                                  ("dining_chair", 0.2)]):
        out.append(SceneObject(i, cls, Box([x, 0.3 * i, 0.45], [0.5, 0.5, 0.9], 0.1 * i),
                               rng.normal(0, 1, feature_dim).astype(np.float32) * 0.1, None))
    return out


def _play(net, objs, steps):
    """Run the steps [(objects, relations)] through forward_step; returns boxes, |features| sum, states."""
    cache, cls = {}, (net.encoder.cls_init.detach().clone()[None] if net.uses_cls else None)
    boxes, fsum, states = [], 0.0, []
    with torch.inference_mode():
        for ids, rels in steps:
            st, cls, pb, pf = forward_step(net, [objs[i] for i in ids], rels, cache, cls)
            cache.update({i: st[k] for k, i in enumerate(ids)})
            boxes.append(pb)
            fsum += float(np.abs(pf).sum())
            states.append(st)
    return np.concatenate(boxes), fsum, states


OLD_STEPS = [([0, 1, 2], [Relation(0, 11, 1), Relation(0, 0, 2), Relation(1, 1, 2)]),
             ([3], [Relation(3, 11, 0), Relation(3, 4, 2)])]


@pytest.mark.parametrize("name", sorted(OLD_BOXES))
def test_packaged_old_checkpoints_load_as_the_old_network(name):
    from teleop_sim.resources import checkpoint_dir

    net, meta = load_checkpoint(checkpoint_dir("oracle") / f"{name}.pt")
    assert "relation_pool" not in meta["model_config"]
    assert not net.config.relation_pool and not net.config.edge_geometry and net.raw_proj is None
    boxes, fsum, states = _play(net, _objects(net.feature_dim), OLD_STEPS)
    assert states[0].shape[1] == net.config.num_layers + 1  # no input row in the old layout
    np.testing.assert_allclose(boxes, np.array(OLD_BOXES[name]), atol=2e-5)
    assert fsum == pytest.approx(OLD_FEATURE_ABS_SUM[name], abs=2e-3)


def _pool_net(**kw):
    torch.manual_seed(3)
    net = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4, relation_pool=True, **kw), VOCAB, D,
                        NormStats.identity(D)).eval()
    with torch.no_grad():  # open every gate: g = 1 on every candidate pair
        net.encoder.pool.gate[-1].weight.zero_()
        net.encoder.pool.gate[-1].bias.fill_(30.0)
    return net


def _chairs():
    f = np.zeros(D, dtype=np.float32)
    return [SceneObject(0, "dining_chair", Box([0, 0, 0.45], [0.40, 0.50, 0.90], 0.0), f, None),
            SceneObject(1, "dining_chair", Box([1, 0, 0.45], [0.50, 0.40, 1.00], 0.0), f, None),
            SceneObject(2, "dining_table", Box([0.5, 1, 0.4], [1.2, 0.8, 0.8], 0.0), f, None),
            SceneObject(3, "dining_chair", Box([2, 0, 0.45], [0.45, 0.45, 0.80], 0.0), f, None)]


def test_open_gates_average_log_sizes_over_candidates():
    """Untrained residual heads are the passthrough; with every gate open the pooled correction
    moves a node's log-size to the mean over itself and its candidates (the sibling mean)."""
    objs = _chairs()
    s = np.array([o.box.size for o in objs])
    net = _pool_net()
    # step 1: chairs 0 and 1 in one update (same class: candidates without an edge), the table alone
    boxes, _, states = _play(net, objs, [([0, 1, 2], [])])
    assert states[0].shape[1] == net.config.num_layers + 2  # input row + layers
    gm = np.sqrt(s[0] * s[1])
    np.testing.assert_allclose(boxes[0, 3:6], gm, rtol=1e-4)
    np.testing.assert_allclose(boxes[1, 3:6], gm, rtol=1e-4)
    np.testing.assert_allclose(boxes[2, 3:6], s[2], rtol=1e-5)  # no candidate: unchanged
    # step 2: chair 3 sees the cached chair 0 through an edge (the input row of the cache)
    boxes, _, _ = _play(net, objs, [([0], []), ([3], [Relation(3, 11, 0)])])
    np.testing.assert_allclose(boxes[1, 3:6], np.sqrt(s[3] * s[0]), rtol=1e-4)
    # without an edge an old node is no candidate
    boxes, _, _ = _play(net, objs, [([0], []), ([3], [])])
    np.testing.assert_allclose(boxes[1, 3:6], s[3], rtol=1e-5)
    # pool_same_class=False: same-class nodes of one update need an edge
    net = _pool_net(pool_same_class=False)
    boxes, _, _ = _play(net, objs, [([0, 1, 2], [])])
    np.testing.assert_allclose(boxes[:, 3:6], s[:3], rtol=1e-5)
    boxes, _, _ = _play(net, objs, [([0, 1, 2], [Relation(0, 11, 1)])])
    np.testing.assert_allclose(boxes[0, 3:6], gm, rtol=1e-4)


def test_relation_options_round_trip_through_a_checkpoint(tmp_path):
    torch.manual_seed(5)
    net = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4, relation_pool=True, edge_geometry=True), VOCAB, D,
                        NormStats.identity(D)).eval()
    for p in net.parameters():  # make every part (zero-initialised last layers too) matter
        torch.nn.init.normal_(p, 0.0, 0.2)
    path = save_checkpoint(tmp_path / "m.pt", net, "incremental3d", "diningroom", NormStats.identity(D))
    loaded, meta = load_checkpoint(path)
    assert loaded.config.relation_pool and loaded.config.edge_geometry
    steps = [([0, 1, 2], [Relation(0, 11, 1), Relation(2, 6, 0)]), ([3], [Relation(3, 11, 0), Relation(3, 4, 2)])]
    a, fa, _ = _play(net, _chairs(), steps)
    b, fb, _ = _play(loaded, _chairs(), steps)
    np.testing.assert_allclose(a, b, atol=1e-6)
    assert fa == pytest.approx(fb)


def test_relation_option_errors():
    with pytest.raises(ValueError, match="relation_pool must be true or false, got 'yes'"):
        ModelConfig(relation_pool="yes")
    with pytest.raises(ValueError, match="need hidden_dim > 11 \\(or relation_pool=False\\), got 8"):
        ModelConfig(hidden_dim=8, relation_pool=True)
