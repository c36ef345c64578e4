"""Retrieval-aware shape loss: cross-entropy over the assets of the object's class.

The placed asset is ``AssetDatabase.retrieve(cls, f_pred)``, the nearest asset of the class by L2.
An L1 loss on ``f_pred`` pulls the prediction towards a class-mean-like code, which can cross the
nearest-neighbour boundary to a wrong asset although the L1 error falls. This term trains the
retrieval itself: for a node of class c with ground-truth asset k among the K_c assets of c,

    logits_j = -||f_pred - a_{c,j}||^2 / tau,      L_retr = -log softmax(logits)_k

(mean over nodes with a known asset; 0 when there is none). ``tau`` is in squared feature units;
the default 0.1 is of the order of the squared distance between neighbouring assets of a class
in the synthetic database (0.06-0.66 for D = 74, mean over classes ~0.2), so the softmax is soft:
a prediction halfway between two assets has a logit gap of ~1-7, and the gradient does not vanish
once the right asset is nearest (a margin keeps being pushed for). Measured against tau = 0.02 in
docs/model.md. The loss is lowest when ``f_pred`` is at the true asset's feature (or beyond it,
away from the others), which is what the retrieval needs.

It is added to the paper's ``5 L_layout + 1 L_shape`` with weight ``LossWeights.retrieval``
(default 0.2; 0 gives the paper's loss); see docs/model.md for the measurement.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch

from inc3d.vocab import Vocabulary


class AssetTable:
    """The asset features of every class of a vocabulary, padded to one tensor.

    Args:
        assets: an :class:`inc3d.assets.AssetDatabase`.
        vocab: the class vocabulary (row c = ``vocab.class_index(cls)``).

    Attributes:
        features: (C, K, D) float32, K = most assets of one class; padding rows are 0.
        mask: (C, K) bool, True where a real asset is.
        ids: per class index, the list of its asset ids (the order of ``features``).
    """

    def __init__(self, assets, vocab: Vocabulary):
        classes = list(vocab.classes)
        self.ids: list[list[str]] = [[r.asset_id for r in assets.by_class(c)] for c in classes]
        k = max((len(v) for v in self.ids), default=0)
        d = assets.feature_dim
        feats = np.zeros((len(classes), max(k, 1), d), dtype=np.float32)
        mask = np.zeros((len(classes), max(k, 1)), dtype=bool)
        for ci, c in enumerate(classes):
            for j, r in enumerate(assets.by_class(c)):
                feats[ci, j] = r.feature
                mask[ci, j] = True
        self.features = torch.from_numpy(feats)
        self.mask = torch.from_numpy(mask)
        self._index = {(ci, a): j for ci, ids in enumerate(self.ids) for j, a in enumerate(ids)}

    @property
    def feature_dim(self) -> int:
        return int(self.features.shape[2])

    def targets(self, classes: Sequence[int], asset_ids: Sequence[str | None]) -> torch.Tensor:
        """(n,) long index of each object's asset within its class (-1: unknown or not in the db)."""
        if len(classes) != len(asset_ids):
            raise ValueError(f"need one asset id per class, got {len(asset_ids)} ids for {len(classes)} classes")
        return torch.tensor([self._index.get((int(c), a), -1) if a is not None else -1
                             for c, a in zip(classes, asset_ids)], dtype=torch.long)


def retrieval_loss(pred: torch.Tensor, classes: torch.Tensor, targets: torch.Tensor, table: AssetTable,
                   tau: float) -> torch.Tensor:
    """Mean cross-entropy of the true asset among its class's assets (see the module docstring).

    Args:
        pred: (n, D) predicted shape features.
        classes: (n,) long class indices.
        targets: (n,) long asset index within the class (-1 rows are ignored).
        table: the :class:`AssetTable`.
        tau: temperature in squared feature units (> 0).
    """
    if not tau > 0:
        raise ValueError(f"tau must be > 0, got {tau}")
    if pred.dim() != 2 or pred.shape[1] != table.feature_dim or classes.shape != (pred.shape[0],) \
            or targets.shape != (pred.shape[0],):
        raise ValueError(f"retrieval_loss: expected pred (n, {table.feature_dim}), classes (n,), targets (n,), "
                         f"got {tuple(pred.shape)}, {tuple(classes.shape)}, {tuple(targets.shape)}")
    valid = targets >= 0
    if not bool(valid.any()):
        return pred.sum() * 0.0
    p, c, t = pred[valid], classes[valid], targets[valid]
    cand = table.features[c]  # (m, K, D)
    logits = -((cand - p[:, None, :]) ** 2).sum(dim=2) / tau
    logits = logits.masked_fill(~table.mask[c], float("-inf"))
    return torch.nn.functional.cross_entropy(logits, t)
