"""The whole network: node featurizer, encoder with CLS, Box-GCN and Shape-GCN heads."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from inc3d.nn.decoders import BoxDecoder, ShapeDecoder
from inc3d.nn.encoder import LocalGraph, SceneGraphEncoder
from inc3d.nn.features import BOX_CODE_DIM, NodeFeaturizer, NormStats
from inc3d.nn.relation_pool import POOL_DIM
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
    # relation options (docs/model.md, "Does the network use the graph?"); a checkpoint saved
    # without them loads with both off (SceneGraphNet.load_state_dict), i.e. the old network
    edge_geometry: bool = False  # each GCN message also sees the neighbour's input box minus the node's
    relation_pool: bool = True  # gated mean of input-box differences to related nodes (inc3d.nn.relation_pool)
    pool_same_class: bool = True  # relation pooling also over same-class new nodes of one update (no edge needed)

    def __post_init__(self):
        for name in ("hidden_dim", "class_dim", "num_layers"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be a positive int, got {v!r}")
        if not isinstance(self.yaw_bins, int) or self.yaw_bins < 0 or self.yaw_bins == 1:
            raise ValueError(f"yaw_bins must be 0 or an int >= 2, got {self.yaw_bins!r}")
        for name in ("edge_geometry", "relation_pool", "pool_same_class"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if (self.edge_geometry or self.relation_pool) and self.hidden_dim <= POOL_DIM:
            raise ValueError(f"edge_geometry / relation_pool need hidden_dim > {POOL_DIM} (or relation_pool=False), "
                             f"got {self.hidden_dim}")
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
        self._build_encoder()
        self.box_decoder = BoxDecoder(h, config.class_dim, config.residual, config.yaw_bins, config.centre_step,
                                      config.size_step, config.relation_pool)
        self.shape_decoder = ShapeDecoder(h, config.class_dim, feature_dim, config.residual)

    def _build_encoder(self) -> None:
        c, h = self.config, self.config.hidden_dim
        self.encoder = SceneGraphEncoder(self.vocab.num_predicates, h, c.num_layers, c.edge_geometry, c.relation_pool)
        # the learned part q of a node's input row (inc3d.nn.encoder, "Input row")
        self.raw_proj = nn.Linear(c.class_dim + self.feature_dim, h - BOX_CODE_DIM) if self.encoder.input_rows \
            else None

    def load_state_dict(self, state_dict, strict: bool = True, assign: bool = False):
        """As :meth:`torch.nn.Module.load_state_dict`; a state saved by a network without the
        relation options (an older checkpoint: no ``raw_proj`` weights) turns them off first, so
        it loads as the network it was trained as and gives the same outputs."""
        if self.raw_proj is not None and "raw_proj.weight" not in state_dict:
            self.config = ModelConfig(**{**self.config.to_dict(), "edge_geometry": False, "relation_pool": False})
            self._build_encoder()
            self.box_decoder.relation_pool, self.box_decoder.pool_net = False, None
        return super().load_state_dict(state_dict, strict=strict, assign=assign)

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
            states (n, L+1, H) for the cache ((n, L+2, H) with the relation options: a leading
            input row, see :mod:`inc3d.nn.encoder`), eg (n, H) the context each new node is decoded with,
            and cls_out (c, H), the updated CLS states (the new scene embeddings E_g).
        """
        x0 = self.featurizer(classes, boxes, features)
        raw, group = None, None
        if self.raw_proj is not None:
            f = self.featurizer
            q = self.raw_proj(torch.cat([f.class_emb(classes), f.feature_code(features)], dim=1))
            raw = torch.cat([f.box_code(boxes), q], dim=1)
            if self.config.pool_same_class:
                parts = int(graph.new_part.max()) + 1 if graph.num_new else 1
                group = classes * parts + graph.new_part
        states, cls_out = self.encoder(x0, graph.edge_index, graph.edge_pred,
                                       cls_in if self.uses_cls else None, graph.old_states, raw, group)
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
