import math

import numpy as np
import pytest
import torch

from inc3d.graph import Box, Relation, SceneObject
from inc3d.nn import (GraphPart, ModelConfig, NormStats, SceneGraphEncoder, SceneGraphNet, TripletGCNConv,
                      build_local_graph, objects_to_arrays)
from inc3d.vocab import DEFAULT_VOCABULARY as VOCAB


def _naive_layer(layer, x, e, edge_index):
    """Loop reference of TripletGCNConv (all nodes active)."""
    h = layer.hidden_dim
    pooled = torch.zeros(x.shape[0], h)
    count = torch.zeros(x.shape[0])
    new_e = []
    for k in range(edge_index.shape[1]):
        s, o = int(edge_index[0, k]), int(edge_index[1, k])
        t = layer.g1(torch.cat([x[s], e[k], x[o]])[None])[0]
        pooled[s] += t[:h]
        pooled[o] += t[h + layer.edge_dim:]
        count[s] += 1
        count[o] += 1
        new_e.append(e[k] + t[h:h + layer.edge_dim])
    rho = pooled / count.clamp_min(1)[:, None]
    return x + layer.g2(rho), torch.stack(new_e)


def test_triplet_layer_matches_loop_reference_and_repr():
    torch.manual_seed(0)
    layer = TripletGCNConv(6, 5, 7)
    x, e = torch.randn(5, 6), torch.randn(6, 5)
    edge_index = torch.tensor([[0, 1, 2, 3, 0, 4], [1, 2, 0, 0, 3, 3]])
    out_x, out_e = layer(x, e, edge_index)
    ref_x, ref_e = _naive_layer(layer, x, e, edge_index)
    torch.testing.assert_close(out_x, ref_x, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(out_e, ref_e, atol=1e-5, rtol=1e-5)
    assert "node_dim=6" in repr(layer) and "hidden=7" in repr(layer)
    # passive rows: same active outputs (messages to passive nodes are dropped)
    part_x, _ = layer(x, e, edge_index, num_active=3)
    torch.testing.assert_close(part_x, out_x[:3])
    with pytest.raises(ValueError, match=r"x must have shape \(N, 6\), got \(5, 4\)"):
        layer(torch.randn(5, 4), e, edge_index)


def _obj(i, cls="chair", x=0.0):
    return SceneObject(i, cls, Box([x, 0.3 * i, 0.4], [0.5, 0.5, 0.8], 0.1 * i), np.full(4, 0.1 * i), None)


def _net(context="cls", layers=2):
    """The triplet-GCN network alone (relation pooling off: these tests pin the GCN's equivalences;
    tests/test_relation_pool.py covers the pooling)."""
    torch.manual_seed(1)
    return SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4, num_layers=layers, context=context,
                                     relation_pool=False), VOCAB, 4,
                         NormStats.identity(4)).eval()


def _encode(net, objs, rels, cache, cls_in):
    c, b, f = (torch.from_numpy(a) for a in objects_to_arrays(objs, VOCAB, 4))
    g = build_local_graph([GraphPart([o.id for o in objs], rels, cache)], net.encoder.cls_predicate, net.uses_cls)
    return net.encode(g, c, b, f, cls_in)


