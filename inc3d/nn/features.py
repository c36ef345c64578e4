"""Node input features: class embedding + normalised box + normalised shape feature.

A node of the scene graph is ``(class, centre, size, yaw, shape feature)``. The network sees

    x_i = [ E_cls[class_i],  (centre_i - mu_c) / sigma_c,  (log size_i - mu_s) / sigma_s,
            cos yaw_i, sin yaw_i,  bottom_i, top_i,  (f_i - mu_f) / sigma_f ]

where the statistics ``mu, sigma`` are computed once on the training scenes
(:meth:`NormStats.from_scenes`) and stored in the model as buffers, so a checkpoint carries
them. Yaw enters as ``(cos, sin)`` so that it has no discontinuity at +-pi. Sizes are normalised
in log space (sizes are positive and their errors are relative). ``bottom = c_z - s_z / 2`` and
``top = c_z + s_z / 2`` (metres) make contact with the floor or a supporting object a linear
function of the input: without them the model did not learn to correct heights (docs/model.md).

A missing shape feature (``None``) is encoded as the feature mean (zeros after normalisation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
import torch
from torch import nn

from inc3d.graph import Scene, SceneObject
from inc3d.vocab import Vocabulary

#: Width of the box encoding: 3 centre + 3 log-size (normalised) + cos + sin + bottom + top (m).
BOX_CODE_DIM = 10
_MIN_STD = 1e-3


@dataclass
class NormStats:
    """Dataset statistics used to normalise node inputs.

    Attributes:
        centre_mean, centre_std: (3,) float, metres.
        log_size_mean, log_size_std: (3,) float, log of metres.
        feature_mean, feature_std: (D,) float, shape-feature units.
    """

    centre_mean: np.ndarray
    centre_std: np.ndarray
    log_size_mean: np.ndarray
    log_size_std: np.ndarray
    feature_mean: np.ndarray
    feature_std: np.ndarray

    def __post_init__(self):
        for name in ("centre_mean", "centre_std", "log_size_mean", "log_size_std"):
            v = np.asarray(getattr(self, name), dtype=np.float32).reshape(-1)
            if v.shape != (3,):
                raise ValueError(f"{name} must have shape (3,), got {v.shape}")
            setattr(self, name, v)
        self.feature_mean = np.asarray(self.feature_mean, dtype=np.float32).reshape(-1)
        self.feature_std = np.asarray(self.feature_std, dtype=np.float32).reshape(-1)
        if self.feature_mean.shape != self.feature_std.shape:
            raise ValueError(f"feature_mean and feature_std must match, got {self.feature_mean.shape} "
                             f"and {self.feature_std.shape}")
        for name in ("centre_std", "log_size_std", "feature_std"):
            setattr(self, name, np.maximum(getattr(self, name), _MIN_STD).astype(np.float32))

    @property
    def feature_dim(self) -> int:
        return int(self.feature_mean.shape[0])

    @classmethod
    def identity(cls, feature_dim: int) -> "NormStats":
        """Zero means and unit standard deviations (a model before it has seen data)."""
        return cls(np.zeros(3), np.ones(3), np.zeros(3), np.ones(3), np.zeros(feature_dim), np.ones(feature_dim))

    @classmethod
    def from_scenes(cls, scenes: Iterable[Scene], feature_dim: int) -> "NormStats":
        """Statistics over every object of ``scenes``; objects without a feature are skipped for f."""
        centres, log_sizes, feats = [], [], []
        for s in scenes:
            for o in s.objects:
                centres.append(o.box.centre)
                log_sizes.append(np.log(np.maximum(o.box.size, 1e-6)))
                if o.shape_feature is not None and o.shape_feature.shape[0] == feature_dim:
                    feats.append(o.shape_feature)
        if not centres:
            raise ValueError("NormStats.from_scenes needs at least one object, got none")
        c, ls = np.stack(centres), np.stack(log_sizes)
        f = np.stack(feats) if feats else np.zeros((1, feature_dim))
        return cls(c.mean(0), c.std(0), ls.mean(0), ls.std(0), f.mean(0), f.std(0) if len(feats) > 1 else
                   np.ones(feature_dim))

    def to_dict(self) -> dict:
        return {k: [float(x) for x in getattr(self, k)] for k in
                ("centre_mean", "centre_std", "log_size_mean", "log_size_std", "feature_mean", "feature_std")}

    @classmethod
    def from_dict(cls, d: dict) -> "NormStats":
        return cls(**{k: np.asarray(v) for k, v in d.items()})


def objects_to_arrays(objects: Sequence[SceneObject], vocab: Vocabulary, feature_dim: int
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw per-node arrays of a list of objects.

    Returns:
        classes: (n,) int64 class indices in ``vocab``;
        boxes: (n, 7) float32 ``cx, cy, cz, sx, sy, sz, yaw`` (metres, radians);
        features: (n, D) float32 shape features (NaN rows where the object has none).
    """
    n = len(objects)
    classes = np.empty(n, dtype=np.int64)
    boxes = np.empty((n, 7), dtype=np.float32)
    feats = np.full((n, feature_dim), np.nan, dtype=np.float32)
    for i, o in enumerate(objects):
        classes[i] = vocab.class_index(o.cls)
        boxes[i, :3] = o.box.centre
        boxes[i, 3:6] = o.box.size
        boxes[i, 6] = o.box.yaw
        if o.shape_feature is not None:
            if o.shape_feature.shape[0] != feature_dim:
                raise ValueError(f"object {o.id}: shape feature must have length {feature_dim}, "
                                 f"got {o.shape_feature.shape[0]}")
            feats[i] = o.shape_feature
    return classes, boxes, feats


