"""Scene-graph types: boxes, objects, relations, scenes and incremental updates.

Frame (ROS REP-103): x forward, y left, z up, metres. A box is given by its centre, its full
extents and its yaw about +z in radians. In an object's own frame its front faces +x, so
``size = (depth along x, width along y, height along z)``. SG-FRONT's y-up layout is converted
on import and export by :mod:`inc3d.datasets.sgfront`.

Objects are referred to by a scene-unique integer ``id``; relations name their subject and object
by these ids, so an update never needs index remapping on the wire. Predicates are 0-based
indices into :data:`inc3d.vocab.PREDICATES`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Iterable, Iterator, Sequence

import numpy as np

from inc3d.vocab import FINE_TO_COARSE, NUM_PREDICATES, PREDICATES, coarse_class


def wrap_angle(angle):
    """Wrap radians to [-pi, pi); accepts a float or an array of any shape."""
    wrapped = np.mod(np.asarray(angle, dtype=np.float64) + math.pi, 2 * math.pi) - math.pi
    return float(wrapped) if wrapped.ndim == 0 else wrapped


@dataclass
class Box:
    """An oriented 3D box.

    Attributes:
        centre: (3,) float, metres, world frame.
        size: (3,) float, full extents in metres along the object's own x, y, z (all > 0).
        yaw: rotation about +z in radians.
    """

    centre: np.ndarray
    size: np.ndarray
    yaw: float = 0.0

    def __post_init__(self):
        self.centre = np.asarray(self.centre, dtype=np.float64).reshape(3)
        self.size = np.asarray(self.size, dtype=np.float64).reshape(3)
        self.yaw = float(self.yaw)

    def as_array(self) -> np.ndarray:
        """(7,) float: cx, cy, cz, sx, sy, sz, yaw."""
        return np.concatenate([self.centre, self.size, [self.yaw]])

    @classmethod
    def from_array(cls, a: Sequence[float]) -> "Box":
        a = np.asarray(a, dtype=np.float64).reshape(7)
        return cls(a[:3], a[3:6], float(a[6]))

    def rotation(self) -> np.ndarray:
        """(3, 3) rotation matrix of the yaw."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def transform(self) -> np.ndarray:
        """(4, 4) homogeneous transform that maps the unit box [-0.5, 0.5]^3 onto this box."""
        t = np.eye(4)
        t[:3, :3] = self.rotation() * self.size[None, :]
        t[:3, 3] = self.centre
        return t

    def corners(self) -> np.ndarray:
        """(8, 3) float corners in the world frame."""
        signs = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
        return (signs * self.size) @ self.rotation().T + self.centre

    def footprint(self) -> np.ndarray:
        """(4, 2) float corners of the floor footprint, counter-clockwise."""
        hx, hy = self.size[0] / 2, self.size[1] / 2
        local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + self.centre[:2]

    @property
    def bottom(self) -> float:
        return float(self.centre[2] - self.size[2] / 2)

    @property
    def top(self) -> float:
        return float(self.centre[2] + self.size[2] / 2)

    def to_dict(self) -> dict:
        return {"centre": self.centre.tolist(), "size": self.size.tolist(), "yaw": self.yaw}

    @classmethod
    def from_dict(cls, d: dict) -> "Box":
        return cls(d["centre"], d["size"], d["yaw"])


@dataclass
class SceneObject:
    """One node of a scene graph.

    Attributes:
        id: scene-unique integer id.
        cls: fine SG-FRONT class name (see :mod:`inc3d.vocab`).
        box: the object's oriented box.
        shape_feature: (D,) float32 shape descriptor, or None when unknown.
        asset_id: id of the asset in an :class:`inc3d.assets.AssetDatabase`, or None.
    """

    id: int
    cls: str
    box: Box
    shape_feature: np.ndarray | None = None
    asset_id: str | None = None

    def __post_init__(self):
        self.id = int(self.id)
        if self.cls not in FINE_TO_COARSE:
            coarse_class(self.cls)  # raises VocabularyError listing the choices
        if self.shape_feature is not None:
            self.shape_feature = np.asarray(self.shape_feature, dtype=np.float32).reshape(-1)

    @property
    def coarse(self) -> str:
        return FINE_TO_COARSE[self.cls]

    def to_dict(self) -> dict:
        return {
            "id": self.id,
            "cls": self.cls,
            "box": self.box.to_dict(),
            "shape_feature": None if self.shape_feature is None else self.shape_feature.tolist(),
            "asset_id": self.asset_id,
        }

    @classmethod
    def from_dict(cls, d: dict) -> "SceneObject":
        return cls(d["id"], d["cls"], Box.from_dict(d["box"]), d.get("shape_feature"), d.get("asset_id"))


