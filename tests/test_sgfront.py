import json
import logging
import math

import numpy as np
import pytest

from inc3d.assets import AssetDatabase, AssetRecord
from inc3d.datasets.fake import fake_scene, fake_scenes
from inc3d.datasets.sgfront import (SGFrontError, UnknownClassError, box_from_param7, box_to_param7,
                                    eight_points, load_split, read_sgfront, read_sgfront_report,
                                    write_sgfront)
from inc3d.graph import Box, Relation, Scene, SceneObject
from inc3d.vocab import PREDICATES, VocabularyError

# The first two boxes of SG-FRONT.md's example (MasterBedroom-33296), verbatim.
BED_PARAM7 = [1.0406779999999998, 1.098808, 0.4491219999999996, -5.370314764104733, 0.0, -4.066067038275899, 0]
BED_8POINTS = [[-5.890653764104733, 0.0, -4.290628038275899], [-5.890653764104733, 0.0, -3.841506038275899],
               [-5.890653764104733, 1.098808, -4.290628038275899], [-5.890653764104733, 1.098808, -3.841506038275899],
               [-4.849975764104733, 0.0, -4.290628038275899], [-4.849975764104733, 0.0, -3.841506038275899],
               [-4.849975764104733, 1.098808, -4.290628038275899], [-4.849975764104733, 1.098808, -3.841506038275899]]
NIGHTSTAND_PARAM7 = [0.48633499999999996, 0.607177, 0.4845579999999998, -2.560559506120386, 0.0,
                     -4.061041670654544, 0]


def _real_like(tmp_path, extra_scan=None, boxes_extra=None, rel_extra=None):
    """Files shaped like SG-FRONT.md's example: 3 objects + a floor node, no extra keys."""
    rel = {"scans": [{
        "scan": "MasterBedroom-33296",
        "objects": {"1": "dressing_table", "2": "nightstand", "4": "double_bed", "8": "floor"},
        "relationships": [[4, 1, 10, "taller than"], [2, 8, 7, "standing on"], [1, 2, 1, "left"],
                          [8, 4, 8, "bigger than"], [4, 2, 14, "same super category as"]],
    }] + (extra_scan or [])}
    boxes = {"MasterBedroom-33296": {
        "1": {"param7": BED_PARAM7, "8points": BED_8POINTS, "scale": [1, 1, 1],
              "model_path": "/media/x/3D-FRONT/3D-FUTURE-model/1791e0c9-15fc-4fa9-80df-e73332ed6ce0/raw_model.obj"},
        "2": {"param7": NIGHTSTAND_PARAM7, "8points": [], "scale": [1, 1, 1],
              "model_path": "/media/x/3D-FRONT/3D-FUTURE-model/62319141-32fa-4353-b2ff-ec31ca232e3e/raw_model.obj"},
        "4": {"param7": [2.0, 1.0, 1.8, 0.5, 0.0, 1.0, math.pi / 2], "scale": [1, 1, 1], "model_path": ""},
        "scene_center": [-2.9265, 0.0, -2.7]}}
    for k, v in (rel_extra or {}).items():
        rel["scans"][0][k] = v
    boxes.update(boxes_extra or {})
    rp, bp = tmp_path / "relationships_bedroom_trainval.json", tmp_path / "obj_boxes_bedroom_trainval.json"
    rp.write_text(json.dumps(rel))
    bp.write_text(json.dumps(boxes))
    return rp, bp


# -- frame conversion ---------------------------------------------------------------------------

def test_param7_to_zup_follows_the_documented_mapping():
    box = box_from_param7(BED_PARAM7)
    # centre = (z, x, y_bottom + h/2); size = (sz, sx, h)
    np.testing.assert_allclose(box.centre, [-4.066067038275899, -5.370314764104733, 1.098808 / 2])
    np.testing.assert_allclose(box.size, [0.4491219999999996, 1.0406779999999998, 1.098808])
    assert box.yaw == 0.0 and box.bottom == pytest.approx(0.0)
    np.testing.assert_allclose(box_to_param7(box), BED_PARAM7, atol=1e-12)


