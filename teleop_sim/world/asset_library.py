"""The procedural asset library: parametric furniture meshes -> :class:`inc3d.assets.AssetDatabase`.

Every fine class the synthetic world uses (:data:`WORLD_CLASSES`) has a family of parametric
meshes (:mod:`teleop_sim.world.meshes`): the structure (backs, legs, arms, doors, shelves,
shades ...) is picked by a variant index and the proportions are drawn from a seeded generator.
Asset ``i`` of class ``c`` is variant ``i % n_variants`` of ``c``'s family, with its own
generator ``default_rng([seed, crc32(c), i])``, so the records of one class do not change when
classes are added or ``per_class`` grows.

Each record carries:

- ``asset_id`` ``"<class>-<ii>"`` (e.g. ``"dining_chair-03"``),
- ``extents``: native size in metres (depth x, width y, height z), front faces +x,
- ``style_id`` in ``range(N_STYLES)`` and ``material_id`` in ``range(N_MATERIALS)``, drawn per
  asset from a generator of their own (several assets share each id, across classes too; the
  world derives "same style as" / "same material as" from them),
- the unit-box mesh (:func:`inc3d.assets.normalise_to_unit_box`) and its shape feature
  (:func:`inc3d.shape_features.compute_shape_feature`).

The same seed gives the same records and the same mesh bytes.
"""

from __future__ import annotations

import zlib
from typing import Iterable

import numpy as np
import trimesh

from inc3d.assets import AssetDatabase, AssetRecord, normalise_to_unit_box
from inc3d.shape_features import compute_shape_feature
from inc3d.vocab import FINE_TO_COARSE
from teleop_sim.world.meshes import Family, beds, lighting, seating, shelving, storage, tables

#: Fine classes the synthetic world places; each has a family of 10 structural variants.
WORLD_CLASSES: tuple[str, ...] = (
    "double_bed", "single_bed", "nightstand", "wardrobe", "desk", "chair", "lamp", "pendant_lamp",
    "sofa", "armchair", "coffee_table", "corner_side_table", "tv_stand", "bookshelf", "shelf",
    "cabinet", "dining_table", "dining_chair", "stool",
    # further SG-FRONT classes the room layouts place when the library has them
    "kids_bed", "ceiling_lamp", "wine_cabinet", "console_table", "dressing_table", "dressing_chair",
    "round_end_table",
)

#: Number of distinct style ids and material ids.
N_STYLES = 6
N_MATERIALS = 8

#: Assets per class built by default: None = one per structural variant of the class's family
#: (10 for every family), so that every default asset has a structure of its own.
DEFAULT_PER_CLASS: int | None = None

FAMILIES: dict[str, Family] = {}
for _module in (beds, seating, tables, storage, shelving, lighting):
    FAMILIES.update(_module.FAMILIES)

_missing = [c for c in WORLD_CLASSES if c not in FAMILIES]
if _missing:  # a programming error in this package, not user input
    raise RuntimeError(f"WORLD_CLASSES without a mesh family: {_missing}")
_unknown = [c for c in FAMILIES if c not in FINE_TO_COARSE]
if _unknown:
    raise RuntimeError(f"mesh families for classes outside the SG-FRONT vocabulary: {_unknown}")


class AssetLibraryError(ValueError):
    """A bad argument to the asset library (unknown class, bad count)."""


def _family(cls: str) -> Family:
    try:
        return FAMILIES[cls]
    except KeyError:
        raise AssetLibraryError(
            f"no mesh family for class {cls!r}; expected one of: {', '.join(sorted(FAMILIES))}") from None


def asset_id(cls: str, index: int) -> str:
    """The id of asset ``index`` of class ``cls``, e.g. ``asset_id("dining_chair", 3) == "dining_chair-03"``."""
    return f"{cls}-{index:02d}"


def asset_mesh(cls: str, index: int, seed: int = 0) -> trimesh.Trimesh:
    """Asset ``index`` of class ``cls`` at native size in metres (front +x, standing on z = 0).

    Args:
        cls: a class with a family (see :data:`FAMILIES`).
        index: asset number within the class (>= 0); variant ``index % n_variants``.
        seed: library seed.
    """
    family = _family(cls)
    if not isinstance(index, (int, np.integer)) or index < 0:
        raise AssetLibraryError(f"asset index must be an integer >= 0, got {index!r}")
    rng = np.random.default_rng([int(seed), zlib.crc32(cls.encode()), int(index), 0])
    return family.build(rng, int(index) % len(family.variants))


def asset_tags(cls: str, index: int, seed: int = 0) -> tuple[int, int]:
    """(style_id, material_id) of asset ``index`` of class ``cls``, drawn independently of its shape."""
    _family(cls)
    rng = np.random.default_rng([int(seed), zlib.crc32(cls.encode()), int(index), 1])
    return int(rng.integers(N_STYLES)), int(rng.integers(N_MATERIALS))


def build_asset_database(seed: int = 0, per_class: int | None = DEFAULT_PER_CLASS,
                         classes: Iterable[str] | None = None) -> AssetDatabase:
    """Build the procedural asset library.

    Args:
        seed: library seed; the same seed gives the same records and mesh bytes.
        per_class: assets per class (>= 1), or None for one per variant of each family (every
            family has at least 8). Beyond the variant count, variants repeat with other
            proportions (asset ``i`` is variant ``i % n_variants``).
        classes: fine classes to build; default :data:`WORLD_CLASSES`.

    Returns:
        An in-memory :class:`AssetDatabase` (meshes held in memory; ``save`` writes them) whose
        ``library`` is ``{"seed", "per_class"}`` (plus ``"classes"`` when not the default ones).
    """
    if per_class is not None and (not isinstance(per_class, (int, np.integer)) or per_class < 1):
        raise AssetLibraryError(f"per_class must be an integer >= 1, got {per_class!r}")
    classes = tuple(WORLD_CLASSES if classes is None else classes)
    for cls in classes:
        _family(cls)
    if len(set(classes)) != len(classes):
        raise AssetLibraryError(f"classes must not repeat, got {list(classes)}")
    records, meshes = [], {}
    for cls in classes:
        count = len(FAMILIES[cls].variants) if per_class is None else int(per_class)
        for i in range(count):
            unit, extents = normalise_to_unit_box(asset_mesh(cls, i, seed))
            style, material = asset_tags(cls, i, seed)
            aid = asset_id(cls, i)
            records.append(AssetRecord(aid, cls, style, material, extents, compute_shape_feature(unit)))
            meshes[aid] = unit
    library = {"seed": int(seed), "per_class": None if per_class is None else int(per_class)}
    if tuple(classes) != tuple(WORLD_CLASSES):
        library["classes"] = list(classes)
    return AssetDatabase(records, meshes, library=library)