@dataclass(frozen=True, order=True)
class Relation:
    """A directed edge ``subject --predicate--> object`` between object ids.

    ``predicate`` is a 0-based index into :data:`inc3d.vocab.PREDICATES`.
    """

    subject: int
    predicate: int
    object: int

    def __post_init__(self):
        if not 0 <= int(self.predicate) < NUM_PREDICATES:
            raise ValueError(f"predicate index must be in [0, {NUM_PREDICATES}), got {self.predicate}")
        if self.subject == self.object:
            raise ValueError(f"a relation needs two distinct objects, got {self.subject} twice")

    @property
    def name(self) -> str:
        return PREDICATES[self.predicate]

    def to_list(self) -> list[int]:
        return [int(self.subject), int(self.predicate), int(self.object)]

    @classmethod
    def from_list(cls, v: Sequence[int]) -> "Relation":
        return cls(int(v[0]), int(v[1]), int(v[2]))


@dataclass
class Scene:
    """A room: its objects, their relations and the floor rectangle.

    Attributes:
        scene_id: unique name, e.g. ``"bedroom-00012"`` or an SG-FRONT scan id.
        room_type: ``bedroom``, ``livingroom``, ``diningroom``, ``library`` or ``unknown``.
        objects: the nodes, in any order; ids are unique.
        relations: directed edges between object ids.
        floor: (4,) float ``(xmin, ymin, xmax, ymax)`` in metres (the floor lies at z = 0).
    """

    scene_id: str
    room_type: str
    objects: list[SceneObject]
    relations: list[Relation]
    floor: np.ndarray = field(default_factory=lambda: np.zeros(4))

    def __post_init__(self):
        self.floor = np.asarray(self.floor, dtype=np.float64).reshape(4)
        ids = [o.id for o in self.objects]
        if len(set(ids)) != len(ids):
            raise ValueError(f"scene {self.scene_id}: object ids must be unique, got {ids}")
        known = set(ids)
        for r in self.relations:
            if r.subject not in known or r.object not in known:
                raise ValueError(f"scene {self.scene_id}: relation {r.to_list()} names an unknown object")

    def object_by_id(self) -> dict[int, SceneObject]:
        return {o.id: o for o in self.objects}

    def __len__(self) -> int:
        return len(self.objects)

    def copy(self) -> "Scene":
        return Scene(
            self.scene_id,
            self.room_type,
            [replace(o, box=Box(o.box.centre.copy(), o.box.size.copy(), o.box.yaw)) for o in self.objects],
            list(self.relations),
            self.floor.copy(),
        )

    def to_dict(self) -> dict:
        return {
            "scene_id": self.scene_id,
            "room_type": self.room_type,
            "floor": self.floor.tolist(),
            "objects": [o.to_dict() for o in self.objects],
            "relations": [r.to_list() for r in self.relations],
        }

    @classmethod
    def from_dict(cls, d: dict) -> "Scene":
        return cls(
            d["scene_id"],
            d["room_type"],
            [SceneObject.from_dict(o) for o in d["objects"]],
            [Relation.from_list(r) for r in d["relations"]],
            d.get("floor", [0, 0, 0, 0]),
        )


@dataclass
class IncrementalUpdate:
    """The new part of the scene graph at one step: G_t = (O_old, R_old; O_new, R_new).

    Attributes:
        scene_id: the scene this update belongs to.
        step: 0-based step index within the session.
        new_objects: the nodes first seen at this step.
        new_relations: edges added at this step; each has at least one end in ``new_objects``
            (the other end may be an object of an earlier step).
    """

    scene_id: str
    step: int
    new_objects: list[SceneObject]
    new_relations: list[Relation]

    def new_ids(self) -> set[int]:
        return {o.id for o in self.new_objects}

    def to_dict(self) -> dict:
        return {
            "scene_id": self.scene_id,
            "step": int(self.step),
            "new_objects": [o.to_dict() for o in self.new_objects],
            "new_relations": [r.to_list() for r in self.new_relations],
        }

    @classmethod
    def from_dict(cls, d: dict) -> "IncrementalUpdate":
        return cls(
            d["scene_id"],
            int(d["step"]),
            [SceneObject.from_dict(o) for o in d["new_objects"]],
            [Relation.from_list(r) for r in d["new_relations"]],
        )


def accumulate(updates: Iterable[IncrementalUpdate]) -> Iterator[tuple[list[SceneObject], list[Relation]]]:
    """Yield the cumulative (objects, relations) after each update, in order."""
    objects: list[SceneObject] = []
    relations: list[Relation] = []
    for u in updates:
        objects = objects + list(u.new_objects)
        relations = relations + list(u.new_relations)
        yield objects, relations


@dataclass
class PlacedObject:
    """What a generator outputs for one object: its class, box, retrieved asset and transform.

    Attributes:
        id: the object id from the update.
        cls: fine class name.
        box: predicted box (world frame).
        asset_id: retrieved asset, or None when the asset database has none of this class.
        transform: (4, 4) float, maps the asset's unit-box mesh into the world (see Box.transform).
    """

    id: int
    cls: str
    box: Box
    asset_id: str | None
    transform: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self):
        if self.transform is None:
            self.transform = self.box.transform()