def test_eight_points_match_the_published_example():
    np.testing.assert_allclose(eight_points(BED_PARAM7), BED_8POINTS, atol=1e-12)


def test_eight_points_agree_with_zup_corners_under_rotation():
    # y-up corners mapped to z-up by (x, y, z) -> (z, x, y) equal Box.corners() as sets
    p7 = [1.2, 0.8, 0.5, 0.3, 0.1, -2.0, 0.7]
    yup = np.array(eight_points(p7))
    zup = yup[:, [2, 0, 1]]
    corners = box_from_param7(p7).corners()
    d = np.linalg.norm(zup[:, None] - corners[None], axis=-1)
    assert np.all(d.min(axis=1) < 1e-12) and np.all(d.min(axis=0) < 1e-12)


def test_yaw_keeps_the_front_facing_forward():
    # an object rotated by a about +y_yup: its local +z (3D-FUTURE front) goes to (sin a, 0, cos a)_yup,
    # i.e. z-up (cos a, sin a, 0): the box's +x axis rotated by yaw a about +Z
    a = 0.9
    box = box_from_param7([1, 1, 2, 0, 0, 0, a])
    front_zup = np.array([math.cos(a), math.sin(a), 0.0])
    np.testing.assert_allclose(box.rotation() @ [1, 0, 0], front_zup, atol=1e-12)


# -- round trip ---------------------------------------------------------------------------------

def test_write_read_round_trip_is_lossless(tmp_path):
    scenes = fake_scenes(4, seed=7, n_objects=(0, 9), room_type="livingroom")
    for s in scenes:
        for o in s.objects[::2]:
            o.asset_id = f"{o.cls}-00{o.id % 3}"
    rp, bp = write_sgfront(scenes, tmp_path, "livingroom", "train")
    assert rp.name == "relationships_livingroom_train.json" and bp.name == "obj_boxes_livingroom_train.json"
    back = read_sgfront(rp, bp)
    assert [s.scene_id for s in back] == [s.scene_id for s in scenes]
    for a, b in zip(scenes, back):
        assert b.room_type == "livingroom"
        np.testing.assert_allclose(b.floor, a.floor, atol=1e-8)
        bo = b.object_by_id()
        assert sorted(bo) == sorted(o.id for o in a.objects)
        for o in a.objects:
            r = bo[o.id]
            assert r.cls == o.cls and r.asset_id == o.asset_id and r.shape_feature is None
            np.testing.assert_allclose(r.box.as_array(), o.box.as_array(), atol=1e-8)
        assert b.relations == a.relations
    # and the written bytes are a fixed point
    rp2, bp2 = write_sgfront(back, tmp_path / "again", "livingroom", "train")
    assert rp2.read_bytes() == rp.read_bytes() and bp2.read_bytes() == bp.read_bytes()


def test_writer_keeps_sgfront_keys_and_adds_ours(tmp_path):
    obj = SceneObject(3, "double_bed", Box([1.0, 2.0, 0.5], [2.0, 1.6, 1.0], 0.25), None, "bed-007")
    lamp = SceneObject(5, "lamp", Box([0.0, 0.0, 0.2], [0.3, 0.3, 0.4], -0.0))
    scene = Scene("Bedroom-1", "bedroom", [obj, lamp], [Relation(3, 7, 5)], [-1, -1, 3, 4])
    rp, bp = write_sgfront([scene], tmp_path, "bedroom", "test")
    rel, boxes = json.loads(rp.read_text()), json.loads(bp.read_text())
    scan = rel["scans"][0]
    assert scan["scan"] == "Bedroom-1" and scan["objects"] == {"3": "double_bed", "5": "lamp"}
    assert scan["relationships"] == [[3, 5, 8, "bigger than"]]
    assert scan["room_type"] == "bedroom" and scan["floor"] == {"x": [-1.0, 4.0], "z": [-1.0, 3.0]}
    b = boxes["Bedroom-1"]["3"]
    assert b["param7"] == [1.6, 1.0, 2.0, 2.0, 0.0, 1.0, 0.25]
    assert b["scale"] == [1, 1, 1] and b["asset_id"] == "bed-007"
    assert b["model_path"] == "assets/meshes/bed-007.ply" and len(b["8points"]) == 8
    assert boxes["Bedroom-1"]["5"]["model_path"] is None and "asset_id" not in boxes["Bedroom-1"]["5"]
    assert boxes["Bedroom-1"]["scene_center"] == [1.5, 0.0, 1.0]
    assert "-0.0" not in bp.read_text()


