"""A test generator that places every received object on its received box (no network, no asset)."""

from inc3d.graph import Box, PlacedObject


class ReceivedBoxGenerator:
    """Implements the Generator contract (``reset``, ``apply``, ``scene``) by echoing the update."""

    def __init__(self):
        self._scene = {}

    def reset(self, scene_id=None):
        self._scene = {}

    def apply(self, update):
        out = [PlacedObject(o.id, o.cls, Box(o.box.centre, o.box.size, o.box.yaw), None) for o in update.new_objects]
        self._scene.update({p.id: p for p in out})
        return out

    def scene(self):
        return dict(self._scene)
