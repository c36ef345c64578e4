"""3DSSG / 3RScan import: hand-written fixtures in the published layout, exact mapping and counts."""

import json
import math

import numpy as np
import pytest

from inc3d.datasets.sgfront import load_split
from inc3d.datasets.threedssg import (CLASS_MAP, DROPPED_PREDICATES, PREDICATE_MAP, RELATIONSHIPS_3DSSG,
                                      ThreeDSSGError, ThreeDSSGImportWarning, mapping_table, obb_to_box,
                                      read_3dssg)
from inc3d.graph import Relation
from inc3d.vocab import FINE_CLASSES, PREDICATE_INDEX

C30, S30 = math.cos(math.radians(30)), math.sin(math.radians(30))
C15, S15 = math.cos(math.radians(15)), math.sin(math.radians(15))


def _obb(centroid, lengths, axes):
    return {"centroid": centroid, "axesLengths": lengths, "normalizedAxes": [v for a in axes for v in a],
            "max": [0, 0, 0], "min": [0, 0, 0]}


def _group(oid, label, obb=None):
    g = {"id": oid, "objectId": oid, "label": label, "segments": [oid * 10, oid * 10 + 1], "index": oid - 1}
    if obb is not None:
        g["obb"] = obb
    return g


@pytest.fixture
def release(tmp_path):
    """objects.json + relationships.json (3DSSG.zip layout) and one 3RScan scan directory."""
    objects = {"scans": [
        {"scan": "a1b2-scan", "objects": [
            {"global_id": "188", "id": "1", "label": "floor", "ply_color": "#aec7e8", "affordances": ["walking on"],
             "attributes": {"material": ["wooden"]}},
            {"global_id": "2", "id": "2", "label": "wall", "ply_color": "#ff0000"},
            {"global_id": "41", "id": "5", "label": "bed", "ply_color": "#00ff00"},
            {"global_id": "77", "id": "7", "label": "nightstand"},
            {"global_id": "5", "id": "12", "label": "chair"},
            {"global_id": "91", "id": "20", "label": "pillow"},
            {"global_id": "13", "id": "33", "label": "lamp"}]},
        {"scan": "c3d4", "objects": [{"global_id": "5", "id": "1", "label": "chair"}]}]}
    relationships = {"scans": [
        {"scan": "a1b2-scan", "relationships": [
            [5, 1, 15, "standing on"],        # to the floor: a dropped class
            [7, 5, 2, "left"],
            [12, 5, 6, "close by"],
            [7, 5, 1, "supported by"],        # -> standing on
            [7, 5, 15, "standing on"],        # the same SG-FRONT triple again: merged
            [12, 7, 10, "higher than"],       # no SG-FRONT counterpart
            [12, 99, 2, "left"],              # 99 is not in objects.json: dangling
            [12, 33, 3, "right"],             # 33 has no obb: dangling
            [5, 7, 77, "floating near"],      # foreign predicate
            [7, 12, 4, "left"],               # id 4 is 'front' in the full release: mapped by name, counted
            [12, 7, 32, "same object type"],  # -> same super category as
            [20, 5, 16, "lying on"],          # from a pillow: a dropped class
        ]},
        {"scan": "c3d4", "relationships": []},   # no scan directory
        {"scan": "e5f6", "relationships": []},   # not in objects.json
    ]}
    semseg = {"scene_id": "a1b2-scan", "segGroups": [
        _group(1, "floor", _obb([2.0, 1.5, 0.49], [4.0, 3.0, 0.02], [[1, 0, 0], [0, 1, 0], [0, 0, 1]])),
        _group(2, "wall", _obb([0.0, 1.5, 1.5], [0.1, 3.0, 2.0], [[1, 0, 0], [0, 1, 0], [0, 0, 1]])),
        _group(5, "bed", _obb([2.0, 1.0, 0.75], [2.0, 1.6, 0.5], [[C30, S30, 0], [-S30, C30, 0], [0, 0, 1]])),
        _group(7, "nightstand", _obb([0.5, 0.5, 0.8], [0.6, 0.45, 0.5], [[0, 0, 1], [1, 0, 0], [0, 1, 0]])),
        _group(12, "chair", _obb([3.0, 2.0, 0.95], [0.5, 0.55, 0.9], [[1, 0, 0], [0, C15, S15], [0, -S15, C15]])),
        _group(20, "pillow", _obb([2.0, 1.0, 1.05], [0.5, 0.3, 0.1], [[1, 0, 0], [0, 1, 0], [0, 0, 1]])),
        _group(33, "lamp"),  # no obb
    ]}
    (tmp_path / "3DSSG").mkdir()
    (tmp_path / "3DSSG" / "objects.json").write_text(json.dumps(objects))
    (tmp_path / "3DSSG" / "relationships.json").write_text(json.dumps(relationships))
    (tmp_path / "3RScan" / "a1b2-scan").mkdir(parents=True)
    (tmp_path / "3RScan" / "a1b2-scan" / "semseg.v2.json").write_text(json.dumps(semseg))
    return tmp_path