def test_writer_rejects_bad_names_and_duplicate_scenes(tmp_path):
    s = fake_scene(0, 2)
    with pytest.raises(ValueError, match="split must be a plain name.*got '../x'"):
        write_sgfront([s], tmp_path, "bedroom", "../x")
    with pytest.raises(ValueError, match="scene ids must be unique.*fake-0-2"):
        write_sgfront([s, s], tmp_path, "bedroom", "train")
    s.objects[1].box.centre[2] = float("nan")
    with pytest.raises(ValueError, match="scene 'fake-0-2' object 1: box must be finite"):
        write_sgfront([s], tmp_path, "bedroom", "train")


# -- real-shaped import ---------------------------------------------------------------------------

def test_real_shaped_file_imports_with_floor_dropped(tmp_path, caplog):
    rp, bp = _real_like(tmp_path)
    with caplog.at_level(logging.INFO, logger="inc3d.datasets.sgfront"):
        scenes, report = read_sgfront_report(rp, bp)
    assert "dropped 1 floor nodes (2 edges)" in caplog.text
    (scene,) = scenes
    assert scene.scene_id == "MasterBedroom-33296" and scene.room_type == "bedroom"
    assert [o.id for o in scene.objects] == [1, 2, 4]
    assert [o.cls for o in scene.objects] == ["dressing_table", "nightstand", "double_bed"]
    assert [o.asset_id for o in scene.objects] == ["1791e0c9-15fc-4fa9-80df-e73332ed6ce0",
                                                   "62319141-32fa-4353-b2ff-ec31ca232e3e", None]
    # triplet order is [subject, object, predicate_id (1-based), name]
    assert scene.relations == [Relation(4, PREDICATES.index("taller than"), 1), Relation(1, 0, 2),
                               Relation(4, PREDICATES.index("same super category as"), 2)]
    assert (report.floor_nodes, report.floor_edges, report.objects, report.relations) == (1, 2, 3, 3)
    # floor from footprints: bounding rectangle of every footprint corner
    pts = np.concatenate([o.box.footprint() for o in scene.objects])
    np.testing.assert_allclose(scene.floor, [*pts.min(axis=0), *pts.max(axis=0)])
    # the rotated bed (yaw pi/2): its 1.8 m depth now lies along world y
    bed = scene.object_by_id()[4]
    np.testing.assert_allclose(bed.box.centre, [1.0, 0.5, 0.5])
    np.testing.assert_allclose(np.ptp(bed.box.corners(), axis=0), [2.0, 1.8, 1.0], atol=1e-12)


