"""Scene-graph encoder with a persistent CLS node, and the local graph of an update.

**Incremental pass (Incremental3D).** At step t the update brings new nodes O_new and new edges
R_new (every edge touching a new node is new). The encoder builds a *local graph* of

- the new nodes (active: computed at every layer),
- one CLS node per scene (active), whose layer-0 input is the scene embedding E_g of step t-1
  (a learned vector ``cls_init`` for an empty scene) and whose output becomes E_g of step t,
- the old nodes that an edge of R_new links to a new node (passive: their per-layer embeddings
  come from the cache filled when they were new; they send messages but are never recomputed).

Edges: R_new (both ends in the local graph; an edge whose old end is unknown is skipped) plus a
``cls`` edge type joining the CLS node both ways to every new node and every linked old node.
Messages addressed to passive nodes are dropped, so an old node's cached embeddings never change
("unchanged regions are never recomputed"). The work of a step is therefore bounded by the update
and its 1-hop neighbourhood; nothing scales with the number of nodes in the scene (the cache is a
dict, and only the linked entries are gathered).

**Full pass (Baseline 1, tests).** The same layers on a whole graph with every node active and no
cache (``old_states`` empty).

Layout of the local node index: ``[new nodes (n)] [CLS nodes (c)] [old nodes (m)]``.

**Input row (relation options).** With ``edge_geometry`` or ``relation_pool`` (see
:class:`inc3d.nn.ModelConfig`) the states of a node get one extra *leading* row, its input row
``[box_code (10), q (H - 10)]`` (the input box code and a learned projection of its class and
shape feature), so that a cached old node still carries its *input box* and a new node can compare
its own box with it. The states are then (n, L+2, H): row 0 the input row, rows 1..L+1 the layer
embeddings; without the options they are (n, L+1, H) as before (old checkpoints).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import torch
from torch import nn

from inc3d.graph import Relation
from inc3d.nn.features import BOX_CODE_DIM
from inc3d.nn.relation_pool import POOL_DIM, RelationPool
from inc3d.nn.triplet_gcn import TripletGCNConv


class SceneGraphEncoder(nn.Module):
    r"""Stack of :class:`TripletGCNConv` layers over local graphs, with a CLS context node.

    Args:
        num_predicates: number of relation types; index ``num_predicates`` is the ``cls`` edge type.
        hidden_dim: width H of node and edge vectors.
        num_layers: number of triplet GCN layers L.

    Shapes:
        - x_new: (n, H) layer-0 vectors of the new nodes; cls_in: (c, H); old_states: (m, L+1, H);
          edge_index: (2, E) in the local layout; edge_pred: (E,) long.
        - output: new_states (n, L+1, H) (all layers, for the cache), cls_out (c, H); with the
          relation options (n, L+2, H) and old_states (m, L+2, H) (leading input row, see above).
        - edge_geometry: append to each edge's g1 input the object's input box code minus the
          subject's (``ModelConfig.edge_geometry``); relation_pool: the last
          :data:`~inc3d.nn.relation_pool.POOL_DIM` channels of the final embeddings are the pooled
          input-box differences of :class:`inc3d.nn.relation_pool.RelationPool`.
    """

    def __init__(self, num_predicates: int, hidden_dim: int, num_layers: int, edge_geometry: bool = False,
                 relation_pool: bool = False):
        super().__init__()
        if num_layers < 1:
            raise ValueError(f"num_layers must be >= 1, got {num_layers}")
        self.num_predicates, self.hidden_dim, self.num_layers = num_predicates, hidden_dim, num_layers
        self.edge_geometry, self.relation_pool = bool(edge_geometry), bool(relation_pool)
        self.cls_predicate = num_predicates
        self.pred_emb = nn.Embedding(num_predicates + 1, hidden_dim)
        pair_dim = BOX_CODE_DIM if self.edge_geometry else 0
        self.layers = nn.ModuleList([TripletGCNConv(hidden_dim, hidden_dim, hidden_dim, pair_dim)
                                     for _ in range(num_layers)])
        self.cls_init = nn.Parameter(torch.zeros(hidden_dim))
        self.pool = RelationPool(hidden_dim, num_predicates) if self.relation_pool else None
        self.reset_parameters()

    @property
    def input_rows(self) -> int:
        """1 when the states carry the leading input row (relation options), else 0."""
        return int(self.edge_geometry or self.relation_pool)

    def reset_parameters(self):
        self.pred_emb.reset_parameters()
        for layer in self.layers:
            layer.reset_parameters()
        with torch.no_grad():
            self.cls_init.normal_(0.0, 0.1)
        if self.pool is not None:
            self.pool.reset_parameters()

    def forward(self, x_new: torch.Tensor, edge_index: torch.Tensor, edge_pred: torch.Tensor,
                cls_in: torch.Tensor | None = None, old_states: torch.Tensor | None = None,
                raw_new: torch.Tensor | None = None, group: torch.Tensor | None = None
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """raw_new: (n, H) input rows (needed with the relation options); group: (n,) long, equal
        for new nodes of one scene and class (relation pooling's in-update candidates)."""
        n, h = x_new.shape
        cls_in = x_new.new_zeros((0, h)) if cls_in is None else cls_in
        c = cls_in.shape[0]
        k = self.input_rows
        if old_states is not None and old_states.shape[0] > 0:
            if old_states.shape[1:] != (self.num_layers + 1 + k, h):
                raise ValueError(f"old_states must have shape (m, {self.num_layers + 1 + k}, {h}), "
                                 f"got {tuple(old_states.shape)}")
        else:
            old_states = None
        raw = None
        if k:
            if raw_new is None or raw_new.shape != (n, h):
                raise ValueError(f"raw_new must have shape ({n}, {h}) with the relation options, got "
                                 f"{None if raw_new is None else tuple(raw_new.shape)}")
            parts = [raw_new, x_new.new_zeros((c, h))]
            if old_states is not None:
                parts.append(old_states[:, 0])
            raw = torch.cat(parts)
        pair = None
        if self.edge_geometry:
            code = raw[:, :BOX_CODE_DIM]
            pair = code.index_select(0, edge_index[1]) - code.index_select(0, edge_index[0])
            pair = pair * (edge_pred < self.num_predicates).to(pair.dtype)[:, None]  # 0 on cls edges
        act = torch.cat([x_new, cls_in]) if c else x_new
        e = self.pred_emb(edge_pred)
        states = [raw_new, x_new] if k else [x_new]
        for l, layer in enumerate(self.layers):
            x = act if old_states is None else torch.cat([act, old_states[:, l + k]])
            act, e = layer(x, e, edge_index, num_active=n + c, pair=pair)
            states.append(act[:n])
        if self.pool is not None:
            r = self.pool(raw, n, edge_index, edge_pred, group)
            states[-1] = torch.cat([states[-1][:, :h - POOL_DIM], r], dim=1)
        return torch.stack(states, dim=1), act[n:]

    def __repr__(self) -> str:
        return (f"{self.__class__.__name__}(predicates={self.num_predicates}+cls, hidden={self.hidden_dim}, "
                f"layers={self.num_layers})")


@dataclass
class GraphPart:
    """One scene's share of a (possibly batched) local graph.

    Attributes:
        new_ids: ids of the nodes computed at this step, in row order.
        relations: the step's edges (object ids).
        cache: id -> (L+1, H) cached embeddings of the scene's old nodes.
    """

    new_ids: Sequence[int]
    relations: Sequence[Relation]
    cache: Mapping[int, torch.Tensor] = field(default_factory=dict)


@dataclass
class LocalGraph:
    """Index tensors of a local graph built by :func:`build_local_graph`.

    Attributes:
        num_new: n, total new nodes over parts (rows 0..n-1, parts in order).
        num_cls: c, CLS rows n..n+c-1 (one per part when used, else 0).
        edge_index: (2, E) long; edge_pred: (E,) long.
        old_states: (m, L+1, H) gathered cache rows, or None when m = 0.
        new_part: (n,) long, the part of each new node.
        old_keys: (part, id) of each old row.
    """

    num_new: int
    num_cls: int
    edge_index: torch.Tensor
    edge_pred: torch.Tensor
    old_states: torch.Tensor | None
    new_part: torch.Tensor
    old_keys: list[tuple[int, int]]


def build_local_graph(parts: Sequence[GraphPart], cls_predicate: int, use_cls: bool) -> LocalGraph:
    """Local graph of the new nodes of each part, their linked old nodes and (optionally) CLS nodes.

    Cost: O(sum of new nodes + new relations); the caches are only indexed, never scanned.
    An edge between two old nodes, or with an end that is neither new nor cached, is skipped.
    """
    n = sum(len(p.new_ids) for p in parts)
    c = len(parts) if use_cls else 0
    subj: list[int] = []
    obj: list[int] = []
    pred: list[int] = []
    old_rows: dict[tuple[int, int], int] = {}
    old_keys: list[tuple[int, int]] = []
    old_tensors: list[torch.Tensor] = []
    new_part: list[int] = []
    base = 0
    for k, p in enumerate(parts):
        local = {i: base + r for r, i in enumerate(p.new_ids)}
        new_part.extend([k] * len(p.new_ids))
        linked: list[int] = []
        for rel in p.relations:
            a, b = local.get(rel.subject), local.get(rel.object)
            if a is None and b is None:
                continue  # both ends old (or unknown): nothing new to compute
            ends = []
            for node, row in ((rel.subject, a), (rel.object, b)):
                if row is not None:
                    ends.append(row)
                elif node in p.cache:
                    key = (k, node)
                    if key not in old_rows:
                        old_rows[key] = n + c + len(old_keys)
                        old_keys.append(key)
                        old_tensors.append(p.cache[node])
                        linked.append(old_rows[key])
                    ends.append(old_rows[key])
                else:
                    ends.append(None)
            if ends[0] is None or ends[1] is None:
                continue  # an end that was never received
            subj.append(ends[0])
            obj.append(ends[1])
            pred.append(rel.predicate)
        if use_cls:
            cls_row = n + k
            for v in list(local.values()) + linked:
                subj += [v, cls_row]
                obj += [cls_row, v]
                pred += [cls_predicate, cls_predicate]
        base += len(p.new_ids)
    edge_index = torch.tensor([subj, obj], dtype=torch.long).reshape(2, -1)
    return LocalGraph(
        num_new=n,
        num_cls=c,
        edge_index=edge_index,
        edge_pred=torch.tensor(pred, dtype=torch.long),
        old_states=torch.stack(old_tensors) if old_tensors else None,
        new_part=torch.tensor(new_part, dtype=torch.long),
        old_keys=old_keys,
    )
