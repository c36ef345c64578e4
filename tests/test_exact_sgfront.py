"""Exact tests of SG-FRONT import/export: y-up <-> z-up on asymmetric non-zero values, ids that
are not positions (shuffled, non-contiguous keys), triplet direction, the floor node's exact
counts, and objects exactly on the floor rectangle's edge (inside: the test is inclusive)."""

import json

import numpy as np
import pytest

from inc3d.datasets.sgfront import read_sgfront_report, write_sgfront
from inc3d.graph import Box, Relation, Scene, SceneObject
from inc3d.vocab import PREDICATES

# scan with keys in shuffled order, ids 42, 7, 1001, 3 (floor); every param7 value distinct and non-zero
P7 = {"42": [0.6, 0.9, 1.4, 2.5, 0.1, -1.2, 0.7],       # on the floor's lower x and y edges
      "7": [1.1, 0.45, 0.35, 3.75, 0.2, 2.0, -2.9],      # inside
      "1001": [0.3, 1.7, 0.8, 1.5, 0.05, 3.5, 1.25]}     # z = 3.5 beyond the floor's 3.0: outside
CLASSES = {"1001": "lamp", "3": "floor", "42": "sofa", "7": "chair"}


def _write_files(tmp_path):
    pid = {name: i + 1 for i, name in enumerate(PREDICATES)}
    rels = [[42, 7, 1, PREDICATES[0]], [7, 1001, 15, PREDICATES[14]], [1001, 42, 4, PREDICATES[3]],
            [3, 42, 2, PREDICATES[1]], [7, 3, 2, PREDICATES[1]]]
    assert pid[PREDICATES[14]] == 15
    scan = {"scan": "Bedroom-77", "objects": CLASSES, "relationships": rels,
            "floor": {"x": [2.5, 4.0], "z": [-1.2, 3.0]}}
    boxes = {"Bedroom-77": {k: {"param7": v, "model_path": f"x/{k}-jid/raw_model.obj"} for k, v in P7.items()}}
    boxes["Bedroom-77"]["3"] = {"param7": [5, 0.01, 5, 0, 0, 0, 0]}
    rp, bp = tmp_path / "relationships_bedroom_test.json", tmp_path / "obj_boxes_bedroom_test.json"
    rp.write_text(json.dumps({"scans": [scan]}))
    bp.write_text(json.dumps(boxes))
    return rp, bp


def test_import_maps_yup_bottom_to_zup_centre_exactly(tmp_path):
    (scene,), report = read_sgfront_report(*_write_files(tmp_path))
    by = scene.object_by_id()
    assert sorted(by) == [7, 42, 1001]  # SG-FRONT ids kept, floor node 3 dropped
    for key, (sx, h, sz, x, yb, z, angle) in P7.items():
        o = by[int(key)]
        assert o.cls == CLASSES[key] and o.asset_id == f"{key}-jid"
        np.testing.assert_allclose(o.box.centre, [z, x, yb + h / 2], atol=1e-12)
        np.testing.assert_allclose(o.box.size, [sz, sx, h], atol=1e-12)
        assert o.box.yaw == pytest.approx(angle, abs=1e-12)
    # triplets are [subject, object, 1-based predicate]; the two floor edges are dropped
    assert [(r.subject, r.predicate, r.object) for r in scene.relations] == [(42, 0, 7), (7, 14, 1001), (1001, 3, 42)]
    assert (report.floor_nodes, report.floor_edges, report.objects, report.relations) == (1, 2, 3, 3)
    np.testing.assert_allclose(scene.floor, [-1.2, 2.5, 3.0, 4.0])  # z-up (xmin, ymin, xmax, ymax)
    assert report.outside_floor == 1  # 42 lies exactly on the edge (inside), 1001 beyond it


