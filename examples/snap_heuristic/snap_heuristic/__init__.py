"""A non-learned generator: the robot's boxes, snapped to their support and squared to the walls.

For each new object of an update:

- **yaw**: rounded to the nearest wall direction, a multiple of 90 degrees (the room's walls are
  parallel to the x and y axes of the log's frame; REP-103, yaw about +z in radians);
- **height**: the box bottom is put on the top of its support, the object of a ``standing on``
  relation whose subject it is (sent in this update or an earlier one, and placed already), or on
  the floor (z = 0 m) when it has none; ceiling and pendant lamps keep the height the robot sent;
- **x, y and size**: as the robot sent them;
- **asset**: the nearest asset of its class to the descriptor the robot sent, or the best fit by
  size when it sent none (``AssetDatabase.retrieve`` / ``best_fit``).

It is an example of the plug-in contract (docs/methods.md), installed from its own
``pyproject.toml`` and found through the entry point ``snap_heuristic`` of the group
``inc3d.methods``; it needs no checkpoint.
"""

from __future__ import annotations

import math

from inc3d.graph import Box, IncrementalUpdate, PlacedObject, wrap_angle
from inc3d.methods import Generator
from inc3d.vocab import predicate_index

STANDING_ON = predicate_index("standing on")
#: classes that hang from the ceiling: their height is kept
HANGING_CLASSES = frozenset({"ceiling_lamp", "pendant_lamp"})


def square_yaw(yaw: float, step: float = math.pi / 2) -> float:
    """``yaw`` (radians) rounded to the nearest multiple of ``step``, wrapped to [-pi, pi)."""
    return float(wrap_angle(round(yaw / step) * step))


class SnapHeuristic(Generator):
    """Places each received object on its support (or the floor) with a squared yaw.

    Args:
        assets: asset database for retrieval, or None (asset ids stay None).
        floor_z: height of the floor in metres.
    """

    name = "snap_heuristic"

    def __init__(self, assets=None, floor_z: float = 0.0):
        self.assets = assets
        self.floor_z = float(floor_z)
        self.reset()

    def reset(self, scene_id: str | None = None) -> None:
        self.scene_id = scene_id
        self._placed: dict[int, PlacedObject] = {}
        self._support: dict[int, int] = {}  # object id -> id of the object it stands on

    def _asset(self, obj) -> str | None:
        if self.assets is None:
            return None
        if obj.shape_feature is not None and obj.shape_feature.shape[0] == self.assets.feature_dim:
            rec = self.assets.retrieve(obj.cls, obj.shape_feature)
        else:
            rec = self.assets.best_fit(obj.cls, obj.box.size)
        return None if rec is None else rec.asset_id

    def apply(self, update: IncrementalUpdate) -> list[PlacedObject]:
        for r in update.new_relations:
            if r.predicate == STANDING_ON:
                self._support.setdefault(r.subject, r.object)
        pending = {o.id: o for o in update.new_objects}
        out: list[PlacedObject] = []
        while pending:  # supports first: an object waits while its support is pending in this update
            ready = [o for o in pending.values() if self._support.get(o.id) not in pending]
            if not ready:  # a support cycle: place the rest on the floor, in id order
                ready = sorted(pending.values(), key=lambda o: o.id)[:1]
                self._support.pop(ready[0].id, None)
            for obj in sorted(ready, key=lambda o: o.id):
                out.append(self._snap(obj))
                self._placed[obj.id] = out[-1]
                del pending[obj.id]
        return out

    def _snap(self, obj) -> PlacedObject:
        size = obj.box.size
        if obj.cls in HANGING_CLASSES:
            z = float(obj.box.centre[2])
        else:
            support = self._placed.get(self._support.get(obj.id, -1))
            bottom = support.box.top if support is not None else self.floor_z
            z = bottom + float(size[2]) / 2
        box = Box([obj.box.centre[0], obj.box.centre[1], z], size, square_yaw(obj.box.yaw))
        return PlacedObject(obj.id, obj.cls, box, self._asset(obj))


def make_generator(*, assets=None, **_ignored) -> SnapHeuristic:
    """The plug-in factory: ``factory(*, assets, checkpoint_dir, category) -> Generator``."""
    return SnapHeuristic(assets)
