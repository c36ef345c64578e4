r"""Relation pooling: a gated mean of the *input-box differences* to related objects.

Why (docs/model.md, "Does the network use the graph?"): with the triplet GCN alone the learned
methods ignored the graph (removing every edge at test time changed E_pos by < 0.001 cm) although
the objects that have an identical sibling (dining chairs of one set, mirrored nightstands) could
average their noisy sizes. The GCN's messages carry embeddings, not the neighbour's box relative to
the node's own, and each node averages the messages of all its incident relations, most of them
spatial. This module gives the decoders that difference directly.

For every new (active) node i and every *candidate* j it computes a gate

.. math::
    g_{ij} = \sigma\big(m([q_i, |q_i - q_j|, \Delta_{ij}, |\Delta_{ij}|, P_{ij}])\big), \qquad
    \Delta_{ij} = \mathrm{code}(box_j) - \mathrm{code}(box_i)

(``code`` = :meth:`inc3d.nn.NodeFeaturizer.box_code` of the *input* boxes, 10 values; ``q`` a
learned projection of the class embedding and the input shape feature; ``P_ij`` the multi-hot of
the predicates of the edges between i and j, zero for a pair without an edge) and the pooled
difference

.. math::
    r_i = \Big[\frac{\sum_j g_{ij}\Delta_{ij}}{1 + \sum_j g_{ij}},\;
               \frac{\sum_j g_{ij}}{1 + \sum_j g_{ij}}\Big] \in \mathbb{R}^{11}

which replaces the last 11 channels of the node's final embedding (so that it reaches the
decoders through the callers' ``decode(states[:, -1], ...)`` unchanged). The Box head adds the
size part of ``r_i`` to its log-size correction directly (converted from normalised units) plus a
learned linear map of ``r_i`` (zero at the start) to its centre/size corrections. With ``g = 1``
on identical siblings and 0 elsewhere, that is exactly the correction that moves a node's
log-size to the mean of its set (the sibling-mean reference); the gate's bias starts at -2
(g ~ 0.12), so an untrained model is close to the passthrough.

Candidates of i (cost O(update + 1-hop), the Incremental3D rule): the other ends of i's
non-``cls`` edges in the local graph (new or cached old nodes), and the new nodes of the same
scene and class in the same update (pairs within the update). An old node's input code and ``q``
come from its cache entry (row 0, see :class:`inc3d.nn.SceneGraphEncoder`).

Shapes: raw (N, H) rows ``[code (10), q (H - 10)]`` of the local graph (new rows first, CLS rows
zero); edge_index (2, E); edge_pred (E,); group (n,) long, equal for new nodes of one scene and
class -> r (n, 11) (:data:`POOL_DIM`).
"""

from __future__ import annotations

import torch
from torch import nn

from inc3d.nn.features import BOX_CODE_DIM

#: Width of the pooled vector r: the gated mean of the 10 box-code differences + the gate mass.
POOL_DIM = BOX_CODE_DIM + 1


class RelationPool(nn.Module):
    """Gated mean of input-box differences over related nodes (module docstring).

    Args:
        hidden_dim: H (width of the raw rows and of the output).
        num_predicates: P, relation types (the ``cls`` type, index P, is not a candidate).
    """

    def __init__(self, hidden_dim: int, num_predicates: int):
        super().__init__()
        if hidden_dim <= BOX_CODE_DIM:
            raise ValueError(f"relation pooling needs hidden_dim > {BOX_CODE_DIM}, got {hidden_dim}")
        self.hidden_dim, self.num_predicates = hidden_dim, num_predicates
        q = hidden_dim - BOX_CODE_DIM
        self.gate = nn.Sequential(nn.Linear(2 * q + 2 * BOX_CODE_DIM + num_predicates, hidden_dim), nn.ReLU(),
                                  nn.Linear(hidden_dim, 1))
        self.reset_parameters()

    def reset_parameters(self):
        for m in self.gate:
            if isinstance(m, nn.Linear):
                m.reset_parameters()
        with torch.no_grad():
            self.gate[-1].bias.fill_(-2.0)

    def pairs(self, n: int, edge_index: torch.Tensor, edge_pred: torch.Tensor, group: torch.Tensor | None,
              num_rows: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Unique candidate pairs (i < n active, j any row, i != j) and their predicate multi-hot.

        Returns: i (K,), j (K,), multihot (K, P).
        """
        s, o = edge_index[0], edge_index[1]
        keep = edge_pred < self.num_predicates
        s, o, pr = s[keep], o[keep], edge_pred[keep]
        ii = torch.cat([s, o])
        jj = torch.cat([o, s])
        pp = torch.cat([pr, pr])
        act = ii < n
        ii, jj, pp = ii[act], jj[act], pp[act]
        if group is not None and n > 1:
            a, b = torch.meshgrid(torch.arange(n), torch.arange(n), indexing="ij")
            same = (group[:, None] == group[None, :]) & (a != b)
            ii = torch.cat([ii, a[same]])
            jj = torch.cat([jj, b[same]])
            pp = torch.cat([pp, torch.full((int(same.sum()),), -1, dtype=torch.long)])
        key = ii * num_rows + jj
        uniq, inv = torch.unique(key, return_inverse=True)
        hot = torch.zeros((uniq.shape[0], self.num_predicates + 1))
        hot[inv, pp.clamp_min(-1) % (self.num_predicates + 1)] = 1.0  # -1 (no edge) -> the spare column
        return uniq // num_rows, uniq % num_rows, hot[:, :self.num_predicates]

    def forward(self, raw: torch.Tensor, n: int, edge_index: torch.Tensor, edge_pred: torch.Tensor,
                group: torch.Tensor | None = None) -> torch.Tensor:
        i, j, hot = self.pairs(n, edge_index, edge_pred, group, raw.shape[0])
        if i.numel() == 0:
            return raw.new_zeros((n, POOL_DIM))
        ri, rj = raw.index_select(0, i), raw.index_select(0, j)
        qi, qj = ri[:, BOX_CODE_DIM:], rj[:, BOX_CODE_DIM:]
        delta = rj[:, :BOX_CODE_DIM] - ri[:, :BOX_CODE_DIM]
        g = torch.sigmoid(self.gate(torch.cat([qi, (qi - qj).abs(), delta, delta.abs(), hot.to(raw.dtype)], 1)))
        mass = raw.new_zeros((n, 1)).index_add_(0, i, g)
        num = raw.new_zeros((n, BOX_CODE_DIM)).index_add_(0, i, g * delta)
        return torch.cat([num / (1.0 + mass), mass / (1.0 + mass)], dim=1)

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(hidden={self.hidden_dim}, predicates={self.num_predicates})"