def _read(root, **kw):
    return read_3dssg(root / "3DSSG" / "relationships.json", root / "3DSSG" / "objects.json", root / "3RScan", **kw)


def test_import_maps_classes_predicates_and_boxes_exactly(release):
    with pytest.warns(ThreeDSSGImportWarning, match=r"foreign predicates: 1 \('77/floating near' 1\).*"
                                                    r"dangling relations \(absent object\): 2"):
        scenes, rep = _read(release, room_type="bedroom")
    assert [s.scene_id for s in scenes] == ["a1b2-scan"] and scenes[0].room_type == "bedroom"
    sc = scenes[0]
    by = sc.object_by_id()
    assert {i: o.cls for i, o in by.items()} == {5: "double_bed", 7: "nightstand", 12: "chair"}
    bed, stand, chair = by[5].box, by[7].box, by[12].box
    # bed: x = the shorter horizontal axis (1.6 m, pointing at 120 deg) -> yaw -60 deg (modulo 180)
    assert bed.size.tolist() == [1.6, 2.0, 0.5] and bed.yaw == pytest.approx(math.radians(-60), abs=1e-12)
    assert bed.centre == pytest.approx([2.0, 1.0, 0.25], abs=1e-12) and bed.bottom == pytest.approx(0.0, abs=1e-12)
    # nightstand: its first obb axis is the vertical one
    assert stand.size.tolist() == [0.45, 0.5, 0.6] and stand.yaw == 0.0
    assert stand.centre == pytest.approx([0.5, 0.5, 0.3], abs=1e-12)
    assert chair.size.tolist() == [0.5, 0.55, 0.9] and chair.yaw == 0.0  # tilted 15 deg, made upright
    assert sc.floor == pytest.approx([0.0, 0.0, 4.0, 3.0], abs=1e-12)
    P = PREDICATE_INDEX
    assert sc.relations == [Relation(7, P["left"], 5), Relation(7, P["left"], 12), Relation(7, P["standing on"], 5),
                            Relation(12, P["close by"], 5), Relation(12, P["same super category as"], 7)]
    assert dict(rep.dropped_classes) == {"floor": 1, "wall": 1, "pillow": 1}
    assert dict(rep.dropped_predicates) == {"higher than": 1}
    assert dict(rep.foreign_predicates) == {"77/floating near": 1} and rep.predicate_id_mismatch == 1
    assert (rep.dangling_relations, rep.relations_to_dropped, rep.merged_relations) == (2, 2, 1)
    assert (rep.objects_without_box, rep.tilted_boxes) == (1, 1)
    assert rep.scans_without_semseg == ["c3d4"] and rep.scans_without_objects == ["e5f6"]
    assert (rep.scans, rep.objects, rep.relations) == (1, 3, 5)


def test_tilt_threshold_and_scan_selection(release):
    with pytest.warns(ThreeDSSGImportWarning):
        _, rep = _read(release, max_tilt_deg=15.0 + 1e-9)
    assert rep.tilted_boxes == 0
    with pytest.warns(ThreeDSSGImportWarning):  # still foreign and dangling relations
        scenes, rep = _read(release, scans=["a1b2-scan"], max_tilt_deg=14.9)
    assert rep.tilted_boxes == 1 and rep.scans_without_semseg == [] and len(scenes) == 1


