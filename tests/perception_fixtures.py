"""Small hand-made rooms and a box-only asset database for the perception tests."""

from __future__ import annotations

import numpy as np
import trimesh

from inc3d.assets import AssetDatabase, AssetRecord
from inc3d.graph import Box, Scene, SceneObject
from inc3d.shape_features import compute_shape_feature


def box_assets(classes=("cabinet", "nightstand", "sofa", "chair"), extents=(0.6, 1.0, 0.8)) -> AssetDatabase:
    """One unit-box asset per class (``<cls>-box``), style 1, material = class index."""
    unit = trimesh.creation.box()
    feat = compute_shape_feature(unit)
    recs = [AssetRecord(f"{c}-box", c, 1, i, extents, feat) for i, c in enumerate(classes)]
    return AssetDatabase(recs, {r.asset_id: unit for r in recs})


def obj(oid: int, cls: str, centre, size, yaw=0.0) -> SceneObject:
    return SceneObject(oid, cls, Box(centre, size, yaw), None, f"{cls}-box")


def room(objects, floor=(-3.0, -2.5, 3.0, 2.5), scene_id="test-room") -> Scene:
    return Scene(scene_id, "bedroom", list(objects), [], np.asarray(floor, dtype=np.float64))
