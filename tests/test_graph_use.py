"""Graph ablations at test time (inc3d.methods.ablation) and the graph-use measurement
(teleop_sim.evaluate.graph_use): edges and context really removed, identical siblings grouped."""

import numpy as np
import pytest
import torch

from inc3d.graph import Box, IncrementalUpdate, PlacedObject, Relation, Scene, SceneObject
from inc3d.methods import FullRegenerationGenerator, IncrementalGenerator, PassthroughGenerator
from inc3d.methods.ablation import (FACTORIES, AblationNotApplicable, GraphAblation, applicable_modes,
                                    context_free_net, make_ablated)
from inc3d.methods.plugins import resolve_factory
from inc3d.nn import ModelConfig, NormStats, SceneGraphNet
from inc3d.vocab import DEFAULT_VOCABULARY as VOCAB
from teleop_sim.evaluate.graph_use import (SIBLING_MEAN, graph_use_table, markdown_tables, measure_session,
                                           object_rows, sibling_groups, sibling_mean_placements, sibling_table)
from teleop_sim.evaluate.session import Arrival, SessionData

D = 4


def _net(context, seed=0):
    """A small network with every weight drawn at random (an untrained one has zero residual heads,
    so its output would not depend on anything)."""
    torch.manual_seed(seed)
    net = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4, context=context), VOCAB, D, NormStats.identity(D))
    with torch.no_grad():
        for p in net.parameters():
            p.normal_(0.0, 0.3)
    return net.eval()


def _obj(i, cls, centre, size, asset=None, yaw=0.0):
    return SceneObject(i, cls, Box(centre, size, yaw), np.full(D, 0.1 * i, dtype=np.float32), asset)


def _updates():
    objs = [_obj(0, "double_bed", [0, 0, 0.3], [2.0, 1.6, 0.6]), _obj(1, "nightstand", [1.3, 0.9, 0.3], [0.5, 0.4, 0.6]),
            _obj(2, "nightstand", [1.3, -0.9, 0.3], [0.5, 0.4, 0.6]), _obj(3, "lamp", [1.3, 0.9, 0.8], [0.3, 0.3, 0.4]),
            _obj(4, "wardrobe", [-1.5, 1.5, 1.0], [1.2, 0.6, 2.0])]
    return [IncrementalUpdate("s", 0, objs[:2], [Relation(1, 0, 0)]),
            IncrementalUpdate("s", 1, objs[2:4], [Relation(2, 1, 0), Relation(3, 2, 1), Relation(3, 0, 2)]),
            IncrementalUpdate("s", 2, [], [Relation(2, 3, 1)]),  # relations only
            IncrementalUpdate("s", 3, objs[4:], [Relation(4, 4, 0)])]


def _play(gen, ups):
    gen.reset("s")
    for u in ups:
        if u.new_objects or u.new_relations:
            gen.apply(u)
    return {i: p.box.as_array() for i, p in gen.scene().items()}


class Recorder:
    """A fake method: places each received object where it was sent, and keeps what it saw."""

    name = "recorder"

    def __init__(self):
        self.seen = []
        self.reset()

    def reset(self, scene_id=None):
        self._placed = {}

    def apply(self, update):
        self.seen.append(update)
        placed = [PlacedObject(o.id, o.cls, o.box, None) for o in update.new_objects]
        self._placed.update({p.id: p for p in placed})
        return placed

    def scene(self):
        return dict(self._placed)


class EdgeCounter(Recorder):
    """Re-places every object 1 cm along +x per relation it took part in (provably uses the edges)."""

    def reset(self, scene_id=None):
        self._placed, self._objs, self._count = {}, {}, {}

    def apply(self, update):
        self.seen.append(update)
        for r in update.new_relations:
            for i in (r.subject, r.object):
                self._count[i] = self._count.get(i, 0) + 1
        self._objs.update({o.id: o for o in update.new_objects})
        for i, o in self._objs.items():
            self._placed[i] = PlacedObject(i, o.cls, Box(o.box.centre + [0.01 * self._count.get(i, 0), 0, 0],
                                                         o.box.size, o.box.yaw), None)
        return list(self._placed.values())


def test_no_edges_hands_over_no_relation_and_leaves_the_update_intact():
    ups = _updates()
    rec = Recorder()
    gen = GraphAblation(rec, "no_edges")
    for u in ups:
        gen.apply(u)
    assert [len(u.new_relations) for u in rec.seen] == [0, 0, 0]  # the relations-only update is not handed over
    assert [[o.id for o in u.new_objects] for u in rec.seen] == [[0, 1], [2, 3], [4]]
    assert gen.n_relations_dropped == 6 and len(ups[1].new_relations) == 3  # the caller's update unchanged
    assert sorted(gen.scene()) == [0, 1, 2, 3, 4]
    full = Recorder()
    GraphAblation(full, "full").apply(ups[1])
    assert len(full.seen[0].new_relations) == 3