def test_cli_writes_sgfront_that_reads_back(release, capsys):
    from inc3d.cli import main
    out = release / "sg"
    assert main(["import-3dssg", "--relationships", str(release / "3DSSG" / "relationships.json"), "--objects",
                 str(release / "3DSSG" / "objects.json"), "--scans", str(release / "3RScan"), "--out", str(out),
                 "--room-type", "bedroom", "--split", "test"]) == 0
    printed = capsys.readouterr().out
    assert "dropped classes: 'floor' 1, 'pillow' 1, 'wall' 1" in printed and "relationships_bedroom_test.json" in printed
    back = load_split(out, "bedroom", "test")
    with pytest.warns(ThreeDSSGImportWarning):
        scenes, _ = _read(release, room_type="bedroom")
    assert [s.scene_id for s in back] == ["a1b2-scan"]
    for a, b in zip(sorted(back[0].objects, key=lambda o: o.id), scenes[0].objects):
        assert a.id == b.id and a.cls == b.cls
        assert np.allclose(a.box.as_array(), b.box.as_array(), atol=1e-9)
    assert sorted(back[0].relations) == scenes[0].relations
    rc = main(["import-3dssg", "--relationships", str(release / "nope.json"), "--objects", "x", "--scans", "y",
               "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and err == [f"inc3d import-3dssg: error: 3DSSG relationships {release / 'nope.json'} does not exist"]


def test_bad_layouts_name_the_file_and_field(release):
    rel = release / "3DSSG" / "relationships.json"
    rel.write_text(json.dumps({"graphs": []}))
    with pytest.raises(ThreeDSSGError, match=r"relationships .*relationships.json: expected \{\"scans\": \[...\]\}"):
        _read(release)
    with pytest.raises(ThreeDSSGError, match=r"axesLengths must be > 0, got \[0.5, -0.2, 0.9\]"):
        obb_to_box(_obb([0, 0, 0], [0.5, -0.2, 0.9], [[1, 0, 0], [0, 1, 0], [0, 0, 1]]))
    with pytest.raises(ThreeDSSGError, match=r"expected centroid \(3\), axesLengths \(3\) and normalizedAxes \(9\)"):
        obb_to_box({"centroid": [0, 0], "axesLengths": [1, 1, 1], "normalizedAxes": [1, 0, 0]})


def test_mapping_tables_are_complete_and_documented():
    assert len(RELATIONSHIPS_3DSSG) == 41 and RELATIONSHIPS_3DSSG[15] == "standing on"
    assert set(PREDICATE_MAP) | set(DROPPED_PREDICATES) == set(RELATIONSHIPS_3DSSG)
    assert not set(PREDICATE_MAP) & set(DROPPED_PREDICATES)
    assert set(PREDICATE_MAP.values()) <= set(PREDICATE_INDEX) and set(CLASS_MAP.values()) <= set(FINE_CLASSES)
    from byo_helpers import ROOT
    docs = (ROOT / "docs" / "datasets.md").read_text()
    assert mapping_table() in docs  # the documented table is the code's


@pytest.mark.slow
def test_imported_rooms_record_and_evaluate(release, tmp_path):
    """import-3dssg -> teleop-sim record --scenes -> teleop-sim evaluate (the documented commands)."""
    from inc3d.cli import main as inc3d_main
    from teleop_sim.cli import main as sim
    from teleop_sim.evaluate import read_results
    out = release / "sg"
    assert inc3d_main(["import-3dssg", "--relationships", str(release / "3DSSG" / "relationships.json"),
                       "--objects", str(release / "3DSSG" / "objects.json"), "--scans", str(release / "3RScan"),
                       "--out", str(out), "--room-type", "bedroom"]) == 0
    assert sim(["record", "--scenes", str(out), "--category", "bedroom", "--split", "test", "--out",
                str(tmp_path / "logs"), "--quiet"]) == 0
    assert sim(["evaluate", str(tmp_path / "logs"), "--methods", "passthrough,incremental3d", "--out",
                str(tmp_path / "res"), "--workers", "0", "--points", "50"]) == 0
    s = read_results(tmp_path / "res")["sessions"]
    assert sorted(s["method"]) == ["incremental3d", "passthrough"] and (s["n_objects_gt"] == 3).all()
