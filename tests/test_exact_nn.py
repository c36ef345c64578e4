"""Exact tests of the GCN, the incremental encoder and the decoder heads: a loop reference with
passive nodes and repeated edges, an incremental step with CLS and cached neighbours against a
hand-built full pass, batched scenes against one-by-one, and decoder outputs from set weights."""

import math

import numpy as np
import pytest
import torch

from inc3d.graph import Box, Relation, SceneObject
from inc3d.nn import (GraphPart, ModelConfig, NormStats, SceneGraphNet, TripletGCNConv, build_local_graph,
                      objects_to_arrays)
from inc3d.vocab import DEFAULT_VOCABULARY as VOCAB

FEAT = 4


def _loop_layer(layer, x, e, edge_index, num_active):
    """Per-edge loop of one triplet GCN layer: mean over each active node's incident relations."""
    h, de = layer.hidden_dim, layer.edge_dim
    sums = [torch.zeros(h) for _ in range(num_active)]
    counts = [0] * num_active
    new_e = []
    for k in range(edge_index.shape[1]):
        s, o = int(edge_index[0, k]), int(edge_index[1, k])
        t = layer.g1(torch.cat([x[s], e[k], x[o]])[None])[0]
        if s < num_active:
            sums[s] = sums[s] + t[:h]
            counts[s] += 1
        if o < num_active:
            sums[o] = sums[o] + t[h + de:]
            counts[o] += 1
        new_e.append(e[k] + t[h:h + de])
    rho = torch.stack([sums[i] / counts[i] if counts[i] else torch.zeros(h) for i in range(num_active)])
    return x[:num_active] + layer.g2(rho), torch.stack(new_e)


