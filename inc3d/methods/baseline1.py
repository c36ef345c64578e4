"""Baseline 1: full regeneration. Every step re-encodes the whole graph and re-predicts every node.

The network has no CLS node; its global context E_g is the mean of all node embeddings of the
full graph (context ``mean``). It is trained on whole graphs (random prefixes of the incremental
sequences, loss on all nodes). ``apply`` returns every object of the scene, re-placed; its cost
grows with the scene, which is the point of the comparison.
"""

from __future__ import annotations

import torch

from inc3d.graph import IncrementalUpdate, PlacedObject, Relation
from inc3d.methods.base import Generator
from inc3d.methods.incremental3d import forward_step, place, register_trained
from inc3d.nn import SceneGraphNet


class FullRegenerationGenerator(Generator):
    """Re-encodes the accumulated graph at each update (Baseline 1).

    Args:
        net: a trained network with context ``mean``.
        assets: asset database for retrieval.
        name: registry name.
    """

    def __init__(self, net: SceneGraphNet, assets=None, name: str = "baseline1"):
        if net.config.context != "mean":
            raise ValueError(f"Baseline 1 needs a network with context 'mean', got {net.config.context!r}")
        self.net, self.assets, self.name = net.eval(), assets, name
        self.reset()

    def reset(self, scene_id: str | None = None) -> None:
        self.scene_id = scene_id
        self._objects: dict[int, object] = {}
        self._relations: list[Relation] = []
        self._placed: dict[int, PlacedObject] = {}

    def apply(self, update: IncrementalUpdate) -> list[PlacedObject]:
        for o in update.new_objects:
            self._objects[o.id] = o
        self._relations.extend(update.new_relations)
        objs = list(self._objects.values())
        if not objs:
            return []
        with torch.inference_mode():  # the whole graph, no cache, no CLS (a "mean" context network)
            _, _, pb, pf = forward_step(self.net, objs, self._relations, {}, None)
        return self._keep([place(o.id, o.cls, pb[i], pf[i], self.assets) for i, o in enumerate(objs)])


register_trained("baseline1", "Baseline 1: full regeneration of every node at every step (mean-pooled context)",
                 cls=FullRegenerationGenerator, context="mean", regime="full", curriculum=False)
