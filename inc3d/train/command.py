"""``inc3d train``: train one method on SG-FRONT split files + an asset database directory."""

from __future__ import annotations

import argparse

from inc3d.train.augment import InputNoiseConfig
from inc3d.train.curriculum import CurriculumConfig
from inc3d.train.losses import LossWeights
from inc3d.nn import ModelConfig
from inc3d.train.trainer import TrainConfig, train_from_config


def register(subparsers) -> None:
    from inc3d.methods import METHODS

    trainable = [n for n, s in METHODS.items() if s.trainable]
    p = subparsers.add_parser("train", help="train Incremental3D or a baseline on SG-FRONT files",
                              description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="directory with {relationships,obj_boxes}_{C}_{split}.json and assets/")
    p.add_argument("--category", default="all", help="room category (bedroom, livingroom, diningroom, all)")
    p.add_argument("--method", default="incremental3d", choices=trainable, help="method to train")
    p.add_argument("--epochs", type=int, default=TrainConfig.epochs, help="passes over the training rooms")
    p.add_argument("--seed", type=int, default=0, help="seed of weights, batches and input noise")
    p.add_argument("--out", default="checkpoints", help="checkpoint directory")
    p.add_argument("--lr", type=float, default=TrainConfig.lr, help="Adam learning rate")
    p.add_argument("--batch-size", type=int, default=TrainConfig.batch_size, help="sequences per batch")
    p.add_argument("--weight-decay", type=float, default=TrainConfig.weight_decay,
                   help="AdamW decoupled weight decay (0: Adam)")
    p.add_argument("--yaw-ce", type=float, default=LossWeights.yaw_ce, help="weight of the yaw-bin cross-entropy")
    p.add_argument("--retrieval", type=float, default=LossWeights.retrieval,
                   help="weight of the retrieval cross-entropy over the class's assets (0: the paper's loss)")
    p.add_argument("--retrieval-tau", type=float, default=LossWeights.retrieval_tau,
                   help="its temperature (squared shape-feature units)")
    p.add_argument("--hidden", type=int, default=ModelConfig.hidden_dim, help="hidden width H")
    p.add_argument("--layers", type=int, default=ModelConfig.num_layers, help="triplet GCN layers")
    p.add_argument("--absolute", action="store_true", help="decoders predict absolute boxes, not corrections")
    p.add_argument("--relation-pool", choices=["on", "edges", "off"], default="on",
                   help="relation pooling (docs/model.md): over edges and same-class nodes of an update, edges only, or off")
    p.add_argument("--noise-scale", type=float, default=1.0,
                   help="multiply the default input noise (0: the paper's autoencoder)")
    p.add_argument("--perceived", default="",
                   help="train on the robot's perceived sequences in this directory (teleop-sim perceive) "
                        "instead of augmented ground truth; the checkpoint is then for that robot")
    p.add_argument("--perceived-jitter", type=float, default=0.0,
                   help="with --perceived: extra input noise, this times the default noise, drawn each epoch (0: none)")
    p.add_argument("--ramp", type=float, default=CurriculumConfig.ramp_fraction,
                   help="curriculum: fraction of epochs until all steps are used")
    p.add_argument("--max-rooms", type=int, default=0, help="use at most this many training rooms (0: all)")
    p.add_argument("--max-val-rooms", type=int, default=0, help="validate on at most this many rooms (0: all)")
    p.add_argument("--max-minutes", type=float, default=0.0, help="stop after this wall time (0: no limit)")
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from inc3d.errors import InputError, bad_input, check_input_path, check_output_dir

    base = InputNoiseConfig()
    s = args.noise_scale
    if not s >= 0 or s == float("inf"):
        raise InputError(f"--noise-scale must be >= 0, got {s}")
    with bad_input():
        cfg = _config(args, base, s)
    check_input_path(cfg.data, "--data directory", kind="dir")
    if cfg.perceived:
        check_input_path(cfg.perceived, "--perceived directory", kind="dir")
    check_output_dir(cfg.out, "--out checkpoint directory")
    path = train_from_config(cfg)
    print(f"wrote {path}")
    return 0


def _config(args: argparse.Namespace, base: InputNoiseConfig, s: float) -> TrainConfig:
    noise = base.scaled(s)
    return TrainConfig(
        data=args.data, category=args.category, method=args.method, epochs=args.epochs, seed=args.seed,
        out=args.out, lr=args.lr, batch_size=args.batch_size, weight_decay=args.weight_decay,
        model=ModelConfig(hidden_dim=args.hidden, num_layers=args.layers, residual=not args.absolute,
                          relation_pool=args.relation_pool != "off", pool_same_class=args.relation_pool == "on"),
        loss=LossWeights(yaw_ce=args.yaw_ce, retrieval=args.retrieval, retrieval_tau=args.retrieval_tau), noise=noise, curriculum=CurriculumConfig(ramp_fraction=args.ramp), max_train_rooms=args.max_rooms, max_val_rooms=args.max_val_rooms,
        perceived=args.perceived, perceived_jitter=args.perceived_jitter,
        max_minutes=args.max_minutes, num_threads=args.threads, progress=not args.no_progress,
    )