def test_first_step_with_empty_cls_equals_full_pass_with_cls_node():
    net = _net("cls")
    objs = [_obj(0), _obj(1, "table"), _obj(2)]
    rels = [Relation(0, 4, 1), Relation(2, 0, 1)]
    with torch.no_grad():
        states, eg, cls_out = _encode(net, objs, rels, {}, net.encoder.cls_init[None])
        # full pass: the CLS node is just one more node whose input is cls_init, joined both ways
        x0 = net.featurizer(*(torch.from_numpy(a) for a in objects_to_arrays(objs, VOCAB, 4)))
        x = torch.cat([x0, net.encoder.cls_init[None]])
        ei = [[0, 2, 0, 3, 1, 3, 2, 3], [1, 1, 3, 0, 3, 1, 3, 2]]
        pr = [4, 0] + [net.encoder.cls_predicate] * 6
        e = net.encoder.pred_emb(torch.tensor(pr))
        for layer in net.encoder.layers:
            x, e = layer(x, e, torch.tensor(ei))
    torch.testing.assert_close(states[:, -1], x[:3], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(cls_out[0], x[3], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(eg, cls_out.expand(3, -1))


def test_one_layer_incremental_equals_full_pass_on_new_nodes():
    # with one layer a new node only reads layer-0 states, which the cache holds exactly
    net = _net("none", layers=1)
    old = [_obj(0), _obj(1)]
    new = [_obj(2, "table"), _obj(3, "lamp")]
    r_old = [Relation(0, 4, 1)]
    r_new = [Relation(2, 0, 0), Relation(3, 6, 2), Relation(1, 5, 3)]
    with torch.no_grad():
        cache = {}
        s_old, _, _ = _encode(net, old, r_old, {}, None)
        cache.update({o.id: s_old[i] for i, o in enumerate(old)})
        s_new, _, _ = _encode(net, new, r_new, cache, None)
        s_full, _, _ = _encode(net, old + new, r_old + r_new, {}, None)
    torch.testing.assert_close(s_new[:, -1], s_full[2:, -1], atol=1e-5, rtol=1e-5)


def test_new_node_without_old_neighbours_equals_its_own_full_pass_and_old_cache_is_untouched():
    net = _net("none", layers=2)
    old = [_obj(0), _obj(1)]
    new = [_obj(5, "table", x=9.0), _obj(6, "lamp", x=9.5)]
    r_new = [Relation(5, 0, 6)]
    with torch.no_grad():
        s_old, _, _ = _encode(net, old, [Relation(0, 4, 1)], {}, None)
        cache = {o.id: s_old[i] for i, o in enumerate(old)}
        before = {k: v.clone() for k, v in cache.items()}
        s_inc, _, _ = _encode(net, new, r_new, cache, None)
        s_alone, _, _ = _encode(net, new, r_new, {}, None)
    torch.testing.assert_close(s_inc, s_alone)
    for k in before:
        assert torch.equal(cache[k], before[k])


def test_cls_carries_context_between_steps():
    net = _net("cls")
    with torch.no_grad():
        _, _, cls1 = _encode(net, [_obj(0), _obj(1)], [Relation(0, 4, 1)], {}, net.encoder.cls_init[None])
        s_a, _, _ = _encode(net, [_obj(5, x=9.0)], [], {}, cls1)
        s_b, _, _ = _encode(net, [_obj(5, x=9.0)], [], {}, net.encoder.cls_init[None])
    assert not torch.allclose(s_a[:, -1], s_b[:, -1])  # the scene embedding reached the new node


class _NoScanDict(dict):
    """A cache that fails when anything iterates over it (no O(N) work per step)."""

    def __iter__(self):
        raise AssertionError("the cache was scanned")

    def keys(self):
        raise AssertionError("the cache was scanned")

    def values(self):
        raise AssertionError("the cache was scanned")

    def items(self):
        raise AssertionError("the cache was scanned")


def test_local_graph_gathers_only_linked_old_nodes():
    cache = _NoScanDict({i: torch.full((3, 8), float(i)) for i in range(1000)})
    g = build_local_graph([GraphPart([2000, 2001], [Relation(2000, 0, 7), Relation(42, 1, 2001),
                                                    Relation(2000, 2, 2001), Relation(5, 3, 6),
                                                    Relation(2000, 4, 99999)], cache)], 15, use_cls=True)
    assert g.num_new == 2 and g.num_cls == 1
    assert g.old_keys == [(0, 7), (0, 42)]
    assert g.old_states.shape == (2, 3, 8) and float(g.old_states[1, 0, 0]) == 42.0
    # 3 relation edges (old-old 5-6 and the unknown 99999 are skipped) + 2 x (2 new + 2 linked) cls edges
    assert g.edge_index.shape == (2, 3 + 8)
    assert int((g.edge_pred == 15).sum()) == 8


def test_gradients_flow_only_through_new_nodes():
    from inc3d.train.trainer import StepBatch, forward_step

    net = _net("cls")
    net.train()

    def step(objs, rels, grad):
        c, b, f = objects_to_arrays(objs, VOCAB, 4)
        b = torch.from_numpy(b).requires_grad_(grad)
        return StepBatch([o.id for o in objs], rels, torch.from_numpy(c), b, torch.from_numpy(f), b.detach(),
                         torch.from_numpy(f))

    s0 = step([_obj(0), _obj(1)], [Relation(0, 4, 1)], True)
    s1 = step([_obj(2), _obj(3)], [Relation(2, 0, 0), Relation(3, 1, 1)], True)
    cache = {}
    _, _, cls0, _ = forward_step(net, [s0], [cache], [net.encoder.cls_init])
    pb, pf, _, _ = forward_step(net, [s1], [cache], [cls0[0].detach()])
    (pb.sum() + pf.sum()).backward()
    assert s0.boxes_in.grad is None
    assert s1.boxes_in.grad is not None and float(s1.boxes_in.grad.abs().sum()) > 0
    assert all(not v.requires_grad for v in cache.values())


def test_untrained_residual_decoders_reproduce_their_input():
    torch.manual_seed(1)
    net = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4, yaw_bins=0), VOCAB, 4, NormStats.identity(4)).eval()
    objs = [_obj(0), _obj(1, "table")]
    c, b, f = (torch.from_numpy(a) for a in objects_to_arrays(objs, VOCAB, 4))
    with torch.no_grad():
        states, eg, _ = _encode(net, objs, [Relation(0, 4, 1)], {}, net.encoder.cls_init[None])
        boxes, feats = net.decode(states[:, -1], eg, c, b, f)
    torch.testing.assert_close(boxes, b, atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(feats, f, atol=1e-6, rtol=1e-6)


def test_missing_feature_and_config_errors():
    net = _net("none")
    o = SceneObject(0, "chair", Box([0, 0, 0.4], [0.5, 0.5, 0.8], 0.0), None, None)
    c, b, f = (torch.from_numpy(a) for a in objects_to_arrays([o], VOCAB, 4))
    assert torch.isnan(f).all()
    assert torch.equal(net.featurizer.feature_code(f), torch.zeros(1, 4))
    with pytest.raises(ValueError, match="context must be one of cls, mean, none, got 'global'"):
        ModelConfig(context="global")
    with pytest.raises(ValueError, match="hidden_dim must be a positive int, got 0"):
        ModelConfig(hidden_dim=0)
    with pytest.raises(ValueError, match="shape feature must have length 4, got 3"):
        objects_to_arrays([SceneObject(0, "chair", o.box, np.zeros(3), None)], VOCAB, 4)
    with pytest.raises(ValueError, match="num_layers must be >= 1, got 0"):
        SceneGraphEncoder(15, 8, 0)


def test_norm_stats_round_trip():
    from inc3d.datasets.fake import fake_scenes

    st = NormStats.from_scenes(fake_scenes(3, 0, 5, feature_dim=4), 4)
    back = NormStats.from_dict(st.to_dict())
    np.testing.assert_allclose(back.centre_std, st.centre_std)
    assert back.feature_dim == 4
    assert math.isfinite(float(st.log_size_mean.sum()))


def test_yaw_bins_wrap_and_round_trip():
    from inc3d.nn import BoxDecoder
    from inc3d.nn.features import wrap_tensor

    dec = BoxDecoder(8, 4, yaw_bins=24)
    yaw = torch.tensor([0.0, math.pi / 2, -math.pi / 2, -math.pi + 1e-4, math.pi - 1e-4, 0.1])
    bins = dec.bin_of(yaw)
    assert bins.tolist()[:5] == [0, 6, 18, 12, 12]
    # a residual that points at the true yaw recovers it through its bin, modulo 2 pi
    width = 2 * math.pi / 24
    off = wrap_tensor(yaw - dec.bin_centres[bins])
    res = torch.zeros(6, 24)
    res[torch.arange(6), bins] = torch.atanh(off / (0.5 * width))
    back = dec.yaw_from_bins(torch.zeros(6, 24), res, bins)
    torch.testing.assert_close(wrap_tensor(back - yaw), torch.zeros(6), atol=1e-5, rtol=0)