class NodeFeaturizer(nn.Module):
    """Maps raw node attributes to the encoder's input vectors and back.

    Args:
        num_classes: size of the class vocabulary.
        feature_dim: length D of the shape feature (from the asset database).
        hidden_dim: width H of the output vectors.
        class_dim: width of the class embedding.
        stats: normalisation statistics (stored as buffers).

    Shapes:
        input: classes (n,) long, boxes (n, 7), features (n, D) (NaN = unknown)
        output: (n, H)
    """

    def __init__(self, num_classes: int, feature_dim: int, hidden_dim: int, class_dim: int,
                 stats: NormStats | None = None):
        super().__init__()
        stats = stats or NormStats.identity(feature_dim)
        if stats.feature_dim != feature_dim:
            raise ValueError(f"stats have feature_dim {stats.feature_dim}, expected {feature_dim}")
        self.num_classes, self.feature_dim, self.hidden_dim = num_classes, feature_dim, hidden_dim
        self.class_emb = nn.Embedding(num_classes, class_dim)
        self.proj = nn.Sequential(nn.Linear(class_dim + BOX_CODE_DIM + feature_dim, hidden_dim), nn.ReLU(),
                                  nn.Linear(hidden_dim, hidden_dim))
        for name in ("centre_mean", "centre_std", "log_size_mean", "log_size_std", "feature_mean", "feature_std"):
            self.register_buffer(name, torch.as_tensor(getattr(stats, name), dtype=torch.float32).clone())
        self.reset_parameters()

    def reset_parameters(self):
        self.class_emb.reset_parameters()
        for m in self.proj:
            if isinstance(m, nn.Linear):
                m.reset_parameters()

    def set_stats(self, stats: NormStats) -> None:
        for name in ("centre_mean", "centre_std", "log_size_mean", "log_size_std", "feature_mean", "feature_std"):
            getattr(self, name).copy_(torch.as_tensor(getattr(stats, name)))

    def box_code(self, boxes: torch.Tensor) -> torch.Tensor:
        """(n, 7) raw boxes -> (n, 10) code: normalised centre and log-size, cos/sin yaw, and the
        box's bottom and top heights in metres (so that "stands on the floor" is a linear feature)."""
        c = (boxes[:, :3] - self.centre_mean) / self.centre_std
        s = (torch.log(boxes[:, 3:6].clamp_min(1e-6)) - self.log_size_mean) / self.log_size_std
        half = 0.5 * boxes[:, 5:6]
        return torch.cat([c, s, torch.cos(boxes[:, 6:7]), torch.sin(boxes[:, 6:7]),
                          boxes[:, 2:3] - half, boxes[:, 2:3] + half], dim=1)

    def feature_code(self, features: torch.Tensor) -> torch.Tensor:
        """(n, D) raw features (NaN = unknown) -> (n, D) normalised (unknown -> 0)."""
        f = (features - self.feature_mean) / self.feature_std
        return torch.nan_to_num(f, nan=0.0)

    def forward(self, classes: torch.Tensor, boxes: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        x = torch.cat([self.class_emb(classes), self.box_code(boxes), self.feature_code(features)], dim=1)
        return self.proj(x)

    def __repr__(self) -> str:
        return (f"{self.__class__.__name__}(classes={self.num_classes}, feature_dim={self.feature_dim}, "
                f"hidden={self.hidden_dim})")


def wrap_tensor(angle: torch.Tensor) -> torch.Tensor:
    """Wrap radians to [-pi, pi) elementwise (differentiable almost everywhere)."""
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi
