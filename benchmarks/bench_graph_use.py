"""Does a learned network use the scene graph's relations? (issue 10)

Trains a small model (or loads ``--checkpoint``), then plays val/test rooms of ``--data`` step by
step (the rooms' incremental sequences, inputs perturbed with the default robot noise of
:mod:`inc3d.train.augment`, seed ``--seed``) and prints, for the objects that have an identical
sibling in their room (same class and asset) and for those that have none:

- E_size / E_pos (cm, L2 per object, as in ``inc3d.train.losses.box_errors``) of the model, of
  the model with every edge removed at test time, and of the passthrough (the noisy input);
- the sibling-mean reference: each sibling's size replaced by the mean of the noisy input sizes of
  its set of identical siblings (with independent 5 % size noise this gains ~1/sqrt(k));
- the mean absolute change of the predicted sizes (mm, per axis) when the edges are removed;
- the mean absolute size correction of the decoder's graph path and of its node-local path
  (log-size units of the Box head's output, before ``size_step``), to see which one acts.

Only networks with context ``cls`` or ``none`` (Incremental3D, Baseline 2) are played here
(Baseline 1 re-encodes the whole graph). One torch thread. This is a benchmark, not a test.

    python benchmarks/bench_graph_use.py --data data/world_big --category diningroom \\
        --train-rooms 400 --epochs 8 --model relation_pool=true
    python benchmarks/bench_graph_use.py --data data/world_big --category bedroom \\
        --checkpoint teleop_sim/data/checkpoints/oracle/incremental3d-bedroom.pt
"""

from __future__ import annotations

import argparse
import collections
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from inc3d.graph import IncrementalUpdate  # noqa: E402


def _parse_model_opts(items):
    out = {}
    for it in items:
        if "=" not in it:
            raise SystemExit(f"--model expects key=value, got {it!r}")
        k, v = it.split("=", 1)
        low = v.lower()
        if low in ("true", "false"):
            out[k] = low == "true"
        else:
            try:
                out[k] = int(v)
            except ValueError:
                try:
                    out[k] = float(v)
                except ValueError:
                    out[k] = v
    return out


def train_model(args, assets):
    from inc3d.datasets.sgfront import load_split
    from inc3d.nn import ModelConfig
    from inc3d.train.losses import LossWeights
    from inc3d.train.trainer import TrainConfig, Trainer

    train = load_split(args.data, args.category, "train", assets)[:args.train_rooms]
    val = load_split(args.data, args.category, "val", assets)[:args.val_rooms]
    cfg = TrainConfig(category=args.category, method=args.method, epochs=args.epochs, seed=args.train_seed,
                      lr=3e-3, batch_size=8, model=ModelConfig(**_parse_model_opts(args.model)),
                      loss=LossWeights(retrieval=args.retrieval), progress=False)
    t0 = time.perf_counter()
    trainer = Trainer(cfg, train, val, assets.feature_dim, assets=assets if args.retrieval > 0 else None)
    net, hist = trainer.fit()
    secs = time.perf_counter() - t0
    print(f"trained {args.method} {args.category}: {len(train)} rooms, {args.epochs} epochs, {secs:.0f} s, "
          f"best epoch {trainer.best_epoch}, val E_pos {hist[trainer.best_epoch - 1]['val_pos_cm']:.2f} "
          f"E_size {hist[trainer.best_epoch - 1]['val_size_cm']:.2f}; "
          f"{sum(p.numel() for p in net.parameters())} parameters")
    if args.save:
        from inc3d.train.checkpoint import save_checkpoint

        save_checkpoint(args.save, net, args.method, args.category, trainer.stats, cfg.to_dict(), hist)
        print(f"wrote {args.save}")
    return net


class PathProbe:
    """Forward hooks on the Box head's graph path and node-local path: mean |size output|."""

    def __init__(self, net):
        self.sums = collections.Counter()
        self.n = 0
        net.box_decoder.net.register_forward_hook(self._hook("graph"))
        net.box_decoder.local_net.register_forward_hook(self._hook("local"))

    def _hook(self, name):
        def f(_m, _inp, out):
            self.sums[name] += float(out[:, 3:6].abs().sum())
            if name == "graph":
                self.n += out.shape[0] * 3
        return f


def play(net, seq: list[IncrementalUpdate], drop_edges: bool) -> dict[int, np.ndarray]:
    """Predicted (7,) box of every object, step by step (the prediction made when it was new)."""
    from inc3d.methods.incremental3d import forward_step

    cache: dict = {}
    cls_state = net.encoder.cls_init.detach().clone()[None] if net.uses_cls else None
    out = {}
    with torch.inference_mode():
        for u in seq:
            if not u.new_objects:
                continue
            rels = [] if drop_edges else u.new_relations
            states, cls_out, pb, _ = forward_step(net, u.new_objects, rels, cache, cls_state)
            if net.uses_cls:
                cls_state = cls_out
            for i, o in enumerate(u.new_objects):
                cache[o.id] = states[i]
                out[o.id] = pb[i]
    return out


