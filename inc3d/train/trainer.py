"""Training loop for the learned methods (Incremental3D, its ablation, Baseline 1, Baseline 2).

Data: SG-FRONT split files + an asset database directory (``DIR/assets``). Two sources of inputs:

- *augmented truth* (default, ``TrainConfig.perceived`` empty): each room becomes an incremental
  sequence (:func:`inc3d.datasets.sequences.build_sequence`); each epoch draws fresh robot-like
  inputs with :mod:`inc3d.train.augment` (targets are the ground truth). Checkpoints trained so are
  for the *oracle* robot (meta ``perception: "oracle"``).
- *perceived sequences* (``TrainConfig.perceived`` = a directory of
  :mod:`inc3d.datasets.perceived`): the updates a robot really sent for each training room,
  targets its true objects; nodes that stand for no object take no loss. The inputs are the same
  every epoch (one session per room) unless ``perceived_jitter`` > 0 scales extra augmentation
  noise on top. Checkpoints carry the manifest's perception mode (``perception: "rendered"``).

Regimes (from the method's :class:`inc3d.methods.MethodSpec`):

- ``incremental``: a batch of B sequences is run step by step, all B scenes in one disjoint local
  graph per step (:func:`inc3d.nn.build_local_graph`); each scene keeps its own cache and CLS.
  The loss is on the new nodes of each step. Cached old-node embeddings and the CLS state are
  detached between steps, so gradients flow only through the new nodes of the current step.
  The step counts follow :mod:`inc3d.train.curriculum`.
- ``full`` (Baseline 1): each sequence is cut at a random step and the accumulated graph is
  encoded at once (every node active), loss on all nodes.

Validation (each epoch) runs the validation rooms at their full step count with fixed input noise
(seed ``seed + 1``); the checkpoint keeps the weights of the epoch with the lowest validation loss.
"""

from __future__ import annotations

import copy
import csv
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import torch
from tqdm import tqdm

from inc3d.graph import IncrementalUpdate, Scene
from inc3d.nn import GraphPart, ModelConfig, NormStats, SceneGraphNet, build_local_graph, objects_to_arrays
from inc3d.train.augment import InputNoiseConfig, perturb_sequence
from inc3d.train.curriculum import CurriculumConfig, merge_steps, plan_epoch, step_cap
from inc3d.train.losses import LossWeights, binned_yaw_loss, box_errors, total_loss
from inc3d.train.retrieval import AssetTable, retrieval_loss
from inc3d.vocab import DEFAULT_VOCABULARY, Vocabulary