def test_no_edges_changes_a_method_that_uses_the_edges():
    ups = _updates()
    full, ablated = _play(GraphAblation(EdgeCounter(), "full"), ups), _play(GraphAblation(EdgeCounter(), "no_edges"), ups)
    assert full[0][0] == pytest.approx(0.01 * 3) and ablated[0][0] == pytest.approx(0.0)  # bed: 3 relations
    # the networks: a random Incremental3D, Baseline 1 and Baseline 2 all move when the edges go
    for gen in (IncrementalGenerator(_net("cls")), FullRegenerationGenerator(_net("mean")),
                IncrementalGenerator(_net("none"))):
        a, b = _play(GraphAblation(gen, "full"), ups), _play(GraphAblation(gen, "no_edges"), ups)
        assert sorted(a) == sorted(b) == [0, 1, 2, 3, 4]
        assert max(np.abs(a[i] - b[i]).max() for i in a) > 1e-4


def test_no_context_runs_incremental3d_exactly_as_baseline2_runs_the_same_weights():
    ups = _updates()
    net = _net("cls")
    gen = IncrementalGenerator(net)
    ablated = GraphAblation(gen, "no_context")
    assert not ablated.inner.net.uses_cls and ablated.inner._cls is None
    assert net.config.context == "cls" and gen.net is net and net.uses_cls  # the wrapped one untouched
    assert ablated.inner.net.encoder is net.encoder  # same weights, nothing copied
    twin = SceneGraphNet(ModelConfig(hidden_dim=16, class_dim=4, context="none"), VOCAB, D, NormStats.identity(D))
    twin.load_state_dict(net.state_dict())
    got, want = _play(ablated, ups), _play(IncrementalGenerator(twin.eval()), ups)
    full = _play(GraphAblation(gen, "full"), ups)
    for i in want:
        np.testing.assert_allclose(got[i], want[i], atol=1e-6)
    assert max(np.abs(full[i] - got[i]).max() for i in got) > 1e-4  # the CLS context mattered


def test_no_context_of_baseline1_decodes_with_zero_context():
    from inc3d.nn import GraphPart, build_local_graph, objects_to_arrays

    ups = _updates()
    net = _net("mean")
    got = _play(GraphAblation(FullRegenerationGenerator(net), "no_context"), ups)
    full = _play(FullRegenerationGenerator(net), ups)
    objs = [o for u in ups for o in u.new_objects]
    rels = [r for u in ups for r in u.new_relations]
    c, b, f = (torch.from_numpy(a) for a in objects_to_arrays(objs, VOCAB, D))
    graph = build_local_graph([GraphPart([o.id for o in objs], rels, {})], net.encoder.cls_predicate, False)
    with torch.inference_mode():
        states, eg, _ = net.encode(graph, c, b, f, None)
        boxes, _ = net.decode(states[:, -1], torch.zeros_like(eg), c, b, f)
    for k, o in enumerate(objs):
        np.testing.assert_allclose(got[o.id][:6], boxes.numpy()[k][:6], atol=1e-5)
    assert max(np.abs(full[i] - got[i]).max() for i in got) > 1e-4
    assert net.config.context == "mean"


def test_context_free_view_and_inapplicable_ablations():
    net = _net("cls")
    view = context_free_net(net)
    assert view.config.context == "none" and net.config.context == "cls"
    assert view.featurizer is net.featurizer and next(view.parameters()) is next(net.parameters())
    with pytest.raises(AblationNotApplicable, match="no context .*E_g = 0 already"):
        GraphAblation(IncrementalGenerator(_net("none"), name="baseline2"), "no_context")
    with pytest.raises(AblationNotApplicable, match="no network"):
        GraphAblation(PassthroughGenerator(), "no_context")
    with pytest.raises(ValueError, match="unknown graph ablation 'no_cls'; expected one of: full, no_edges"):
        GraphAblation(Recorder(), "no_cls")
    assert applicable_modes("baseline2") == ["full", "no_edges", "no_graph"] and "no_context" in applicable_modes("baseline1")
    with pytest.raises(AblationNotApplicable, match="no network"):
        GraphAblation(PassthroughGenerator(), "no_graph")