def test_triplet_layer_mean_over_incident_relations_with_passive_nodes():
    torch.manual_seed(3)
    layer = TripletGCNConv(5, 3, 6)
    x, e = torch.randn(7, 5), torch.randn(9, 3)
    # node 0: 4 incident (one repeated pair, one as object), node 2: isolated, rows 5-6 passive
    edge_index = torch.tensor([[0, 0, 3, 1, 5, 0, 4, 6, 3], [1, 1, 0, 4, 0, 6, 3, 5, 4]])
    with torch.no_grad():
        for active in (7, 5, 3):
            got_x, got_e = layer(x, e, edge_index, num_active=active)
            ref_x, ref_e = _loop_layer(layer, x, e, edge_index, active)
            torch.testing.assert_close(got_x, ref_x, atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(got_e, ref_e, atol=1e-5, rtol=1e-5)
        # an isolated node gets rho = 0, exactly
        torch.testing.assert_close(layer(x, e, edge_index)[0][2], x[2] + layer.g2(torch.zeros(1, 6))[0])


def _obj(i, cls, x, y, yaw=0.2):
    return SceneObject(i, cls, Box([x, y, 0.4], [0.5 + 0.1 * (i % 3), 0.6, 0.8], yaw),
                       np.linspace(-0.5, 0.5, FEAT) * (i % 5), None)


def _net(layers=2, seed=2):
    torch.manual_seed(seed)
    net = SceneGraphNet(ModelConfig(hidden_dim=12, class_dim=4, num_layers=layers, context="cls", relation_pool=False), VOCAB, FEAT,
                        NormStats.identity(FEAT)).eval()
    with torch.no_grad():  # make the CLS embedding clearly non-zero
        net.encoder.cls_init.copy_(torch.linspace(-1, 1, 12))
    return net


def _inputs(objs):
    return [torch.from_numpy(a) for a in objects_to_arrays(objs, VOCAB, FEAT)]


def _random_cache(ids, layers, seed):
    g = torch.Generator().manual_seed(seed)
    return {i: torch.randn(layers + 1, 12, generator=g) for i in ids}


def test_incremental_step_equals_a_hand_built_pass_with_cached_neighbours():
    """Two layers, CLS context, new nodes 31 and 8 linked to cached old nodes 120 and 5 (and one
    edge between two old nodes, which must be ignored). The reference orders its rows
    [old..., CLS, new...] and feeds the old rows their cached state of each layer."""
    net = _net()
    L = net.encoder.num_layers
    cache = _random_cache([120, 5, 77], L, seed=9)
    new = [_obj(31, "table", 1.0, 2.0), _obj(8, "chair", 1.5, 2.2)]
    rels = [Relation(31, 3, 120), Relation(5, 7, 8), Relation(8, 0, 31), Relation(120, 2, 5)]
    cls_in = torch.randn(1, 12, generator=torch.Generator().manual_seed(4))
    c, b, f = _inputs(new)
    with torch.no_grad():
        g = build_local_graph([GraphPart([31, 8], rels, cache)], net.encoder.cls_predicate, use_cls=True)
        states, eg, cls_out = net.encode(g, c, b, f, cls_in)

        # reference layout: 0 = old 120, 1 = old 5, 2 = CLS, 3 = new 31, 4 = new 8
        row = {120: 0, 5: 1, 31: 3, 8: 4}
        cp = net.encoder.cls_predicate
        pairs = [(row[31], 3, row[120]), (row[5], 7, row[8]), (row[8], 0, row[31])]
        for v in (3, 4, 0, 1):  # CLS joined both ways to every new and every linked old node
            pairs += [(v, cp, 2), (2, cp, v)]
        ei = torch.tensor([[p[0] for p in pairs], [p[2] for p in pairs]])
        e = net.encoder.pred_emb(torch.tensor([p[1] for p in pairs]))
        act = torch.cat([cls_in, net.featurizer(c, b, f)])  # rows 2, 3, 4
        ref_states = [act[1:]]
        for l, layer in enumerate(net.encoder.layers):
            x = torch.cat([cache[120][l][None], cache[5][l][None], act])
            out, e = layer(x, e, ei)
            act = out[2:]
            ref_states.append(act[1:])
    torch.testing.assert_close(states, torch.stack(ref_states, dim=1), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(cls_out[0], act[0], atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(eg, act[0].expand(2, -1), atol=1e-5, rtol=1e-5)


def test_batched_scenes_equal_one_by_one():
    net = _net(seed=5)
    L = net.encoder.num_layers
    parts = [([31, 8], [Relation(31, 3, 120), Relation(8, 0, 31)], _random_cache([120, 6], L, 1),
              [_obj(31, "table", 1.0, 2.0), _obj(8, "chair", 1.5, 2.2)]),
             ([400], [Relation(6, 1, 400)], _random_cache([6, 120], L, 2), [_obj(400, "sofa", 3.0, 0.5)]),
             ([2, 9, 13], [Relation(9, 4, 2), Relation(13, 5, 120), Relation(2, 6, 13)], _random_cache([120], L, 3),
              [_obj(2, "lamp", 0.2, 0.1), _obj(9, "chair", 0.4, 0.3), _obj(13, "table", 0.9, 0.2)])]
    cls_in = torch.randn(3, 12, generator=torch.Generator().manual_seed(8))
    cp = net.encoder.cls_predicate
    with torch.no_grad():
        one = []
        for k, (ids, rels, cache, objs) in enumerate(parts):
            g = build_local_graph([GraphPart(ids, rels, cache)], cp, use_cls=True)
            one.append(net.encode(g, *_inputs(objs), cls_in[k:k + 1]))
        g = build_local_graph([GraphPart(ids, rels, cache) for ids, rels, cache, _ in parts], cp, use_cls=True)
        allobjs = [o for *_, objs in parts for o in objs]
        states, eg, cls_out = net.encode(g, *_inputs(allobjs), cls_in)
    torch.testing.assert_close(states, torch.cat([s for s, _, _ in one]), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(eg, torch.cat([e for _, e, _ in one]), atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(cls_out, torch.cat([c for _, _, c in one]), atol=1e-5, rtol=1e-5)
    # the same old id (120) in two scenes' caches is two different rows
    assert sorted(g.old_keys) == [(0, 120), (1, 6), (2, 120)]


def _decoder_net(yaw_bins):
    torch.manual_seed(0)
    return SceneGraphNet(ModelConfig(hidden_dim=8, class_dim=4, num_layers=1, yaw_bins=yaw_bins, relation_pool=False), VOCAB, FEAT,
                         NormStats.identity(FEAT)).eval()


def _set_output(head, bias):
    with torch.no_grad():
        head[-1].weight.zero_()
        head[-1].bias.copy_(torch.tensor(bias, dtype=torch.float32))


def test_box_decoder_residual_corrections_from_set_outputs():
    net = _decoder_net(yaw_bins=0)
    dec = net.box_decoder
    _set_output(dec.net, [1.0, -2.0, 0.5, 2.0, -1.0, 0.5])
    _set_output(dec.local_net, [0.0] * 6)
    _set_output(dec.yaw_net, [0.2, 0.5])
    objs = [_obj(14, "chair", 1.0, 2.0, yaw=0.3), _obj(3, "table", -1.0, 0.5, yaw=-2.0)]
    c, b, f = _inputs(objs)
    with torch.no_grad():
        boxes, _ = net.decode(torch.randn(2, 8), torch.randn(2, 8), c, b, f)
    exp_centre = b[:, :3] + 0.1 * torch.tensor([1.0, -2.0, 0.5])
    exp_size = b[:, 3:6] * torch.exp(0.1 * torch.tensor([2.0, -1.0, 0.5]))
    exp_yaw = b[:, 6] + math.atan2(0.5, 1.2)
    torch.testing.assert_close(boxes[:, :3], exp_centre, atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(boxes[:, 3:6], exp_size, atol=1e-6, rtol=1e-6)
    torch.testing.assert_close(boxes[:, 6], exp_yaw, atol=1e-6, rtol=1e-6)


def test_box_decoder_yaw_from_the_most_likely_bin():
    net = _decoder_net(yaw_bins=24)
    dec = net.box_decoder
    logits = [0.0] * 24
    logits[5], logits[17] = 3.0, -3.0
    res = [0.0] * 24
    res[5] = math.atanh(0.5)  # half of the half-width: +3.75 degrees
    _set_output(dec.yaw_net, logits + res)
    c, b, f = _inputs([_obj(14, "chair", 1.0, 2.0, yaw=1.0)])
    with torch.no_grad():
        boxes, _ = net.decode(torch.randn(1, 8), torch.randn(1, 8), c, b, f)
    assert float(boxes[0, 6]) == pytest.approx(math.radians(5 * 15 + 3.75), abs=1e-5)


def test_shape_decoder_residual_from_set_outputs_and_layout_detached():
    net = _decoder_net(yaw_bins=0)
    _set_output(net.shape_decoder.net, [0.5, -1.0, 0.25, 2.0])
    _set_output(net.shape_decoder.local_net, [0.1, 0.1, 0.1, 0.1])
    objs = [_obj(14, "chair", 1.0, 2.0), _obj(3, "table", -1.0, 0.5)]
    c, b, f = _inputs(objs)
    with torch.no_grad():
        _, feats = net.decode(torch.randn(2, 8), torch.randn(2, 8), c, b, f)
    # identity stats: f = f_in + d (net + local_net)
    torch.testing.assert_close(feats, f + torch.tensor([0.6, -0.9, 0.35, 2.1]), atol=1e-6, rtol=1e-6)
    # the shape loss does not move the layout head
    net2 = _decoder_net(yaw_bins=0)
    net2.train()
    with torch.no_grad():  # residual heads start at zero; make the shape head read its inputs
        for head in (net2.shape_decoder.net, net2.shape_decoder.local_net, net2.box_decoder.net):
            head[-1].weight.normal_(0.0, 0.5)
    h, eg = torch.randn(2, 8), torch.randn(2, 8)
    boxes, feats = net2.decode(h, eg, c, b, f)
    feats.sum().backward()
    assert all(p.grad is None or float(p.grad.abs().sum()) == 0.0 for p in net2.box_decoder.parameters())
    assert any(p.grad is not None and float(p.grad.abs().sum()) > 0 for p in net2.shape_decoder.parameters())


def test_mean_context_is_the_mean_of_each_scenes_new_nodes():
    torch.manual_seed(4)
    net = SceneGraphNet(ModelConfig(hidden_dim=12, class_dim=4, num_layers=2, context="mean", relation_pool=False), VOCAB, FEAT,
                        NormStats.identity(FEAT)).eval()
    parts = [GraphPart([31, 8, 2], [Relation(31, 3, 8)]), GraphPart([400], []), GraphPart([5, 6], [Relation(6, 1, 5)])]
    objs = [_obj(31, "table", 1.0, 2.0), _obj(8, "chair", 1.5, 2.2), _obj(2, "lamp", 0.0, 0.0),
            _obj(400, "sofa", 3.0, 0.5), _obj(5, "chair", 0.4, 0.3), _obj(6, "table", 0.9, 0.2)]
    with torch.no_grad():
        g = build_local_graph(parts, net.encoder.cls_predicate, use_cls=False)
        states, eg, _ = net.encode(g, *_inputs(objs), None)
    h = states[:, -1]
    expected = torch.stack([h[0:3].mean(0)] * 3 + [h[3]] + [h[4:6].mean(0)] * 2)
    torch.testing.assert_close(eg, expected, atol=1e-6, rtol=1e-6)
