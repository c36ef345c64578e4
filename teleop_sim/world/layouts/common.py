"""The building blocks of a procedural room: size priors, asset choice and a rejection-sampling placer.

Sizes (documented choice, see ``docs/world.md``): in the default ``size_mode="class_distribution"``
a box size is drawn per object *role* from a log-normal prior around a median taken from
``../shared/REAL_STATS.md`` (sizes there are width x height x depth in SG-FRONT's y-up frame; here
they are depth x, width y, height z), each axis clipped to [0.6, 1.6] x its median; the asset whose
native extents fit that size best (least squared log-ratio) is then chosen, and the box keeps the
sampled size. With ``size_mode="asset_extents"`` a random asset of the class is chosen and the
box is its native extents times one per-room scale factor.

Placement is rejection sampling: a proposal (a wall and a position along it, a point relative to
an anchor object, ...) is accepted when its box lies inside the room (footprint inside the floor,
bottom >= 0, top <= ceiling) and keeps ``clearance`` metres of footprint gap to every placed box
whose height range it overlaps by more than the touch tolerance. Boxes stacked vertically (a lamp
standing exactly on a nightstand, a pendant lamp above a table) never conflict.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from inc3d.assets import AssetDatabase, AssetRecord
from inc3d.graph import Box, wrap_angle

from teleop_sim.world.layouts.geometry import TOUCH_TOLERANCE, footprint_gap, rect_corners


class RestartRoom(Exception):
    """Raised inside a layout when a required object cannot be placed; the room is redrawn."""


@dataclass(frozen=True)
class SizePrior:
    """Log-normal box-size prior of one object role.

    Attributes:
        median: (depth x, width y, height z) metres.
        sigma: log-space standard deviation per axis.
    """

    median: tuple[float, float, float]
    sigma: tuple[float, float, float]

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        med = np.asarray(self.median)
        s = med * np.exp(rng.normal(0.0, 1.0, 3) * np.asarray(self.sigma))
        return np.clip(s, 0.6 * med, 1.6 * med)


#: Size priors per role (roles are finer than classes: a table lamp and a floor lamp are both
#: ``lamp``). Medians follow REAL_STATS.md per coarse class where one role dominates the class.
SIZE_PRIORS: dict[str, SizePrior] = {
    "double_bed": SizePrior((2.27, 2.02, 1.06), (0.06, 0.10, 0.2)),
    "single_bed": SizePrior((2.10, 1.40, 0.95), (0.05, 0.10, 0.2)),
    "kids_bed": SizePrior((1.95, 1.05, 1.00), (0.05, 0.10, 0.2)),
    "nightstand": SizePrior((0.43, 0.53, 0.55), (0.15, 0.15, 0.15)),
    "table_lamp": SizePrior((0.33, 0.33, 0.55), (0.2, 0.2, 0.25)),
    "floor_lamp": SizePrior((0.45, 0.45, 1.55), (0.2, 0.2, 0.12)),
    "ceiling_lamp": SizePrior((0.60, 0.60, 0.20), (0.3, 0.3, 0.3)),
    "pendant_lamp": SizePrior((0.55, 0.85, 0.80), (0.3, 0.3, 0.3)),
    "wardrobe": SizePrior((0.61, 2.00, 2.39), (0.2, 0.35, 0.08)),
    "desk": SizePrior((0.70, 1.47, 0.76), (0.2, 0.2, 0.06)),
    "desk_chair": SizePrior((0.60, 0.58, 0.95), (0.12, 0.12, 0.1)),
    "dining_chair": SizePrior((0.55, 0.48, 0.88), (0.12, 0.12, 0.1)),
    "armchair": SizePrior((0.85, 0.80, 0.85), (0.12, 0.12, 0.1)),
    "stool": SizePrior((0.42, 0.42, 0.48), (0.12, 0.12, 0.12)),
    "tv_stand": SizePrior((0.45, 1.91, 0.53), (0.12, 0.2, 0.25)),
    "cabinet": SizePrior((0.42, 1.04, 1.10), (0.15, 0.4, 0.4)),
    "wine_cabinet": SizePrior((0.45, 1.20, 1.90), (0.12, 0.3, 0.15)),
    "bookshelf": SizePrior((0.35, 1.77, 2.08), (0.18, 0.45, 0.15)),
    "shelf": SizePrior((0.36, 0.57, 1.43), (0.15, 0.3, 0.4)),
    "sofa": SizePrior((0.94, 2.28, 0.84), (0.15, 0.15, 0.08)),
    "coffee_table": SizePrior((0.65, 1.20, 0.42), (0.2, 0.2, 0.12)),
    "dining_table": SizePrior((0.90, 1.60, 0.75), (0.12, 0.15, 0.04)),
    "side_table": SizePrior((0.50, 0.50, 0.55), (0.15, 0.15, 0.12)),
    "console_table": SizePrior((0.40, 1.20, 0.80), (0.15, 0.2, 0.08)),
    "dressing_table": SizePrior((0.45, 1.00, 0.76), (0.15, 0.2, 0.06)),
}


@dataclass
class Item:
    """An object placed in a room under construction.

    Attributes:
        cls: fine class name.
        box: its oriented box (world frame, metres).
        asset: the asset it shows.
        group: name of the set it belongs to (``"nightstands"``), or None.
    """

    cls: str
    box: Box
    asset: AssetRecord
    group: str | None = None


@dataclass
class Placer:
    """Rejection-sampling placement inside one room.

    Attributes:
        rng: the room's random generator.
        assets: the asset database objects are drawn from.
        floor: (4,) ``(xmin, ymin, xmax, ymax)`` metres.
        ceiling: ceiling height, metres.
        clearance: minimum footprint gap (metres) between boxes at overlapping heights.
        max_tries: proposals per object before it is given up.
        max_objects: the room stops accepting objects at this count.
        size_mode: ``"class_distribution"`` or ``"asset_extents"`` (see the module docstring).
        free_yaw_prob: probability that a free-standing object gets a yaw off the 90-degree grid.
    """

    rng: np.random.Generator
    assets: AssetDatabase
    floor: np.ndarray
    ceiling: float
    clearance: float
    max_tries: int
    max_objects: int
    size_mode: str = "class_distribution"
    free_yaw_prob: float = 0.0
    items: list[Item] = field(default_factory=list)
    reserved: list[Box] = field(default_factory=list)  # keep-out volumes (walkways, views), not objects
    _room_scale: float = field(default=1.0, init=False)

    def __post_init__(self):
        self._room_scale = float(self.rng.uniform(0.9, 1.1))

    # -- room ------------------------------------------------------------------------------------
    @property
    def full(self) -> bool:
        return len(self.items) >= self.max_objects

    def room_left(self) -> int:
        return self.max_objects - len(self.items)

    @property
    def centre(self) -> np.ndarray:
        return np.array([(self.floor[0] + self.floor[2]) / 2, (self.floor[1] + self.floor[3]) / 2])

    def wall(self, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Wall ``k`` (0: x=xmin, 1: x=xmax, 2: y=ymin, 3: y=ymax).

        Returns:
            (midpoint (2,), inward normal (2,), tangent (2,) = normal turned +90 deg, length m).
        """
        x0, y0, x1, y1 = self.floor
        if k == 0:
            return np.array([x0, (y0 + y1) / 2]), np.array([1.0, 0.0]), np.array([0.0, 1.0]), y1 - y0
        if k == 1:
            return np.array([x1, (y0 + y1) / 2]), np.array([-1.0, 0.0]), np.array([0.0, -1.0]), y1 - y0
        if k == 2:
            return np.array([(x0 + x1) / 2, y0]), np.array([0.0, 1.0]), np.array([-1.0, 0.0]), x1 - x0
        return np.array([(x0 + x1) / 2, y1]), np.array([0.0, -1.0]), np.array([1.0, 0.0]), x1 - x0

    @staticmethod
    def opposite_wall(k: int) -> int:
        return k ^ 1

    # -- classes, sizes, assets ------------------------------------------------------------------
    def available(self, classes) -> list[str]:
        """The classes among ``classes`` that the asset database has assets for."""
        return [c for c in classes if self.assets.by_class(c)]

    def choose_class(self, weights: dict[str, float]) -> str | None:
        """A class drawn by weight among those with assets; None when none has any."""
        names = self.available(weights)
        if not names:
            return None
        w = np.array([weights[n] for n in names], dtype=np.float64)
        return names[int(self.rng.choice(len(names), p=w / w.sum()))]

    def sized_asset(self, cls: str, role: str) -> tuple[np.ndarray, AssetRecord]:
        """(size (3,) metres, asset) for a new object of class ``cls`` playing ``role``."""
        recs = self.assets.by_class(cls)
        if not recs:
            raise KeyError(f"asset database has no asset of class {cls!r}")
        if self.size_mode == "asset_extents":
            rec = recs[int(self.rng.integers(len(recs)))]
            return rec.extents * self._room_scale, rec
        size = SIZE_PRIORS[role].sample(self.rng)
        ext = np.stack([r.extents for r in recs])
        err = np.sum(np.log(np.maximum(ext, 1e-6) / size[None, :]) ** 2, axis=1)
        return size, recs[int(np.argmin(err))]

    # -- placement -------------------------------------------------------------------------------
    def free(self, box: Box, ignore: tuple[int, ...] = (), extra: tuple[Box, ...] = ()) -> bool:
        """True when ``box`` lies inside the room and keeps clearance to every placed box (except
        the indices in ``ignore``), to the reserved volumes and to the boxes in ``extra``."""
        x0, y0, x1, y1 = self.floor
        if box.bottom < -TOUCH_TOLERANCE or box.top > self.ceiling + TOUCH_TOLERANCE:
            return False
        fp = rect_corners(box.centre[0], box.centre[1], box.size[0], box.size[1], box.yaw)
        if fp[:, 0].min() < x0 or fp[:, 0].max() > x1 or fp[:, 1].min() < y0 or fp[:, 1].max() > y1:
            return False
        r = 0.5 * math.hypot(box.size[0], box.size[1])
        others = [it.box for i, it in enumerate(self.items) if i not in ignore] + self.reserved + list(extra)
        for o in others:
            if min(box.top, o.top) - max(box.bottom, o.bottom) <= TOUCH_TOLERANCE:
                continue
            ro = 0.5 * math.hypot(o.size[0], o.size[1])
            if math.hypot(box.centre[0] - o.centre[0], box.centre[1] - o.centre[1]) > r + ro + self.clearance:
                continue
            ofp = rect_corners(o.centre[0], o.centre[1], o.size[0], o.size[1], o.yaw)
            if footprint_gap(fp, ofp) < self.clearance:
                return False
        return True

    def reserve(self, box: Box) -> None:
        """Keep later objects out of ``box`` (e.g. the view between a sofa and its TV)."""
        self.reserved.append(box)

    def add(self, cls: str, box: Box, asset: AssetRecord, group: str | None = None) -> int:
        """Append an accepted object; returns its index."""
        self.items.append(Item(cls, box, asset, group))
        return len(self.items) - 1

    def try_add(self, cls: str, box: Box, asset: AssetRecord, group: str | None = None) -> int | None:
        """Add the object when its box is free; returns its index or None."""
        if self.full or not self.free(box):
            return None
        return self.add(cls, box, asset, group)

    def all_free(self, boxes: list[Box]) -> bool:
        """True when every box is free against the placed ones and the boxes keep clearance among
        themselves (vertically stacked boxes excepted)."""
        return all(self.free(b, extra=tuple(boxes[:k])) for k, b in enumerate(boxes))

    def wall_box(self, k: int, along: float, size: np.ndarray, wall_gap: float, z_bottom: float = 0.0) -> Box:
        """Box with its back against wall ``k`` (front facing into the room), ``along`` metres from
        the wall's midpoint along its tangent, ``wall_gap`` metres off the wall."""
        mid, n, t, _ = self.wall(k)
        xy = mid + n * (wall_gap + size[0] / 2) + t * along
        return Box([xy[0], xy[1], z_bottom + size[2] / 2], size, wrap_angle(math.atan2(n[1], n[0])))

    def wall_gap(self) -> float:
        return float(self.rng.uniform(0.01, 0.05))

    def along_range(self, k: int, width: float, margin: float = 0.0) -> float:
        """Half-range of ``along`` positions where an object of ``width`` fits on wall ``k``."""
        return self.wall(k)[3] / 2 - width / 2 - margin - 1e-3

    def place_on_wall(self, cls: str, role: str, walls=(0, 1, 2, 3), group: str | None = None,
                      size_asset=None) -> int | None:
        """Put an object of ``cls`` against one of ``walls``; returns its index or None."""
        if self.full:
            return None
        size, asset = size_asset or self.sized_asset(cls, role)
        for _ in range(self.max_tries):
            k = int(self.rng.choice(walls))
            half = self.along_range(k, size[1])
            if half < 0:
                continue
            box = self.wall_box(k, float(self.rng.uniform(-half, half)), size, self.wall_gap())
            idx = self.try_add(cls, box, asset, group)
            if idx is not None:
                return idx
        return None

    def place_anywhere(self, cls: str, role: str, z_top: float | None = None,
                       free_yaw: bool = False) -> int | None:
        """Put an object of ``cls`` at a random free spot on the floor (or hanging with its top at
        ``z_top``), yaw on the 90-degree grid unless ``free_yaw`` draws an off-grid one."""
        if self.full:
            return None
        size, asset = self.sized_asset(cls, role)
        x0, y0, x1, y1 = self.floor
        for _ in range(self.max_tries):
            yaw = self.grid_yaw()
            if free_yaw and self.rng.random() < self.free_yaw_prob:
                yaw = float(self.rng.uniform(-math.pi, math.pi))
            z = size[2] / 2 if z_top is None else z_top - size[2] / 2
            box = Box([self.rng.uniform(x0, x1), self.rng.uniform(y0, y1), z], size, yaw)
            idx = self.try_add(cls, box, asset)
            if idx is not None:
                return idx
        return None

    def grid_yaw(self) -> float:
        """A yaw on the 90-degree grid, radians in [-pi, pi)."""
        return [0.0, math.pi / 2, -math.pi, -math.pi / 2][int(self.rng.integers(4))]

    def place_on_top(self, base: int, cls: str, role: str, group: str | None = None,
                     size_asset=None) -> int | None:
        """Stand an object of ``cls`` on item ``base``: centred on it, its bottom = the base's top,
        its footprint shrunk to at most 90 % of the base's."""
        if self.full:
            return None
        b = self.items[base].box
        size, asset = size_asset or self.sized_asset(cls, role)
        size = np.array([min(size[0], 0.9 * b.size[0]), min(size[1], 0.9 * b.size[1]), size[2]])
        box = Box([b.centre[0], b.centre[1], b.top + size[2] / 2], size, b.yaw)
        return self.try_add(cls, box, asset, group)

    def local_box(self, anchor: Box, dx: float, dy: float, size: np.ndarray, yaw_offset: float,
                  z_bottom: float = 0.0) -> Box:
        """Box centred at (dx, dy) in the anchor's own frame, yaw = anchor yaw + ``yaw_offset``."""
        c, s = math.cos(anchor.yaw), math.sin(anchor.yaw)
        x = anchor.centre[0] + c * dx - s * dy
        y = anchor.centre[1] + s * dx + c * dy
        return Box([x, y, z_bottom + size[2] / 2], size, wrap_angle(anchor.yaw + yaw_offset))