def robot_relations(noisy_seq, scene, assets):
    """The updates with the edges the robot would send: the world's rules applied causally to the
    noisy estimates emitted so far (teleop_sim.perception.relations; the robot recognises assets
    for the style/material rules)."""
    import dataclasses

    from teleop_sim.perception.relations import causal_relations

    asset = {o.id: o.asset_id for o in scene.objects}
    emitted, out = [], []
    for u in noisy_seq:
        emitted += [dataclasses.replace(o, asset_id=asset[o.id]) for o in u.new_objects]
        rels = causal_relations(emitted, {o.id for o in u.new_objects}, assets)
        out.append(IncrementalUpdate(u.scene_id, u.step, list(u.new_objects), rels))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--category", default="diningroom")
    p.add_argument("--method", default="incremental3d", choices=["incremental3d", "incremental3d_nocurriculum",
                                                                 "baseline2"])
    p.add_argument("--checkpoint", help="load this checkpoint instead of training")
    p.add_argument("--train-rooms", type=int, default=400)
    p.add_argument("--val-rooms", type=int, default=50, help="validation rooms during training")
    p.add_argument("--epochs", type=int, default=8)
    p.add_argument("--retrieval", type=float, default=0.2)
    p.add_argument("--train-seed", type=int, default=0)
    p.add_argument("--model", nargs="*", default=[], help="ModelConfig overrides key=value")
    p.add_argument("--save", help="write the trained checkpoint here")
    p.add_argument("--split", default="test")
    p.add_argument("--rooms", type=int, default=200, help="evaluation rooms")
    p.add_argument("--seed", type=int, default=1234, help="seed of the evaluation input noise")
    p.add_argument("--relations", choices=["sequence", "robot"], default="sequence",
                   help="test-time edges: the sequence's (world rules on the truth, cluster filter) or the "
                        "robot's (teleop_sim's rules applied causally to the noisy estimates)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)

    from inc3d.assets import AssetDatabase
    from inc3d.datasets.sequences import build_sequence
    from inc3d.datasets.sgfront import load_split
    from inc3d.train.augment import InputNoiseConfig, perturb_sequence

    assets = AssetDatabase.load(Path(args.data) / "assets")
    if args.checkpoint:
        from inc3d.train.checkpoint import load_checkpoint

        net, _ = load_checkpoint(args.checkpoint)
    else:
        net = train_model(args, assets)
    net.eval()
    probe = PathProbe(net)

    scenes = load_split(args.data, args.category, args.split, assets)[:args.rooms]
    rng = np.random.default_rng(args.seed)
    rows = collections.defaultdict(list)  # key -> list of (sib, pos_cm, size_cm)
    dsize_mm = []
    t0 = time.perf_counter()
    for scene in scenes:
        truth_seq = build_sequence(scene)
        noisy_seq = perturb_sequence(truth_seq, InputNoiseConfig(), seed=int(rng.integers(2**31)))
        if args.relations == "robot":
            noisy_seq = robot_relations(noisy_seq, scene, assets)
        noisy = {o.id: o for u in noisy_seq for o in u.new_objects}
        groups = collections.defaultdict(list)
        for o in scene.objects:
            groups[(o.cls, o.asset_id)].append(o.id)
        gt = {o.id: o for o in scene.objects}
        pred = play(net, noisy_seq, False)
        pred0 = play(net, noisy_seq, True)
        for oid, o in gt.items():
            if oid not in pred:
                continue
            g = groups[(o.cls, o.asset_id)]
            sib = len(g) > 1 and o.asset_id is not None
            tc, ts = o.box.centre, o.box.size
            nin = noisy[oid].box
            ref = np.mean([noisy[j].box.size for j in g if j in noisy], axis=0) if sib else nin.size
            for key, c, s in (("model", pred[oid][:3], pred[oid][3:6]), ("no edges", pred0[oid][:3], pred0[oid][3:6]),
                              ("passthrough", nin.centre, nin.size), ("sibling-mean input", nin.centre, ref)):
                rows[key].append((sib, 100 * np.linalg.norm(c - tc), 100 * np.linalg.norm(s - ts)))
            dsize_mm.append((sib, 1000 * np.abs(pred[oid][3:6] - pred0[oid][3:6]).mean()))
    secs = time.perf_counter() - t0
    n_obj = len(rows["model"])
    n_sib = sum(r[0] for r in rows["model"])
    print(f"{args.category} {args.split} ({args.relations} edges): {len(scenes)} rooms, {n_obj} objects, {n_sib / n_obj:.0%} with an "
          f"identical sibling ({secs:.0f} s)")
    print(f"{'':22s} {'E_size sib':>10s} {'E_size none':>11s} {'E_pos sib':>9s} {'E_pos none':>10s} "
          f"{'E_size all':>10s} {'E_pos all':>9s}")
    for key in ("passthrough", "sibling-mean input", "model", "no edges"):
        a = np.array(rows[key], dtype=float)
        s, ns = a[a[:, 0] == 1], a[a[:, 0] == 0]
        print(f"{key:22s} {s[:, 2].mean():10.2f} {ns[:, 2].mean():11.2f} {s[:, 1].mean():9.2f} "
              f"{ns[:, 1].mean():10.2f} {a[:, 2].mean():10.2f} {a[:, 1].mean():9.3f}")
    d = np.array(dsize_mm)
    print(f"mean |size change| when edges are removed: {d[:, 1].mean():.3f} mm (siblings {d[d[:, 0] == 1, 1].mean():.3f}, "
          f"others {d[d[:, 0] == 0, 1].mean():.3f})")
    if probe.n:
        print(f"Box head size output, mean |.|: graph path {probe.sums['graph'] / probe.n:.4f}, "
              f"node-local path {probe.sums['local'] / probe.n:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