def test_unknown_class_raises_naming_scan_or_is_skipped(tmp_path):
    rp, bp = _real_like(tmp_path, extra_scan=[{
        "scan": "Bedroom-77", "objects": {"1": "sofa_bed", "2": "lamp"},
        "relationships": [[1, 2, 5, "close by"]]}],
        boxes_extra={"Bedroom-77": {"1": {"param7": [1, 1, 1, 0, 0, 0, 0]}, "2": {"param7": [1, 1, 1, 3, 0, 0, 0]}}})
    with pytest.raises(VocabularyError, match="scan 'Bedroom-77' object 1: unknown object class 'sofa_bed'"):
        read_sgfront(rp, bp)
    with pytest.raises(UnknownClassError) as info:
        read_sgfront(rp, bp)
    assert info.value.scan == "Bedroom-77" and info.value.name == "sofa_bed"
    scenes, report = read_sgfront_report(rp, bp, skip_unknown=True)
    assert [len(s) for s in scenes] == [3, 1]
    assert report.unknown_classes == {"sofa_bed": 1} and report.unknown_edges == 1
    assert scenes[1].relations == []


def test_box_without_param7_names_scan_and_object(tmp_path):
    rp, bp = _real_like(tmp_path, boxes_extra={})
    data = json.loads(bp.read_text())
    del data["MasterBedroom-33296"]["2"]["param7"]
    bp.write_text(json.dumps(data))
    with pytest.raises(SGFrontError, match="scan 'MasterBedroom-33296' object 2: box has no 'param7'"):
        read_sgfront(rp, bp)
    data["MasterBedroom-33296"]["2"]["param7"] = [1, 2, 3]
    bp.write_text(json.dumps(data))
    with pytest.raises(SGFrontError, match="object 2: 'param7' must be 7 finite numbers.*got \\[1, 2, 3\\]"):
        read_sgfront(rp, bp)
    del data["MasterBedroom-33296"]["2"]
    bp.write_text(json.dumps(data))
    with pytest.raises(SGFrontError, match="scan 'MasterBedroom-33296' object 2 \\(nightstand\\) has no box"):
        read_sgfront(rp, bp)


def test_scans_missing_from_one_file_are_reported(tmp_path, caplog):
    rp, bp = _real_like(tmp_path, extra_scan=[{"scan": "Bedroom-9", "objects": {"1": "lamp"}, "relationships": []}],
                        boxes_extra={"Library-3": {"1": {"param7": [1, 1, 1, 0, 0, 0, 0]}}})
    with caplog.at_level(logging.WARNING, logger="inc3d.datasets.sgfront"):
        scenes, report = read_sgfront_report(rp, bp)
    assert [s.scene_id for s in scenes] == ["MasterBedroom-33296"]
    assert report.only_in_relationships == ["Bedroom-9"] and report.only_in_boxes == ["Library-3"]
    assert "1 scans without boxes (e.g. Bedroom-9)" in caplog.text
    assert "1 scans without relationships (e.g. Library-3)" in caplog.text


def test_bad_triplets_and_layouts(tmp_path):
    cases = [
        ({"relationships": [[1, 2, 16, "left"]]}, "predicate id 16; expected 1..15"),
        ({"relationships": [[1, 2, 2, "left"]]}, "predicate id 2 is 'right', not 'left'"),
        ({"relationships": [[1, 9, 1, "left"]]}, "names object 9, which is not in 'objects'"),
        ({"relationships": [[1, 2]]}, "must be \\[subject, object, predicate_id, name\\], got \\[1, 2\\]"),
        ({"relationships": [[2, 2, 1, "left"]]}, "links object 2 to itself"),
        ({"floor": [0, 0, 1, 1]}, "'floor' must be \\{\"x\": \\[min, max\\], \"z\": \\[min, max\\]\\}"),
        ({"room_type": "garage"}, "room_type must be one of .*got 'garage'"),
    ]
    for extra, match in cases:
        rp, bp = _real_like(tmp_path, rel_extra=extra)
        with pytest.raises(SGFrontError, match=match):
            read_sgfront(rp, bp)
    bad = tmp_path / "relationships_x_y.json"
    bad.write_text(json.dumps([1, 2]))
    with pytest.raises(SGFrontError, match="expected an object with a 'scans' list, got list"):
        read_sgfront(bad, bp)
    bad.write_text("{not json")
    with pytest.raises(SGFrontError, match="not valid JSON"):
        read_sgfront(bad, bp)