def test_export_param7_and_8points_follow_the_zup_box(tmp_path):
    objs = [SceneObject(58, "sofa", Box([-1.25, 2.5, 0.55], [1.4, 0.6, 0.9], 0.7), None, "a58"),
            SceneObject(6, "chair", Box([2.0, 3.75, 0.425], [0.35, 1.1, 0.45], -2.9), None, None)]
    scene = Scene("Bedroom-9", "bedroom", objs, [Relation(6, 9, 58)], [-2.0, 1.0, 3.0, 5.0])
    rp, bp = write_sgfront([scene], tmp_path, "bedroom", "val")
    boxes = json.loads(bp.read_text())["Bedroom-9"]
    rel = json.loads(rp.read_text())["scans"][0]
    assert rel["relationships"] == [[6, 58, 10, PREDICATES[9]]]
    assert rel["floor"] == {"x": [1.0, 5.0], "z": [-2.0, 3.0]}
    assert boxes["58"]["param7"] == pytest.approx([0.6, 0.9, 1.4, 2.5, 0.1, -1.25, 0.7], abs=1e-9)
    assert boxes["6"]["param7"] == pytest.approx([1.1, 0.45, 0.35, 3.75, 0.2, 2.0, -2.9], abs=1e-9)
    for o in objs:
        yup = np.array(boxes[str(o.id)]["8points"])
        zup = yup[:, [2, 0, 1]]  # (x, y, z)_yup -> (z, x, y)
        expected = o.box.corners()
        # same 8 corners (as sets): the rotation about +y by angle is the rotation about +z by yaw
        d = np.linalg.norm(zup[:, None] - expected[None], axis=-1)
        assert np.all(d.min(axis=1) < 1e-8) and np.all(d.min(axis=0) < 1e-8)
    (back,), _ = read_sgfront_report(rp, bp)
    for o in objs:
        b = back.object_by_id()[o.id]
        np.testing.assert_allclose(b.box.as_array(), o.box.as_array(), atol=1e-9)
    assert back.relations == [Relation(6, 9, 58)]



def test_skipped_classes_unknown_edges_and_asset_ids_counted_exactly(tmp_path):
    objects = {"12": "chair", "5": "spaceship", "40": "floor", "9": "table", "77": "spaceship"}
    rels = [[12, 5, 1, PREDICATES[0]], [77, 9, 2, PREDICATES[1]], [12, 9, 3, PREDICATES[2]],
            [40, 12, 4, PREDICATES[3]], [9, 12, 5, PREDICATES[4]]]
    boxes = {k: {"param7": [0.5, 0.8, 0.4, 1.0 + int(k), 0.0, 2.0, 0.1]} for k in objects}
    boxes["12"]["model_path"] = "meshes/abc123.ply"
    boxes["9"]["model_path"] = r"C:\data\3D-FUTURE\f00d-jid\raw_model.obj"
    boxes["300"] = {"param7": [1, 1, 1, 0, 0, 0, 0]}  # a box without a node
    rp, bp = tmp_path / "relationships_all_train.json", tmp_path / "obj_boxes_all_train.json"
    rp.write_text(json.dumps({"scans": [{"scan": "LivingDiningRoom-3", "objects": objects, "relationships": rels}]}))
    bp.write_text(json.dumps({"LivingDiningRoom-3": boxes}))
    (scene,), report = read_sgfront_report(rp, bp, skip_unknown=True)
    assert [o.id for o in scene.objects] == [9, 12]
    assert {o.id: o.asset_id for o in scene.objects} == {12: "abc123", 9: "f00d-jid"}
    assert scene.room_type == "livingroom"  # 'all' is not a room type: from the scan prefix
    assert report.unknown_classes == {"spaceship": 2}
    assert (report.unknown_edges, report.floor_nodes, report.floor_edges) == (2, 1, 1)
    assert (report.objects, report.relations, report.boxes_without_node) == (2, 2, 1)
    assert [(r.subject, r.predicate, r.object) for r in scene.relations] == [(12, 2, 9), (9, 4, 12)]