def test_plugin_factories(tmp_path):
    assert "incremental3d__no_edges" in FACTORIES and "baseline1__no_context" in FACTORIES
    assert "baseline2__no_context" not in FACTORIES and "baseline2__no_edges" in FACTORIES
    assert resolve_factory("inc3d.methods.ablation:incremental3d__no_context") is FACTORIES["incremental3d__no_context"]
    from inc3d.train.checkpoint import CheckpointError, save_checkpoint
    with pytest.raises(CheckpointError, match="no checkpoint for method 'incremental3d'"):
        make_ablated("incremental3d", "no_edges", checkpoint_dir=tmp_path, category="bedroom")
    save_checkpoint(tmp_path / "baseline1-all.pt", _net("mean"), "baseline1", "all", NormStats.identity(D))
    gen = FACTORIES["baseline1__no_context"](checkpoint_dir=tmp_path, category="bedroom")
    assert isinstance(gen, GraphAblation) and gen.mode == "no_context" and gen.inner.net.config.context == "none"
    assert len(gen.apply(_updates()[0])) == 2


# -- identical siblings and the measurement ----------------------------------------------------------
def _room():
    """Four dining chairs of one set (one missed by the robot), one other chair, mirrored
    nightstands, a table with no asset id; the truth's sizes."""
    objs = [_obj(i, "dining_chair", [i, 0, 0.45], [0.5, 0.5, 0.9], "chair-a") for i in range(4)]
    objs += [_obj(4, "dining_chair", [4, 0, 0.45], [0.6, 0.6, 1.0], "chair-b"),
             _obj(5, "nightstand", [0, 2, 0.3], [0.5, 0.4, 0.6], "ns-a"),
             _obj(6, "nightstand", [2, 2, 0.3], [0.5, 0.4, 0.6], "ns-a", yaw=np.pi),
             _obj(7, "dining_table", [2, 1, 0.4], [1.6, 0.9, 0.8], None)]
    return Scene("room", "diningroom", objs, [])


def test_sibling_groups_on_a_hand_made_room():
    g = sibling_groups(_room())
    assert g == {0: 4, 1: 4, 2: 4, 3: 4, 4: 1, 5: 2, 6: 2, 7: 1}


def _rendered_session():
    """The robot numbers its own nodes (100 + truth id) and misses chair 3; a false node 99."""
    room = _room()
    est = {0: [0.6, 0.5, 0.9], 1: [0.4, 0.5, 0.9], 2: [0.5, 0.5, 0.9], 4: [0.6, 0.6, 1.0],
           5: [0.55, 0.4, 0.6], 6: [0.45, 0.4, 0.6], 7: [1.6, 0.9, 0.8]}
    by = room.object_by_id()
    nodes = [SceneObject(100 + i, by[i].cls, Box(by[i].box.centre + [0.1, 0, 0], s, by[i].box.yaw), None, None)
             for i, s in est.items()]
    nodes.append(SceneObject(99, "dining_chair", Box([9, 9, 0.4], [0.5, 0.5, 0.9], 0.0), None, None))
    ups = [IncrementalUpdate("room", 0, nodes[:4], [Relation(100, 0, 101)]),
           IncrementalUpdate("room", 1, nodes[4:], [Relation(105, 1, 106)])]
    diags = [{"node_id": n.id, "true_id": None if n.id == 99 else n.id - 100, "emit_time_ns": k}
             for k, n in enumerate(nodes)]
    return SessionData("room-log", room, [Arrival(u, 10 * k, 10 * k + 5, k) for k, u in enumerate(ups)],
                       config={"perception": {"mode": "rendered"}}, perception={"diagnostics": diags})


def test_rows_pair_through_the_diagnostics_and_the_sibling_mean_reference():
    s = _rendered_session()
    placed = {n: PlacedObject(n, o.cls, o.box, None) for a in s.arrivals for o in a.update.new_objects
              for n in [o.id]}
    rows = {r["object_id"]: r for r in object_rows(s, placed, "passthrough", "full")}
    assert sorted(rows) == [0, 1, 2, 4, 5, 6, 7]  # chair 3 missed; the false node is not scored
    assert rows[0]["node_id"] == 100 and rows[0]["has_sibling"] and not rows[4]["has_sibling"]
    assert rows[0]["e_pos_cm"] == pytest.approx(10.0) and rows[0]["e_size_cm"] == pytest.approx(10.0)
    ref = sibling_mean_placements(s, placed)
    np.testing.assert_allclose(ref[100].box.size, [0.5, 0.5, 0.9])  # mean of chairs 0, 1, 2 as sent
    np.testing.assert_allclose(ref[105].box.size, [0.5, 0.4, 0.6])
    np.testing.assert_allclose(ref[104].box.size, [0.6, 0.6, 1.0])  # no sibling: as sent
    np.testing.assert_allclose(ref[106].box.centre, placed[106].box.centre)
    assert ref[106].box.yaw == placed[106].box.yaw