@dataclass
class TrainConfig:
    """One training run (`inc3d train`)."""

    data: str = ""  # directory with SG-FRONT split files and assets/
    category: str = "all"  # room category: bedroom, livingroom, diningroom or all
    method: str = "incremental3d"  # a trainable method of inc3d.methods.METHODS
    epochs: int = 30  # passes over the training rooms
    seed: int = 0  # seeds weights, batches and input noise
    out: str = "checkpoints"  # checkpoint directory ({method}-{category}.pt and .log.csv)
    lr: float = 1e-3  # Adam learning rate (the paper: 1e-4; see docs/model.md for the measurement)
    batch_size: int = 16  # sequences per batch
    weight_decay: float = 0.0  # decoupled weight decay (AdamW); 0 = plain Adam
    loss: LossWeights = field(default_factory=LossWeights)
    model: ModelConfig = field(default_factory=ModelConfig)  # its context is set from the method
    noise: InputNoiseConfig = field(default_factory=InputNoiseConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)  # enabled set from the method
    perceived: str = ""  # directory of perceived sequences (inc3d.datasets.perceived); "" = augmented truth
    perceived_jitter: float = 0.0  # with perceived inputs: scale of extra `noise` drawn on top each epoch (0: none)
    max_train_rooms: int = 0  # use at most this many training rooms (0: all; per category for "all" + perceived)
    max_val_rooms: int = 0  # validate on at most this many validation rooms (0: all)
    max_minutes: float = 0.0  # stop after the epoch that passes this wall time (0: no limit)
    num_threads: int = 1  # torch CPU threads
    progress: bool = True  # tqdm progress bar

    def __post_init__(self):
        if self.epochs < 1:
            raise ValueError(f"epochs must be >= 1, got {self.epochs}")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"lr must be a finite number > 0, got {self.lr}")
        if not (math.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise ValueError(f"weight_decay must be a finite number >= 0, got {self.weight_decay}")
        if not (math.isfinite(self.perceived_jitter) and self.perceived_jitter >= 0):
            raise ValueError(f"perceived_jitter must be a finite number >= 0, got {self.perceived_jitter}")
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")
        if self.max_train_rooms < 0 or self.max_val_rooms < 0 or self.max_minutes < 0 or self.num_threads < 1:
            raise ValueError(f"max_train_rooms and max_minutes must be >= 0 and num_threads >= 1, got "
                             f"{self.max_train_rooms}, {self.max_minutes}, {self.num_threads}")
        from inc3d.methods import method_spec

        spec = method_spec(self.method)
        if not spec.trainable:
            raise ValueError(f"method {self.method!r} has nothing to train")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class StepBatch:
    """One step of one scene, as tensors.

    Attributes: ids (n,), relations, classes (n,) long, boxes_in/boxes_gt (n, 7), feats_in/feats_gt (n, D),
    assets_gt (n,) long index of the true asset within its class in an :class:`AssetTable`
    (-1: unknown; all -1 without a table), keep (n,) bool: the node takes a loss (False for a
    perceived node that stands for no true object; None = all).
    """

    ids: list[int]
    relations: list
    classes: torch.Tensor
    boxes_in: torch.Tensor
    feats_in: torch.Tensor
    boxes_gt: torch.Tensor
    feats_gt: torch.Tensor
    assets_gt: torch.Tensor | None = None
    keep: torch.Tensor | None = None


def to_steps(noisy: Sequence[IncrementalUpdate], truth: Sequence[IncrementalUpdate], vocab: Vocabulary,
             feature_dim: int, table: AssetTable | None = None, ignore_ids: set[int] | frozenset = frozenset()
             ) -> list[StepBatch]:
    """Pair noisy inputs with ground truth, step by step (objects must be in the same order).

    With ``table`` each step carries the ground-truth asset indices (for the retrieval loss).
    Objects whose id is in ``ignore_ids`` take no loss (their ``keep`` is False).
    """
    out = []
    for u, g in zip(noisy, truth):
        if [o.id for o in u.new_objects] != [o.id for o in g.new_objects]:
            raise ValueError(f"scene {u.scene_id} step {u.step}: noisy and true objects differ")
        c, b, f = objects_to_arrays(u.new_objects, vocab, feature_dim)
        _, bg, fg = objects_to_arrays(g.new_objects, vocab, feature_dim)
        a = table.targets(c, [o.asset_id for o in g.new_objects]) if table is not None else \
            torch.full((len(c),), -1, dtype=torch.long)
        keep = torch.tensor([o.id not in ignore_ids for o in u.new_objects], dtype=torch.bool)
        out.append(StepBatch([o.id for o in u.new_objects], list(u.new_relations), torch.from_numpy(c),
                             torch.from_numpy(b), torch.from_numpy(f), torch.from_numpy(bg), torch.from_numpy(fg), a,
                             keep))
    return out


def forward_step(net: SceneGraphNet, steps: Sequence[StepBatch], caches: Sequence[dict],
                 cls_states: Sequence[torch.Tensor] | None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Encode and decode one step of several scenes at once (one disjoint local graph).

    Args:
        net: the network.
        steps: one :class:`StepBatch` per scene.
        caches: per scene, id -> (L+1, H) cached states of its old nodes (updated in place with
            the *detached* states of the new nodes).
        cls_states: per scene, its (H,) CLS state (ignored without CLS).

    Returns:
        predicted boxes (n, 7), predicted features (n, D), the new CLS states (c, H), which
        the caller detaches before the next step, and the Box head's yaw-bin outputs (a dict).
    """
    graph = build_local_graph([GraphPart(s.ids, s.relations, c) for s, c in zip(steps, caches)],
                              net.encoder.cls_predicate, net.uses_cls)
    classes = torch.cat([s.classes for s in steps])
    boxes_in = torch.cat([s.boxes_in for s in steps])
    feats_in = torch.cat([s.feats_in for s in steps])
    cls_in = torch.stack(list(cls_states)) if net.uses_cls else None
    states, eg, cls_out = net.encode(graph, classes, boxes_in, feats_in, cls_in)
    p_boxes, p_feats, aux = net.decode(states[:, -1], eg, classes, boxes_in, feats_in, return_aux=True)
    detached = states.detach()
    row = 0
    for s, cache in zip(steps, caches):
        for node in s.ids:
            cache[node] = detached[row]
            row += 1
    return p_boxes, p_feats, cls_out, aux


def run_batch(net: SceneGraphNet, seqs: Sequence[Sequence[StepBatch]], weights: LossWeights,
              collect_errors: bool = False, table: AssetTable | None = None) -> tuple[torch.Tensor, int, dict]:
    """Run B step sequences in parallel; return (node-weighted mean loss, #nodes, error sums).

    Each step encodes the new nodes of every scene that still has a step, in one local graph.
    Cache entries and CLS states are detached (no gradient into earlier steps). With
    ``weights.retrieval > 0`` the retrieval cross-entropy is added (needs ``table``). Nodes whose
    ``keep`` is False are encoded (they are part of the graph) but take no loss and no error.
    """
    if weights.retrieval > 0 and table is None:
        raise ValueError("the retrieval loss (weights.retrieval > 0) needs an AssetTable, got None")
    b = len(seqs)
    caches: list[dict[int, torch.Tensor]] = [dict() for _ in range(b)]
    cls_states = [net.encoder.cls_init for _ in range(b)]
    total = None
    nodes = 0
    sums = {"pos_cm": 0.0, "size_cm": 0.0, "ang_deg": 0.0, "layout": 0.0, "shape": 0.0, "retrieval": 0.0}
    for k in range(max((len(s) for s in seqs), default=0)):
        active = [i for i in range(b) if k < len(seqs[i]) and seqs[i][k].ids]
        if not active:
            continue
        steps = [seqs[i][k] for i in active]
        p_boxes, p_feats, cls_out, aux = forward_step(net, steps, [caches[i] for i in active],
                                                      [cls_states[i] for i in active])
        gt_boxes = torch.cat([s.boxes_gt for s in steps])
        gt_feats = torch.cat([s.feats_gt for s in steps])
        classes = torch.cat([s.classes for s in steps])
        assets_gt = torch.cat([s.assets_gt for s in steps])
        if any(s.keep is not None and not bool(s.keep.all()) for s in steps):
            keep = torch.cat([s.keep if s.keep is not None else torch.ones(len(s.ids), dtype=torch.bool)
                              for s in steps])
            p_boxes, p_feats, gt_boxes, gt_feats = p_boxes[keep], p_feats[keep], gt_boxes[keep], gt_feats[keep]
            classes, assets_gt = classes[keep], assets_gt[keep]
            aux = {k: v[keep] for k, v in aux.items()} if aux else aux
        if cls_out is not None and net.uses_cls:
            for j, i in enumerate(active):
                cls_states[i] = cls_out[j].detach()
        if gt_boxes.shape[0] == 0:
            continue
        yaw_term = binned_yaw_loss(net.box_decoder, aux, gt_boxes[:, 6], weights.yaw_ce) if aux else None
        loss, parts = total_loss(p_boxes, p_feats, gt_boxes, gt_feats, weights, yaw_term)
        if weights.retrieval > 0:
            retr = retrieval_loss(p_feats, classes, assets_gt, table, weights.retrieval_tau)
            loss = loss + weights.retrieval * retr
            sums["retrieval"] += float(retr.detach()) * gt_boxes.shape[0]
        n = gt_boxes.shape[0]
        total = loss * n if total is None else total + loss * n
        nodes += n
        sums["layout"] += parts["layout"] * n
        sums["shape"] += parts["shape"] * n
        if collect_errors:
            for key, v in box_errors(p_boxes.detach(), gt_boxes).items():
                sums[key] += float(v.sum())
    if total is None:
        return torch.zeros(()), 0, sums
    return total / nodes, nodes, sums


def _full_graph_sample(updates: Sequence[IncrementalUpdate], k: int) -> list[IncrementalUpdate]:
    """The accumulated graph after ``k`` steps as one update (Baseline 1 training)."""
    return merge_steps(list(updates[:k]), 1)


class Trainer:
    """Trains one method's network on in-memory scenes.

    Args:
        config: the run's :class:`TrainConfig` (``data`` and ``out`` are not used here).
        train_scenes, val_scenes: ground-truth rooms.
        feature_dim: shape-feature length D (from the asset database).
        vocab: class/predicate vocabulary.
        sequences: optional ready sequences per scene id (else built with ``build_sequence``).
        log_path: CSV file rewritten after every epoch with the loss log (None: no file).
        assets: the :class:`inc3d.assets.AssetDatabase` (needed by the retrieval loss,
            ``config.loss.retrieval > 0``; the scenes' objects carry their ``asset_id``).
        pairs: perceived inputs, scene id -> :class:`inc3d.datasets.perceived.TrainingPair`
            (:func:`inc3d.datasets.perceived.training_pairs`). With pairs, every training and
            validation scene must have one; the robot's updates are the inputs (plus
            ``config.perceived_jitter`` times ``config.noise`` on training inputs), the pairs'
            targets the targets.
    """

    def __init__(self, config: TrainConfig, train_scenes: Sequence[Scene], val_scenes: Sequence[Scene],
                 feature_dim: int, vocab: Vocabulary = DEFAULT_VOCABULARY,
                 sequences: dict[str, list[IncrementalUpdate]] | None = None,
                 log_path: str | os.PathLike | None = None, assets=None, pairs: dict | None = None):
        from inc3d.methods import method_spec

        self.log_path = log_path

        if not train_scenes:
            raise ValueError("training needs at least one training room, got none")
        self.config, self.vocab, self.feature_dim = config, vocab, feature_dim
        self.table: AssetTable | None = None
        if config.loss.retrieval > 0:
            if assets is None:
                raise ValueError(f"loss.retrieval = {config.loss.retrieval} needs the asset database "
                                 f"(Trainer(..., assets=db)) or loss.retrieval = 0, got assets=None")
            if assets.feature_dim != feature_dim:
                raise ValueError(f"asset database features have length {assets.feature_dim}, "
                                 f"but feature_dim is {feature_dim}")
            self.table = AssetTable(assets, vocab)
        self.spec = method_spec(config.method)
        self.model_config = ModelConfig(**{**config.model.to_dict(), "context": self.spec.context})
        self.curriculum = CurriculumConfig(**{**config.curriculum.to_dict(), "enabled": self.spec.curriculum})
        self.stats = NormStats.from_scenes(train_scenes, feature_dim)
        # extra noise on perceived training inputs (None: the inputs as the robot sent them)
        self._jitter = config.noise.scaled(config.perceived_jitter) if config.perceived_jitter > 0 else None
        if pairs is not None:
            missing = [s.scene_id for s in list(train_scenes) + list(val_scenes) if s.scene_id not in pairs]
            if missing:
                raise ValueError(f"{len(missing)} scenes have no perceived sequence, e.g. {missing[:3]}")
            self.train_seqs = [pairs[s.scene_id].targets for s in train_scenes]
            self.val_seqs = [pairs[s.scene_id].targets for s in val_scenes]
            self.train_inputs = [pairs[s.scene_id].inputs for s in train_scenes]
            self.val_inputs = [pairs[s.scene_id].inputs for s in val_scenes]
            self.train_ignore = [pairs[s.scene_id].ignore_ids for s in train_scenes]
            self.val_ignore = [pairs[s.scene_id].ignore_ids for s in val_scenes]
        else:
            self.train_seqs = [self._sequence(s, sequences) for s in train_scenes]
            self.val_seqs = [self._sequence(s, sequences) for s in val_scenes]
            self.train_inputs = self.val_inputs = None
            self.train_ignore = [frozenset()] * len(self.train_seqs)
            self.val_ignore = [frozenset()] * len(self.val_seqs)
        torch.manual_seed(config.seed)
        self.net = SceneGraphNet(self.model_config, vocab, feature_dim, self.stats)
        if config.weight_decay:
            self.optim = torch.optim.AdamW(self.net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
        else:
            self.optim = torch.optim.Adam(self.net.parameters(), lr=config.lr)
        self.history: list[dict] = []

    @staticmethod
    def _sequence(scene: Scene, sequences) -> list[IncrementalUpdate]:
        if sequences is not None and scene.scene_id in sequences:
            return sequences[scene.scene_id]
        from inc3d.datasets.sequences import build_sequence

        return build_sequence(scene)

    def _epoch_batches(self, epoch: int) -> list[list[list[StepBatch]]]:
        cfg = self.config
        rng = np.random.default_rng([cfg.seed, epoch])
        lengths = [len(s) for s in self.train_seqs]
        batches = []
        for idx, n_steps in plan_epoch(lengths, epoch, cfg.epochs, cfg.batch_size, self.curriculum, rng):
            seqs = []
            for i in idx:
                truth = self.train_seqs[i]
                noisy = self._train_input(i, int(rng.integers(2**31)))
                if self.spec.regime == "full":
                    # a room the robot sent nothing for (perceived inputs) stays empty: no step, no loss
                    k = int(rng.integers(1, len(truth) + 1)) if truth else 0
                    truth, noisy = _full_graph_sample(truth, k), _full_graph_sample(noisy, k)
                else:
                    truth, noisy = merge_steps(truth, n_steps), merge_steps(noisy, n_steps)
                seqs.append(to_steps(noisy, truth, self.vocab, self.feature_dim, self.table, self.train_ignore[i]))
            batches.append(seqs)
        return batches

    def _train_input(self, i: int, seed: int) -> list[IncrementalUpdate]:
        """The inputs of training sequence ``i`` for one epoch (see the class docstring)."""
        if self.train_inputs is None:
            return perturb_sequence(self.train_seqs[i], self.config.noise, seed=seed)
        if self._jitter is not None:
            return perturb_sequence(self.train_inputs[i], self._jitter, seed=seed)
        return self.train_inputs[i]

    def _val_batches(self) -> list[list[list[StepBatch]]]:
        if not hasattr(self, "_val_cache"):
            rng = np.random.default_rng([self.config.seed + 1])
            seqs = []
            for i, truth in enumerate(self.val_seqs):
                noisy = perturb_sequence(truth, self.config.noise, seed=int(rng.integers(2**31))) \
                    if self.val_inputs is None else self.val_inputs[i]
                if self.spec.regime == "full":
                    truth, noisy = _full_graph_sample(truth, len(truth)), _full_graph_sample(noisy, len(noisy))
                seqs.append(to_steps(noisy, truth, self.vocab, self.feature_dim, self.table, self.val_ignore[i]))
            bs = self.config.batch_size
            self._val_cache = [seqs[i:i + bs] for i in range(0, len(seqs), bs)]
        return self._val_cache

    def validate(self) -> dict:
        """Validation loss and mean errors (cm, cm, deg) over all validation nodes."""
        self.net.eval()
        tot, nodes = 0.0, 0
        sums = {"layout": 0.0, "shape": 0.0, "retrieval": 0.0, "pos_cm": 0.0, "size_cm": 0.0, "ang_deg": 0.0}
        with torch.no_grad():
            for batch in self._val_batches():
                loss, n, s = run_batch(self.net, batch, self.config.loss, collect_errors=True, table=self.table)
                tot += float(loss) * n
                nodes += n
                for k in sums:
                    sums[k] += s[k]
        if nodes == 0:
            return {"val_loss": float("nan"), **{f"val_{k}": float("nan") for k in sums}}
        return {"val_loss": tot / nodes, **{f"val_{k}": v / nodes for k, v in sums.items()}}

    def fit(self) -> tuple[SceneGraphNet, list[dict]]:
        """Train for ``config.epochs`` (or until ``max_minutes``); returns the best-validation network."""
        cfg = self.config
        torch.set_num_threads(cfg.num_threads)
        start = time.perf_counter()
        best = (math.inf, copy.deepcopy(self.net.state_dict()), -1)
        for epoch in range(cfg.epochs):
            self.net.train()
            batches = self._epoch_batches(epoch)
            tot, nodes = 0.0, 0
            bar = tqdm(batches, desc=f"{cfg.method}-{cfg.category} epoch {epoch + 1}/{cfg.epochs}",
                       disable=not cfg.progress, leave=False)
            for batch in bar:
                loss, n, _ = run_batch(self.net, batch, cfg.loss, table=self.table)
                if n == 0:
                    continue
                self.optim.zero_grad()
                loss.backward()
                self.optim.step()
                tot += float(loss.detach()) * n
                nodes += n
                bar.set_postfix(loss=f"{tot / nodes:.4f}")
            max_len = max(len(s) for s in self.train_seqs)
            row = {"epoch": epoch + 1, "train_loss": tot / max(nodes, 1),
                   "max_steps": step_cap(epoch, cfg.epochs, max_len, self.curriculum) if self.curriculum.enabled
                   else -1}
            row.update(self.validate() if self.val_seqs else {"val_loss": row["train_loss"]})
            row["seconds"] = round(time.perf_counter() - start, 2)
            self.history.append(row)
            if self.log_path is not None:
                write_log(self.log_path, self.history)
            if cfg.progress:
                tqdm.write(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in row.items()))
            if row["val_loss"] < best[0]:
                best = (row["val_loss"], copy.deepcopy(self.net.state_dict()), epoch + 1)
            if cfg.max_minutes and time.perf_counter() - start > 60 * cfg.max_minutes:
                break
        self.net.load_state_dict(best[1])
        self.best_epoch = best[2]
        self.net.eval()
        return self.net, self.history


def write_log(path: str | os.PathLike, history: list[dict]) -> Path:
    """Write the per-epoch losses as CSV."""
    path = Path(path)
    keys: list[str] = []
    for row in history:
        keys += [k for k in row if k not in keys]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(history)
    return path


#: The categories an ``all`` model is trained on from perceived sequences (their union).
PERCEIVED_ALL_CATEGORIES = ("bedroom", "livingroom", "diningroom")


def _perceived_split(config: TrainConfig, assets, split: str, limit: int) -> tuple[list[Scene], dict, str, list[str]]:
    """The scenes of one split that have perceived sequences, their pairs, the perception mode and
    the problems met (damaged lines, rooms without a scene). ``all`` = the union of
    :data:`PERCEIVED_ALL_CATEGORIES`, ``limit`` rooms of each."""
    from inc3d.datasets.perceived import read_perceived, training_pairs
    from inc3d.datasets.sgfront import load_split

    cats = PERCEIVED_ALL_CATEGORIES if config.category == "all" else (config.category,)
    scenes, pairs, modes, problems = [], {}, set(), []
    for c in cats:
        sp = read_perceived(config.perceived, c, split)
        modes.add(sp.perception)
        truth = load_split(config.data, c, split, assets)
        got, probs = training_pairs(sp.rooms, truth)
        problems += sp.problems + probs
        chosen = [s for s in truth if s.scene_id in got]
        if limit:
            chosen = chosen[:limit]
        scenes += chosen
        pairs.update({s.scene_id: got[s.scene_id] for s in chosen})
    return scenes, pairs, "/".join(sorted(modes)), problems


def train_from_config(config: TrainConfig) -> Path:
    """Load ``config.data`` (and ``config.perceived``), train, and write ``{out}/{method}-{category}.pt``,
    ``.log.csv`` and ``.log.json``. The checkpoint's meta ``perception`` names the robot its inputs
    came from: ``oracle`` for augmented truth, the perceived sequences' mode (``rendered``) otherwise."""
    from inc3d.assets import AssetDatabase
    from inc3d.datasets.sgfront import load_split
    from inc3d.methods import checkpoint_path
    from inc3d.train.checkpoint import save_checkpoint

    data = Path(config.data)
    assets = AssetDatabase.load(data / "assets")
    pairs, problems = None, []
    if config.perceived:
        train, pairs, perception, problems = _perceived_split(config, assets, "train", config.max_train_rooms)
        val, val_pairs, val_mode, val_problems = _perceived_split(config, assets, "val", config.max_val_rooms)
        if val_mode != perception:
            raise ValueError(f"{config.perceived}: train sequences come from perception {perception!r}, "
                             f"val sequences from {val_mode!r}")
        pairs.update(val_pairs)
        problems += val_problems
        for p in problems[:20]:
            print(f"inc3d train: {p}")
    else:
        perception = "oracle"
        train = load_split(data, config.category, "train", assets)
        val = load_split(data, config.category, "val", assets)
        if config.max_train_rooms:
            train = train[:config.max_train_rooms]
        if config.max_val_rooms:
            val = val[:config.max_val_rooms]
    path = checkpoint_path(config.out, config.method, config.category)
    path.parent.mkdir(parents=True, exist_ok=True)
    trainer = Trainer(config, train, val, assets.feature_dim, log_path=path.with_suffix(".log.csv"), assets=assets,
                      pairs=pairs)
    net, history = trainer.fit()
    meta = {**config.to_dict(), "best_epoch": trainer.best_epoch, "train_rooms": len(train), "val_rooms": len(val),
            "perception": perception, "data_problems": len(problems)}
    save_checkpoint(path, net, config.method, config.category, trainer.stats, meta, history)
    write_log(path.with_suffix(".log.csv"), history)
    (path.with_suffix(".log.json")).write_text(json.dumps({"config": meta, "history": history}, indent=1))
    return path