def test_objects_outside_the_floor_are_accepted_and_counted(tmp_path):
    rp, bp = _real_like(tmp_path, rel_extra={"floor": {"x": [-6.0, 0.0], "z": [-5.0, 0.0]}, "room_type": "library"})
    scenes, report = read_sgfront_report(rp, bp)
    assert len(scenes[0]) == 3 and report.outside_floor == 1  # the bed at x=0.5 (y-up)
    assert scenes[0].room_type == "library"
    np.testing.assert_allclose(scenes[0].floor, [-5.0, -6.0, 0.0, 0.0])


# -- shape features from an asset database -------------------------------------------------------

def _db():
    recs = [AssetRecord("double_bed-000", "double_bed", 0, 0, [2.0, 1.6, 1.0], np.full(4, 1.0)),
            AssetRecord("double_bed-001", "double_bed", 0, 0, [1.8, 2.0, 1.0], np.full(4, 2.0)),
            AssetRecord("lamp-000", "lamp", 1, 1, [0.3, 0.3, 0.5], np.full(4, 3.0))]
    return AssetDatabase(recs)


def test_read_fills_shape_features_by_id_then_best_fit(tmp_path):
    bed = SceneObject(1, "double_bed", Box([0, 0, 0.5], [1.8, 2.0, 1.0]), None, "double_bed-000")
    bed2 = SceneObject(2, "double_bed", Box([3, 0, 0.5], [1.85, 2.05, 1.0]))  # no asset: best fit -> 001
    lamp = SceneObject(3, "ceiling_lamp", Box([0, 3, 2.5], [0.3, 0.3, 0.4]), None, "not-in-db")  # same coarse
    desk = SceneObject(4, "desk", Box([3, 3, 0.4], [0.6, 1.2, 0.8]))  # no desk asset at all
    rp, bp = write_sgfront([Scene("r", "bedroom", [bed, bed2, lamp, desk], [])], tmp_path, "bedroom", "val")
    scenes, report = read_sgfront_report(rp, bp, assets=_db())
    got = scenes[0].object_by_id()
    assert got[1].asset_id == "double_bed-000" and got[1].shape_feature.tolist() == [1.0] * 4
    assert got[2].asset_id == "double_bed-001" and got[2].shape_feature.tolist() == [2.0] * 4
    assert got[3].asset_id == "lamp-000" and got[3].shape_feature.tolist() == [3.0] * 4
    assert got[4].asset_id is None and got[4].shape_feature is None
    assert (report.assets_by_id, report.assets_best_fit, report.assets_missing) == (1, 2, 1)
    assert got[1].shape_feature.dtype == np.float32


# -- load_split ----------------------------------------------------------------------------------

def test_load_split_reads_and_reports_missing_files(tmp_path):
    scenes = fake_scenes(2, seed=1, n_objects=4, room_type="diningroom")
    write_sgfront(scenes, tmp_path, "diningroom", "train")
    back = load_split(tmp_path, "diningroom", "train")
    assert [s.scene_id for s in back] == [s.scene_id for s in scenes]
    with pytest.raises(FileNotFoundError, match="relationships_diningroom_test.json does not exist.*"
                                                "\\['diningroom_train'\\]"):
        load_split(tmp_path, "diningroom", "test")


def test_room_type_from_file_name_or_scan_prefix(tmp_path):
    rp, bp = _real_like(tmp_path)
    all_rp = tmp_path / "relationships_all_test.json"
    data = json.loads(rp.read_text())
    data["scans"][0]["scan"] = "LivingDiningRoom-5"
    all_rp.write_text(json.dumps(data))
    boxes = json.loads(bp.read_text())
    boxes["LivingDiningRoom-5"] = boxes.pop("MasterBedroom-33296")
    bp.write_text(json.dumps(boxes))
    assert read_sgfront(all_rp, bp)[0].room_type == "livingroom"
