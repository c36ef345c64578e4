"""Procedural rooms: counts, floors, containment, no interpenetration, sets, determinism, splits."""

import math

import numpy as np
import pytest
import trimesh

from inc3d.assets import AssetDatabase, AssetRecord, normalise_to_unit_box
from teleop_sim.world.layouts.common import SIZE_PRIORS
from teleop_sim.world.layouts.geometry import boxes_interpenetrate, footprint_penetration, inside_floor
from teleop_sim.world.rooms import CATEGORIES, CATEGORY_SPECS, RoomConfig, generate_room, generate_split

#: class -> size role used to make a small box-mesh asset database (no asset library needed).
ROLE_OF = {"double_bed": "double_bed", "single_bed": "single_bed", "nightstand": "nightstand",
           "wardrobe": "wardrobe", "desk": "desk", "chair": "desk_chair", "lamp": "table_lamp",
           "pendant_lamp": "pendant_lamp", "sofa": "sofa", "armchair": "armchair",
           "coffee_table": "coffee_table", "corner_side_table": "side_table", "tv_stand": "tv_stand",
           "bookshelf": "bookshelf", "shelf": "shelf", "cabinet": "cabinet", "dining_table": "dining_table",
           "dining_chair": "dining_chair", "stool": "stool"}


def box_asset_database(per_class: int = 3, seed: int = 0, classes=None) -> AssetDatabase:
    """A tiny AssetDatabase of box meshes around the size priors' medians (8-dim random features)."""
    rng = np.random.default_rng(seed)
    recs, meshes = [], {}
    for cls, role in ROLE_OF.items():
        if classes is not None and cls not in classes:
            continue
        for i in range(per_class):
            ext = np.array(SIZE_PRIORS[role].median) * rng.uniform(0.8, 1.2, 3)
            mesh, native = normalise_to_unit_box(trimesh.creation.box(extents=ext))
            aid = f"{cls}-{i:02d}"
            recs.append(AssetRecord(aid, cls, int(rng.integers(3)), int(rng.integers(4)), native,
                                    rng.normal(size=8).astype(np.float32)))
            meshes[aid] = mesh
    return AssetDatabase(recs, meshes)


@pytest.fixture(scope="module")
def db():
    return box_asset_database()


@pytest.fixture(scope="module")
def rooms(db):
    return {c: generate_split(c, "train", 25, 3, db) for c in ("bedroom", "livingroom", "diningroom")}


def test_counts_and_floors_in_range(rooms):
    for cat, scenes in rooms.items():
        spec = CATEGORY_SPECS[cat]
        for s in scenes:
            assert s.room_type == cat
            assert spec.min_objects <= len(s) <= spec.max_objects, (s.scene_id, len(s))
            w, d = s.floor[2] - s.floor[0], s.floor[3] - s.floor[1]
            assert spec.floor_min[0] - 1e-9 <= w <= spec.floor_max[0] + 1e-9
            assert spec.floor_min[1] - 1e-9 <= d <= spec.floor_max[1] + 1e-9
    assert max(s.floor[2] - s.floor[0] for s in rooms["bedroom"]) <= 6.0
    assert max(s.floor[2] - s.floor[0] for s in rooms["livingroom"]) <= 12.0


def test_inside_and_no_interpenetration(rooms):
    cfg = RoomConfig()
    for scenes in rooms.values():
        for s in scenes:
            for i, a in enumerate(s.objects):
                assert inside_floor(a.box, s.floor), (s.scene_id, a.cls)
                assert a.box.bottom >= -1e-6 and a.box.top <= cfg.ceiling_height + 1e-6
                for b in s.objects[i + 1:]:
                    assert not boxes_interpenetrate(a.box, b.box), (s.scene_id, a.cls, b.cls)


def test_objects_carry_their_asset(rooms, db):
    for scenes in rooms.values():
        for s in scenes:
            for o in s.objects:
                rec = db[o.asset_id]
                assert rec.cls == o.cls
                np.testing.assert_array_equal(o.shape_feature, rec.feature)


