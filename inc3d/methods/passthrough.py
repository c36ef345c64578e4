"""Passthrough: the robot's own estimates, placed as they arrive (the reference for every method).

Each new object keeps the box the robot sent; its asset is the nearest asset of its class to the
descriptor the robot sent (``AssetDatabase.retrieve``), or the best fit by size when it sent none.
No network, no checkpoint.
"""

from __future__ import annotations

from inc3d.graph import IncrementalUpdate, PlacedObject
from inc3d.methods.base import Generator, MethodSpec, register_method


class PassthroughGenerator(Generator):
    """Places each received object where the robot estimated it.

    Args:
        assets: asset database for retrieval, or None (asset ids stay None).
    """

    name = "passthrough"

    def __init__(self, assets=None):
        self.assets = assets
        self.reset()

    def reset(self, scene_id: str | None = None) -> None:
        self.scene_id = scene_id
        self._placed: dict[int, PlacedObject] = {}

    def _asset(self, obj) -> str | None:
        if self.assets is None:
            return None
        if obj.shape_feature is not None and obj.shape_feature.shape[0] == self.assets.feature_dim:
            rec = self.assets.retrieve(obj.cls, obj.shape_feature)
        else:
            rec = self.assets.best_fit(obj.cls, obj.box.size)
        return None if rec is None else rec.asset_id

    def apply(self, update: IncrementalUpdate) -> list[PlacedObject]:
        return self._keep([PlacedObject(o.id, o.cls, o.box, self._asset(o)) for o in update.new_objects])


register_method(MethodSpec(
    name="passthrough",
    description="the robot's estimates placed as they arrive; retrieval by the descriptor it sent",
    factory=lambda checkpoint_dir=None, category=None, assets=None, vocab=None: PassthroughGenerator(assets),
    trainable=False,
))
