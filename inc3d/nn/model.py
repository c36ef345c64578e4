"""The whole network: node featurizer, encoder with CLS, Box-GCN and Shape-GCN heads."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from inc3d.nn.decoders import BoxDecoder, ShapeDecoder
from inc3d.nn.encoder import LocalGraph, SceneGraphEncoder
from inc3d.nn.features import NodeFeaturizer, NormStats
from inc3d.vocab import Vocabulary

#: How a node's decoder sees the rest of the scene (E_g).
#: ``cls``: the persistent CLS node (Incremental3D); ``mean``: mean of all node embeddings of the
#: full graph (Baseline 1); ``none``: E_g = 0, local information only (Baseline 2).
CONTEXTS = ("cls", "mean", "none")


@dataclass
class ModelConfig:
    """Network hyper-parameters (stored in checkpoints as plain data)."""

    hidden_dim: int = 64  # width H of node/edge vectors and E_g
    class_dim: int = 16  # width of the class embedding
    num_layers: int = 2  # triplet GCN layers in the encoder
    context: str = "cls"  # one of CONTEXTS
    residual: bool = True  # decoders predict corrections of the noisy input (see inc3d.nn.decoders)
    yaw_bins: int = 24  # yaw classified into this many bins + residual (0: continuous yaw)
    centre_step: float = 0.1  # metres per unit of predicted centre correction (residual mode)
    size_step: float = 0.1  # log-size per unit of predicted size correction (residual mode)

    def __post_init__(self):
        for name in ("hidden_dim", "class_dim", "num_layers"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        if not isinstance(self.yaw_bins, int) or self.yaw_bins < 0 or self.yaw_bins == 1:
            raise ValueError(f"yaw_bins must be 0 or an int >= 2, got {self.yaw_bins!r}")
        if self.context not in CONTEXTS:
            raise ValueError(f"context must be one of {', '.join(CONTEXTS)}, got {self.context!r}")

    def to_dict(self) -> dict:
        return asdict(self)


class SceneGraphNet(nn.Module):
    """Featurizer + :class:`SceneGraphEncoder` + :class:`BoxDecoder` + :class:`ShapeDecoder`.

    Args:
        config: :class:`ModelConfig`.
        vocab: the class/predicate vocabulary (sizes the embeddings).
        feature_dim: shape-feature length D.
        stats: input normalisation statistics.
    """

    def __init__(self, config: ModelConfig, vocab: Vocabulary, feature_dim: int, stats: NormStats | None = None):
        super().__init__()
        self.config, self.vocab, self.feature_dim = config, vocab, feature_dim
        h = config.hidden_dim
        self.featurizer = NodeFeaturizer(vocab.num_classes, feature_dim, h, config.class_dim, stats)
        self.encoder = SceneGraphEncoder(vocab.num_predicates, h, config.num_layers)
        self.box_decoder = BoxDecoder(h, config.class_dim, config.residual, config.yaw_bins, config.centre_step,
                                      config.size_step)
        self.shape_decoder = ShapeDecoder(h, config.class_dim, feature_dim, config.residual)

    @property
    def uses_cls(self) -> bool:
        return self.config.context == "cls"

    def encode(self, graph: LocalGraph, classes: torch.Tensor, boxes: torch.Tensor, features: torch.Tensor,
               cls_in: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Encode the new nodes of a local graph.

        Args:
            graph: from :func:`inc3d.nn.encoder.build_local_graph` (one part per scene).
            classes (n,), boxes (n, 7), features (n, D): raw inputs of the new nodes.
            cls_in: (c, H) previous scene embeddings (``context == "cls"`` only).

        Returns:
            states (n, L+1, H) for the cache, eg (n, H) the context each new node is decoded with,
            and cls_out (c, H), the updated CLS states (the new scene embeddings E_g).
        """
        x0 = self.featurizer(classes, boxes, features)
        states, cls_out = self.encoder(x0, graph.edge_index, graph.edge_pred,
                                       cls_in if self.uses_cls else None, graph.old_states)
        h = states[:, -1]
        if self.config.context == "cls":
            eg = cls_out.index_select(0, graph.new_part)
        elif self.config.context == "mean":
            parts = int(graph.new_part.max()) + 1 if graph.num_new else 0
            sums = h.new_zeros((parts, h.shape[1])).index_add_(0, graph.new_part, h)
            cnt = torch.bincount(graph.new_part, minlength=parts).clamp_min(1).to(h.dtype)
            eg = (sums / cnt[:, None]).index_select(0, graph.new_part)
        else:
            eg = torch.zeros_like(h)
        return states, eg, cls_out

    def decode(self, h: torch.Tensor, eg: torch.Tensor, classes: torch.Tensor, boxes_in: torch.Tensor,
               features_in: torch.Tensor, return_aux: bool = False):
        """(n, H) embeddings -> predicted boxes (n, 7) and shape features (n, D).

        With ``return_aux`` also the Box head's yaw-bin outputs (for the loss).
        """
        ce = self.featurizer.class_emb(classes)
        boxes, aux = self.box_decoder(self.featurizer, h, ce, eg, boxes_in)
        feats = self.shape_decoder(self.featurizer, h, ce, eg, boxes, features_in)
        return (boxes, feats, aux) if return_aux else (boxes, feats)