def test_bedroom_regularities(rooms):
    pairs = lamps_on = 0
    for s in rooms["bedroom"]:
        beds = [o for o in s.objects if o.coarse == "bed"]
        assert len(beds) == 1
        bed = beds[0]
        ns = [o for o in s.objects if o.cls == "nightstand"]
        if len(ns) == 2 and ns[0].asset_id == ns[1].asset_id:
            pairs += 1
            d = [np.linalg.norm(n.box.centre[:2] - bed.box.centre[:2]) for n in ns]
            assert abs(d[0] - d[1]) < 0.01  # symmetric about the bed
        for lamp in (o for o in s.objects if o.cls == "lamp"):
            base = [n for n in ns if footprint_penetration(n.box.footprint(), lamp.box.footprint()) > 0.01]
            if base:
                assert abs(lamp.box.bottom - base[0].box.top) < 1e-9  # lamp bottom = nightstand top
                lamps_on += 1
        # the bed's head is against a wall: its back edge within 5 cm of the floor boundary
        back = bed.box.centre[:2] - 0.5 * bed.box.size[0] * np.array([math.cos(bed.box.yaw), math.sin(bed.box.yaw)])
        dist = min(back[0] - s.floor[0], s.floor[2] - back[0], back[1] - s.floor[1], s.floor[3] - back[1])
        assert dist < 0.06
    assert pairs >= 5 and lamps_on >= 5


def test_dining_chairs_share_one_asset(rooms):
    counts = []
    for s in rooms["diningroom"]:
        chairs = [o for o in s.objects if o.cls == "dining_chair"]
        tables = [o for o in s.objects if o.cls == "dining_table"]
        assert tables
        if len(tables) == 1 and chairs:
            assert len({c.asset_id for c in chairs}) == 1
            counts.append(len(chairs))
    assert counts and max(counts) <= 8 and 3 <= float(np.median(counts)) <= 6


def test_deterministic_and_disjoint_splits(db):
    a = generate_split("bedroom", "train", 4, 7, db)
    b = generate_split("bedroom", "train", 4, 7, db)
    assert [s.to_dict() for s in a] == [s.to_dict() for s in b]
    assert a[2].scene_id == "bedroom-train-00002"
    assert generate_split("bedroom", "train", 3, 7, db)[2].to_dict() == a[2].to_dict()  # independent of n
    val = generate_split("bedroom", "val", 4, 7, db)
    test = generate_split("bedroom", "test", 4, 7, db)
    keys = [tuple(np.round(s.floor, 3)) + tuple(np.round(s.objects[0].box.centre, 4)) for s in a + val + test]
    assert len(set(keys)) == len(keys)
    other = generate_split("bedroom", "train", 4, 8, db)
    assert [s.to_dict() for s in other] != [s.to_dict() for s in a]


def test_all_mixes_categories(db):
    scenes = generate_split("all", "val", 15, 0, db)
    assert {s.room_type for s in scenes} == {"bedroom", "livingroom", "diningroom"}
    assert scenes[0].scene_id == "all-val-00000"


def test_bad_input_names_choices(db):
    with pytest.raises(ValueError, match="unknown room category 'kitchen'.*bedroom, livingroom"):
        generate_room("kitchen", 0, db)
    with pytest.raises(ValueError, match="unknown split 'dev'"):
        generate_split("bedroom", "dev", 1, 0, db)
    with pytest.raises(ValueError, match="clearance must be >= 0, got -1"):
        RoomConfig(clearance=-1)
    with pytest.raises(KeyError, match="no bed"):
        generate_room("bedroom", 0, box_asset_database(classes={"sofa"}))
    assert CATEGORIES[-1] == "all"


def test_asset_extents_mode(db):
    s = generate_room("bedroom", 5, db, config=RoomConfig(size_mode="asset_extents"))
    for o in s.objects:
        if o.cls == "lamp":
            continue  # a lamp standing on something may be narrowed to its base
        ratio = o.box.size / db[o.asset_id].extents
        assert np.allclose(ratio, ratio[0])  # one per-room scale of the native extents


def test_with_the_procedural_asset_library():
    from teleop_sim.world.asset_library import build_asset_database

    lib = build_asset_database(0, per_class=1)
    for cat in ("bedroom", "livingroom", "diningroom"):
        for s in generate_split(cat, "val", 4, 0, lib):
            assert CATEGORY_SPECS[cat].min_objects <= len(s) <= CATEGORY_SPECS[cat].max_objects
            for i, a in enumerate(s.objects):
                assert lib[a.asset_id].cls == a.cls and inside_floor(a.box, s.floor)
                assert not any(boxes_interpenetrate(a.box, b.box) for b in s.objects[i + 1:])
