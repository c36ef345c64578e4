"""The triplet graph convolution of sg2im (Johnson et al., CVPR 2018, ``GraphTripleConv``)."""

from __future__ import annotations

import torch
from torch import nn


def _mlp(sizes: list[int], final_relu: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2 or final_relu:
            layers.append(nn.ReLU())
    return nn.Sequential(*layers)


class TripletGCNConv(nn.Module):
    r"""One triplet GCN layer (sg2im ``GraphTripleConv`` with residual updates).

    For every directed triplet :math:`(v_i, e_{ij}, v_j)` a shared MLP :math:`g_1` maps the
    concatenated subject, predicate and object vectors to a subject message, a new predicate
    vector and an object message:

    .. math::
        (\psi_{i \to}, \phi'_{ij}, \psi_{\to j}) = g_1([\phi_i, \phi_{ij}, \phi_j])

    Each node averages the messages of all its incident relations (as subject or object),
    dividing by the number of incident relations :math:`n_i` (a node without relations gets 0):

    .. math::
        \rho_i = \frac{1}{n_i}\Big(\sum_{j} \psi_{i \to}^{(ij)} + \sum_{k} \psi_{\to i}^{(ki)}\Big)

    and the node and edge updates are residual:

    .. math::
        \phi_i \leftarrow \phi_i + g_2(\rho_i), \qquad \phi_{ij} \leftarrow \phi_{ij} + \phi'_{ij}

    (sg2im replaces the vectors; the residual form is what DESIGN.md specifies for nodes and keeps
    deep stacks stable; we use it for edges too.)

    Only the first ``num_active`` rows of ``x`` are updated and returned: the remaining rows are
    *passive* nodes (cached old nodes in the incremental encoder) that send messages but are not
    recomputed. Messages addressed to passive nodes are dropped.

    Args:
        node_dim: width of the node vectors (input = output, because of the residual).
        edge_dim: width of the edge vectors (input = output).
        hidden_dim: width of the messages and of the MLP hidden layers (default: node_dim).
        pair_dim: width of an optional per-edge *pair* input appended to :math:`g_1`'s input
            (``ModelConfig.edge_geometry``: the object's input box code minus the subject's);
            0 (default) is sg2im's layer.

    Shapes:
        - x: (N, node_dim); edge_attr: (E, edge_dim); edge_index: (2, E) long, rows
          (subject, object) indexing x; num_active: int A <= N (default N); pair: (E, pair_dim)
          when ``pair_dim > 0``.
        - output: (A, node_dim) updated active nodes, (E, edge_dim) updated edges.
    """

    def __init__(self, node_dim: int, edge_dim: int, hidden_dim: int | None = None, pair_dim: int = 0):
        super().__init__()
        hidden_dim = hidden_dim or node_dim
        self.node_dim, self.edge_dim, self.hidden_dim, self.pair_dim = node_dim, edge_dim, hidden_dim, int(pair_dim)
        self.g1 = _mlp([2 * node_dim + edge_dim + self.pair_dim, hidden_dim, 2 * hidden_dim + edge_dim], final_relu=True)
        self.g2 = _mlp([hidden_dim, hidden_dim, node_dim], final_relu=False)
        self.reset_parameters()

    def reset_parameters(self):
        for m in list(self.g1) + list(self.g2):
            if isinstance(m, nn.Linear):
                m.reset_parameters()

    def forward(self, x: torch.Tensor, edge_attr: torch.Tensor, edge_index: torch.Tensor,
                num_active: int | None = None, pair: torch.Tensor | None = None
                ) -> tuple[torch.Tensor, torch.Tensor]:
        n = x.shape[0]
        a = n if num_active is None else int(num_active)
        if x.dim() != 2 or x.shape[1] != self.node_dim:
            raise ValueError(f"x must have shape (N, {self.node_dim}), got {tuple(x.shape)}")
        if edge_index.dim() != 2 or edge_index.shape[0] != 2 or edge_index.shape[1] != edge_attr.shape[0]:
            raise ValueError(f"edge_index must have shape (2, E={edge_attr.shape[0]}), got {tuple(edge_index.shape)}")
        if not 0 <= a <= n:
            raise ValueError(f"num_active must be in [0, {n}], got {a}")
        h = self.hidden_dim
        x_act = x[:a]
        if edge_index.shape[1] == 0:
            rho = x.new_zeros((a, h))
            return x_act + self.g2(rho), edge_attr
        s, o = edge_index[0], edge_index[1]
        parts = [x.index_select(0, s), edge_attr, x.index_select(0, o)]
        if self.pair_dim:
            if pair is None or pair.shape != (edge_attr.shape[0], self.pair_dim):
                raise ValueError(f"pair must have shape (E={edge_attr.shape[0]}, {self.pair_dim}), got "
                                 f"{None if pair is None else tuple(pair.shape)}")
            parts.append(pair)
        t = self.g1(torch.cat(parts, dim=1))
        psi_s, e_new, psi_o = t[:, :h], t[:, h:h + self.edge_dim], t[:, h + self.edge_dim:]
        ends = torch.cat([s, o])
        msgs = torch.cat([psi_s, psi_o])
        if a < n:  # drop messages to passive nodes
            keep = ends < a
            ends, msgs = ends[keep], msgs[keep]
        pooled = x.new_zeros((a, h)).index_add_(0, ends, msgs)
        count = torch.bincount(ends, minlength=a).clamp_min(1).to(x.dtype)
        rho = pooled / count[:, None]
        return x_act + self.g2(rho), edge_attr + e_new

    def __repr__(self) -> str:
        return f"{self.__class__.__name__}(node_dim={self.node_dim}, edge_dim={self.edge_dim}, hidden={self.hidden_dim})"