def test_measure_session_and_tables():
    s = _rendered_session()
    nets = {"incremental3d": _net("cls"), "baseline2": _net("none", 1)}

    def build(m):
        if m == "passthrough":
            return PassthroughGenerator()
        return IncrementalGenerator(nets[m], name=m)

    rows, spent = measure_session(s, ["incremental3d", "baseline2"], build)
    import pandas as pd
    df = pd.DataFrame(rows)
    assert set(spent) == {"passthrough", "incremental3d", "baseline2"}
    assert sorted(set(zip(df["method"], df["mode"]))) == [
        ("baseline2", "full"), ("baseline2", "no_edges"), ("baseline2", "no_graph"), ("incremental3d", "full"),
        ("incremental3d", "no_context"), ("incremental3d", "no_edges"), ("incremental3d", "no_graph"),
        ("passthrough", "full"), (SIBLING_MEAN, "full")]
    assert (df.groupby(["method", "mode"]).size() == 7).all()
    t = graph_use_table(df).set_index(["method", "ablation"])
    assert t.loc[("Baseline 2 (local only)", "no context"), "objects"] == "n/a"
    row = t.loc[("Incremental3D", "no edges")]
    assert row["objects"] == 7 and row["|Δcentre| mm"] > 0.01 and row["changed %"] > 0
    full = df[(df["method"] == "incremental3d") & (df["mode"] == "full")]
    ab = df[(df["method"] == "incremental3d") & (df["mode"] == "no_edges")]
    assert row["ΔE_pos cm"] == pytest.approx(ab["e_pos_cm"].mean() - full["e_pos_cm"].mean())
    sib = sibling_table(df).set_index(["method", "group"])
    ps = sib.loc[("Passthrough (robot estimates)", "with sibling")]
    ref = sib.loc[("robot sizes averaged over identical siblings (truth grouping)", "with sibling")]
    assert ps["objects"] == 5 and ref["objects"] == 5  # chairs 0, 1, 2 and the two nightstands
    assert ps["E_size cm"] == pytest.approx((10 + 10 + 0 + 5 + 5) / 5) and ref["E_size cm"] == pytest.approx(0.0)
    assert sib.loc[("Passthrough (robot estimates)", "no sibling"), "objects"] == 2
    text = markdown_tables(df)
    assert "71.4 % of the robot's paired objects" in text and "| Incremental3D | no edges | 7 |" in text
    from teleop_sim.evaluate.graph_use import sibling_by_category
    cat = sibling_by_category(df).set_index(["category", "method"])
    (room,) = set(df["room_type"])
    row = cat.loc[(room, "Incremental3D")]
    assert row["objects"] == 5 and row["siblings %"] == pytest.approx(100 * 5 / 7)
    sib = df[(df["method"] == "incremental3d") & df["has_sibling"]]
    assert row["ΔE_size cm no graph"] == pytest.approx(sib[sib["mode"] == "no_graph"]["e_size_cm"].mean()
                                                        - sib[sib["mode"] == "full"]["e_size_cm"].mean())
    assert cat.loc[(room, "Passthrough (robot estimates)"), "E_size cm"] == pytest.approx(6.0)
    assert "per room category" in text


def test_no_graph_also_switches_off_the_same_class_pooling():
    """Two nightstands arrive in one update: with edges removed the relation pooling still pairs
    them (same class, same update); no_graph removes that too and runs exactly as the same weights
    with ``pool_same_class=False`` and no edges."""
    import dataclasses

    from inc3d.methods.ablation import pool_free_net

    net = _net("cls")
    assert net.config.relation_pool and net.config.pool_same_class
    objs = [_obj(1, "nightstand", [1.3, 0.9, 0.3], [0.5, 0.4, 0.6]), _obj(2, "nightstand", [1.3, -0.9, 0.3], [0.6, 0.5, 0.7]),
            _obj(0, "double_bed", [0, 0, 0.3], [2.0, 1.6, 0.6])]
    ups = [IncrementalUpdate("s", 0, objs, [Relation(1, 0, 0), Relation(2, 0, 0)])]
    no_edges = _play(GraphAblation(IncrementalGenerator(net, name="incremental3d"), "no_edges"), ups)
    no_graph = _play(GraphAblation(IncrementalGenerator(net, name="incremental3d"), "no_graph"), ups)
    view = pool_free_net(net)
    assert view.config.pool_same_class is False and net.config.pool_same_class is True
    assert next(view.parameters()) is next(net.parameters())
    bare = _play(IncrementalGenerator(view, name="incremental3d"),
                 [dataclasses.replace(ups[0], new_relations=[])])
    for i in (1, 2):
        np.testing.assert_allclose(no_graph[i], bare[i], atol=1e-6)
    assert max(np.abs(no_edges[i] - no_graph[i]).max() for i in (1, 2)) > 1e-4
