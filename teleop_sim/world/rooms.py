"""Procedural rooms per category and deterministic train/val/test splits.

A room is a floor rectangle centred on the origin (floor at z = 0, ceiling at
:attr:`RoomConfig.ceiling_height`) filled by the category's layout
(:mod:`teleop_sim.world.layouts`) through rejection sampling with bounded retries: every object
lies inside the floor rectangle and under the ceiling, and no two boxes share volume (boxes at
overlapping heights keep :attr:`RoomConfig.clearance` of footprint gap; a lamp standing on a
nightstand or a pendant lamp above a table touch or clear it vertically). Object counts and floor
sizes follow SG-FRONT / ``../shared/REAL_STATS.md`` (see :data:`CATEGORY_SPECS`), objects carry the
``asset_id`` and ``shape_feature`` of their asset, and relations come from
:func:`teleop_sim.world.relations.derive_relations`.

Seeds: :func:`generate_room` draws everything from ``numpy.random.default_rng(seed)``;
:func:`generate_split` derives room ``i`` of a split from
``SeedSequence([seed, SPLIT_KEYS[split], CATEGORY_KEYS[category], i])``, so splits are disjoint
and fixed by the seed, and room ``i`` does not depend on ``n``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from inc3d.assets import AssetDatabase
from inc3d.graph import Scene, SceneObject

from teleop_sim.world.layouts.bedroom import layout_bedroom
from teleop_sim.world.layouts.common import Placer, RestartRoom
from teleop_sim.world.layouts.diningroom import layout_diningroom
from teleop_sim.world.layouts.livingroom import layout_livingroom
from teleop_sim.world.categories import CATEGORIES, SPLITS
from teleop_sim.world.relations import RelationConfig, derive_relations

SPLIT_KEYS = {"train": 0, "val": 1, "test": 2}
CATEGORY_KEYS = {c: i for i, c in enumerate(CATEGORIES)}


@dataclass(frozen=True)
class CategorySpec:
    """How a room category is drawn.

    Attributes:
        layout: function filling a :class:`Placer` with the room's furniture.
        floor_median: (x, y) metres, median floor size.
        floor_sigma: log-space standard deviation of each floor side.
        floor_min: (x, y) metres, smallest floor.
        floor_max: (x, y) metres, largest floor.
        min_objects, max_objects: object count range (a room outside it is redrawn / capped).
        mix_weight: share of this category in ``all``.
    """

    layout: Callable[[Placer], None]
    floor_median: tuple[float, float]
    floor_sigma: float
    floor_min: tuple[float, float]
    floor_max: tuple[float, float]
    min_objects: int
    max_objects: int
    mix_weight: float


#: Category registry; floors and counts from REAL_STATS.md (3D-FRONT test rooms) within
#: SG-FRONT's ranges (bedrooms 3-13 objects up to 6 x 6 m; living/dining 3-21 up to 12 x 12 m).
CATEGORY_SPECS: dict[str, CategorySpec] = {
    "bedroom": CategorySpec(layout_bedroom, (3.6, 3.6), 0.16, (2.8, 2.8), (5.9, 6.0), 3, 13, 162),
    "livingroom": CategorySpec(layout_livingroom, (4.9, 5.6), 0.28, (3.4, 3.4), (11.8, 10.9), 3, 21, 83),
    "diningroom": CategorySpec(layout_diningroom, (3.7, 3.6), 0.2, (2.8, 2.8), (7.1, 6.0), 3, 21, 69),
}


@dataclass(frozen=True)
class RoomConfig:
    """Knobs of the room generator."""

    ceiling_height: float = 2.8  # metres; hanging lamps touch it, nothing pokes through
    clearance: float = 0.02  # metres of footprint gap between boxes at overlapping heights
    max_object_tries: int = 40  # proposals per object before it is dropped
    max_room_tries: int = 30  # redraws of a room whose required objects do not fit
    size_mode: str = "class_distribution"  # or "asset_extents" (see layouts.common)
    free_yaw_prob: float = 0.25  # chance that a free-standing lamp/armchair gets an off-grid yaw
    relations: RelationConfig = field(default_factory=RelationConfig)

    def __post_init__(self):
        if self.ceiling_height < 2.0:
            raise ValueError(f"ceiling_height must be >= 2.0 m, got {self.ceiling_height}")
        if self.clearance < 0:
            raise ValueError(f"clearance must be >= 0, got {self.clearance}")
        if self.max_object_tries < 1 or self.max_room_tries < 1:
            raise ValueError(f"max_object_tries and max_room_tries must be >= 1, got "
                             f"{self.max_object_tries} and {self.max_room_tries}")
        if self.size_mode not in ("class_distribution", "asset_extents"):
            raise ValueError(f"size_mode must be 'class_distribution' or 'asset_extents', got {self.size_mode!r}")
        if not 0 <= self.free_yaw_prob <= 1:
            raise ValueError(f"free_yaw_prob must be in [0, 1], got {self.free_yaw_prob}")


def _check_category(category: str, allow_all: bool = True) -> None:
    choices = CATEGORIES if allow_all else tuple(CATEGORY_SPECS)
    if category not in choices:
        raise ValueError(f"unknown room category {category!r}; expected one of: {', '.join(choices)}")


def _floor(spec: CategorySpec, rng: np.random.Generator) -> np.ndarray:
    sides = np.array(spec.floor_median) * np.exp(rng.normal(0.0, spec.floor_sigma, 2))
    sides = np.clip(sides, spec.floor_min, spec.floor_max)
    sides = np.round(sides, 2)
    return np.array([-sides[0] / 2, -sides[1] / 2, sides[0] / 2, sides[1] / 2])


def generate_room(category: str, seed: int, assets: AssetDatabase, scene_id: str | None = None,
                  config: RoomConfig | None = None) -> Scene:
    """One procedural room.

    Args:
        category: one of :data:`CATEGORIES`; ``all`` draws one of the three by ``mix_weight``.
        seed: everything is drawn from ``numpy.random.default_rng(seed)``.
        assets: the database objects are drawn from (needs at least a bed class for bedrooms,
            a sofa or table for living rooms, a dining table for dining rooms).
        scene_id: the scene's name (default ``f"{category}-{seed}"``).
        config: generator knobs; :class:`RoomConfig` defaults when None.

    Returns:
        a :class:`inc3d.graph.Scene` with ``room_type`` the drawn category, object ids
        0..n-1 in placement order, and derived relations.

    Raises:
        ValueError: unknown category; RuntimeError: no valid room in ``max_room_tries``.
    """
    _check_category(category)
    config = config or RoomConfig()
    rng = np.random.default_rng(seed)
    if category == "all":
        names = list(CATEGORY_SPECS)
        w = np.array([CATEGORY_SPECS[c].mix_weight for c in names], dtype=np.float64)
        category = names[int(rng.choice(len(names), p=w / w.sum()))]
    spec = CATEGORY_SPECS[category]
    for _ in range(config.max_room_tries):
        placer = Placer(rng=rng, assets=assets, floor=_floor(spec, rng), ceiling=config.ceiling_height,
                        clearance=config.clearance, max_tries=config.max_object_tries,
                        max_objects=spec.max_objects, size_mode=config.size_mode,
                        free_yaw_prob=config.free_yaw_prob)
        try:
            spec.layout(placer)
        except RestartRoom:
            continue
        if len(placer.items) < spec.min_objects:
            continue
        objects = [SceneObject(i, it.cls, it.box, it.asset.feature.copy(), it.asset.asset_id)
                   for i, it in enumerate(placer.items)]
        relations = derive_relations(objects, assets, config.relations)
        return Scene(scene_id or f"{category}-{seed}", category, objects, relations, placer.floor)
    raise RuntimeError(f"no valid {category} room in {config.max_room_tries} tries (seed {seed}); "
                       f"the asset database may lack the classes the layout needs: has {assets.classes}")


def room_seed(category: str, split: str, index: int, seed: int) -> np.random.SeedSequence:
    """The seed of room ``index`` of a split (disjoint across splits and categories)."""
    return np.random.SeedSequence([int(seed), SPLIT_KEYS[split], CATEGORY_KEYS[category], int(index)])


def generate_split(category: str, split: str, n: int, seed: int, assets: AssetDatabase,
                   config: RoomConfig | None = None) -> list[Scene]:
    """``n`` rooms of one split, named ``f"{category}-{split}-{i:05d}"``.

    Args:
        category: one of :data:`CATEGORIES` (``all`` mixes them and sets each ``room_type``).
        split: ``train``, ``val`` or ``test``.
        n: number of rooms (>= 0).
        seed: dataset seed; the same seed gives the same rooms, and the splits never share one.
        assets: the asset database.
    """
    _check_category(category)
    if split not in SPLIT_KEYS:
        raise ValueError(f"unknown split {split!r}; expected one of: {', '.join(SPLITS)}")
    if int(n) < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    return [generate_room(category, room_seed(category, split, i, seed), assets,
                          scene_id=f"{category}-{split}-{i:05d}", config=config) for i in range(int(n))]
