"""SG-FRONT JSON import and export (``relationships_*.json`` and ``obj_boxes_*.json``).

The two files, as published with CommonScenes (``SG-FRONT.md`` of ymxlzgy/commonscenes)::

    relationships_{type}_{split}.json
        {"scans": [{"scan": "MasterBedroom-33296",
                    "objects": {"1": "dressing_table", ..., "8": "floor"},
                    "relationships": [[subject_id, object_id, predicate_id, "name"], ...]}]}
    obj_boxes_{type}_{split}.json
        {"MasterBedroom-33296": {"1": {"param7": [sx, h, sz, x, y_bottom, z, angle],
                                       "8points": [[x, y, z] * 8], "scale": [1, 1, 1],
                                       "model_path": ".../<jid>/raw_model.obj"},
                                 ..., "scene_center": [x, 0, z]}}

Triplets are ``[subject, object, predicate_id, name]`` with ``predicate_id`` 1-based
(``inc3d.vocab.PREDICATES[predicate_id - 1] == name``).

**Frames.** SG-FRONT is y-up with box bottoms; the project is z-up with box centres. The mapping
is the proper rotation ``(x, y, z)_yup -> (X, Y, Z)_zup = (z, x, y)``, so on import
``centre = (z, x, y_bottom + h/2)``, ``size = (sz, sx, h)``, ``yaw = angle``, and the inverse on
export. ``8points`` is written for other readers (corner order: local x slowest, then y, then z;
rotated by ``angle`` about +y) and ignored on import: ``param7`` is authoritative.

**Import rules (real-data tolerance).**

- A node of class ``floor`` is not an object: it and its edges are dropped and counted.
- An unknown class raises :class:`UnknownClassError` (a :class:`~inc3d.vocab.VocabularyError`)
  naming the scan and object; with ``skip_unknown=True`` the object and its edges are skipped
  and counted per class.
- A scan present in only one of the two files is skipped and listed in the report.
- A box without ``param7`` (or with a malformed one) raises :class:`SGFrontError` naming the
  scan and object; so does a node without any box, and a triplet naming an unknown node or a
  predicate id/name that does not match ``relationships.txt``.
- Objects outside the floor rectangle are accepted (and counted).
- Object ids are the SG-FRONT instance ids (no renumbering).
- Floor rectangle: our extra scan key ``floor`` when present; otherwise the bounding rectangle
  of all object footprints (z-up ``(xmin, ymin, xmax, ymax)``, zeros for an empty scan).
- Room type: our extra scan key ``room_type``; else the ``{type}`` of the file name
  ``relationships_{type}_*.json`` when it is a known room type; else a guess from the scan id
  prefix (``*Bedroom*`` -> bedroom, ``Library*`` -> library, ``*LivingRoom``/``LivingDiningRoom``
  -> livingroom, ``DiningRoom*`` -> diningroom); else ``unknown``.
- Asset id: our extra object key ``asset_id``; else derived from ``model_path``
  (``.../<jid>/raw_model.obj`` -> ``jid``, ``.../<id>.ply`` -> ``id``); else None.
- Shape features are not in the JSON. With ``assets=db``: an asset id found in ``db`` gives
  its feature; otherwise ``db.best_fit(cls, size)`` chooses the asset (its id replaces the
  object's asset id) and gives the feature; when the db has no asset of that (coarse) class the
  feature stays None. Counted in the report.

**Export.** The writer keeps SG-FRONT's keys and adds optional keys real readers ignore: per
object ``asset_id`` (with ``model_path = "assets/meshes/<asset_id>.ply"``, else ``null``), per
scan (in the relationships file) ``room_type`` and ``floor`` = ``{"x": [min, max], "z": [min,
max]}`` in the file's y-up frame. Files are deterministic: sorted keys, floats rounded to
``FLOAT_DECIMALS`` decimals, no ``-0.0``, atomic replace. Shape features are not written.
"""

from __future__ import annotations

import json
import logging
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from inc3d.graph import Box, Relation, Scene, SceneObject
from inc3d.vocab import FINE_CLASSES, FINE_TO_COARSE, NUM_PREDICATES, PREDICATES, VocabularyError

log = logging.getLogger(__name__)

#: Decimal places kept for every float written (metres / radians): 1e-9 m is far below any
#: tolerance of the project, and it keeps the files short and byte-stable.
FLOAT_DECIMALS = 9

#: The class SG-FRONT uses for the room's floor node (dropped on import).
FLOOR_CLASS = "floor"

#: Room types a scene can carry.
ROOM_TYPES: tuple[str, ...] = ("bedroom", "livingroom", "diningroom", "library", "unknown")

_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class SGFrontError(ValueError):
    """An SG-FRONT file that does not have the expected layout; the message names the file,
    the scan and the object where known."""


class UnknownClassError(VocabularyError):
    """An object class outside :data:`inc3d.vocab.FINE_CLASSES`, with the scan that holds it."""

    def __init__(self, scan: str, object_id: object, name: object):
        super().__init__("object class", name, FINE_CLASSES)
        self.scan, self.object_id = scan, object_id
        self.args = (f"scan {scan!r} object {object_id}: {self.args[0]} "
                     f"(read with skip_unknown=True to skip such objects)",)


@dataclass
class ImportReport:
    """What :func:`read_sgfront` read, dropped and filled in.

    Attributes:
        scans: scans turned into scenes.
        objects: objects imported.
        relations: relations imported.
        floor_nodes: ``floor`` nodes dropped; floor_edges: their edges dropped.
        unknown_classes: class name -> number of objects skipped (``skip_unknown=True``).
        unknown_edges: edges dropped because an end was a skipped object.
        only_in_relationships / only_in_boxes: scan ids found in one file only (skipped).
        outside_floor: objects whose footprint centre lies outside their scan's floor rectangle.
        boxes_without_node: boxes with no node in the relationships file (ignored).
        assets_by_id / assets_best_fit / assets_missing: how shape features were filled.
    """

    scans: int = 0
    objects: int = 0
    relations: int = 0
    floor_nodes: int = 0
    floor_edges: int = 0
    unknown_classes: dict[str, int] = field(default_factory=dict)
    unknown_edges: int = 0
    only_in_relationships: list[str] = field(default_factory=list)
    only_in_boxes: list[str] = field(default_factory=list)
    outside_floor: int = 0
    boxes_without_node: int = 0
    assets_by_id: int = 0
    assets_best_fit: int = 0
    assets_missing: int = 0

    def summary(self) -> str:
        """One line for logs."""
        parts = [f"{self.scans} scans, {self.objects} objects, {self.relations} relations",
                 f"dropped {self.floor_nodes} floor nodes ({self.floor_edges} edges)"]
        if self.unknown_classes:
            skipped = ", ".join(f"{k} x{v}" for k, v in sorted(self.unknown_classes.items()))
            parts.append(f"skipped unknown classes [{skipped}] ({self.unknown_edges} edges)")
        if self.only_in_relationships:
            parts.append(f"{len(self.only_in_relationships)} scans without boxes "
                         f"(e.g. {self.only_in_relationships[0]})")
        if self.only_in_boxes:
            parts.append(f"{len(self.only_in_boxes)} scans without relationships "
                         f"(e.g. {self.only_in_boxes[0]})")
        if self.outside_floor:
            parts.append(f"{self.outside_floor} objects outside the floor")
        if self.assets_by_id or self.assets_best_fit or self.assets_missing:
            parts.append(f"shape features: {self.assets_by_id} by asset id, {self.assets_best_fit} "
                         f"by best fit, {self.assets_missing} missing")
        return "; ".join(parts)


# ---------------------------------------------------------------------------------------------
# frame conversion
# ---------------------------------------------------------------------------------------------

def box_from_param7(param7: Sequence[float]) -> Box:
    """SG-FRONT ``[sx, h, sz, x, y_bottom, z, angle]`` (y-up, bottom) -> z-up centre :class:`Box`."""
    sx, h, sz, x, yb, z, angle = (float(v) for v in param7)
    return Box([z, x, yb + h / 2.0], [sz, sx, h], angle)


def box_to_param7(box: Box) -> list[float]:
    """z-up :class:`Box` -> SG-FRONT ``[sx, h, sz, x, y_bottom, z, angle]`` (inverse of
    :func:`box_from_param7`)."""
    (cx, cy, cz), (dx, dy, dz) = box.centre, box.size
    return [float(dy), float(dz), float(dx), float(cy), float(cz - dz / 2.0), float(cx), float(box.yaw)]


def eight_points(param7: Sequence[float]) -> list[list[float]]:
    """(8, 3) corners in SG-FRONT's y-up frame: local x slowest, then y (bottom, top), then z."""
    sx, h, sz, x, yb, z, angle = (float(v) for v in param7)
    c, s = math.cos(angle), math.sin(angle)
    pts = []
    for lx in (-sx / 2, sx / 2):
        for ly in (0.0, h):
            for lz in (-sz / 2, sz / 2):
                # rotation about +y by angle: x' = x c + z s, z' = -x s + z c
                pts.append([x + lx * c + lz * s, yb + ly, z - lx * s + lz * c])
    return pts


def _num(v: float) -> float:
    r = round(float(v), FLOAT_DECIMALS)
    return 0.0 if r == 0 else r  # no -0.0


def _floor_yup(floor: np.ndarray) -> dict:
    xmin, ymin, xmax, ymax = (float(v) for v in floor)
    # z-up X = z_yup, Y = x_yup
    return {"x": [_num(ymin), _num(ymax)], "z": [_num(xmin), _num(xmax)]}


def _floor_from_yup(d: Any, where: str) -> np.ndarray:
    try:
        (x0, x1), (z0, z1) = d["x"], d["z"]
        floor = np.array([z0, x0, z1, x1], dtype=np.float64)
    except (TypeError, KeyError, ValueError) as exc:
        raise SGFrontError(f"{where}: 'floor' must be {{\"x\": [min, max], \"z\": [min, max]}}, "
                           f"got {d!r}") from exc
    if not np.all(np.isfinite(floor)):
        raise SGFrontError(f"{where}: 'floor' must be finite, got {d!r}")
    return floor


# ---------------------------------------------------------------------------------------------
# writer
# ---------------------------------------------------------------------------------------------

def _check_name(what: str, value: str) -> None:
    if not isinstance(value, str) or not _NAME_RE.match(value):
        raise ValueError(f"{what} must be a plain name (letters, digits, '_', '-', '.'), got {value!r}")


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False) + "\n")
    os.replace(tmp, path)


def write_sgfront(scenes: Iterable[Scene], out_dir: str | os.PathLike, room_type: str,
                  split: str) -> tuple[Path, Path]:
    """Write scenes as ``relationships_{room_type}_{split}.json`` and ``obj_boxes_...json``.

    Args:
        scenes: the scenes; scan order in the relationships file follows this order.
        out_dir: directory (created when missing).
        room_type: the file name's ``{type}`` (e.g. ``bedroom`` or ``all``).
        split: the file name's ``{split}`` (e.g. ``train``, ``test``, ``trainval``).

    Returns:
        (relationships path, boxes path).
    """
    _check_name("room_type", room_type)
    _check_name("split", split)
    scenes = list(scenes)
    ids = [s.scene_id for s in scenes]
    if len(set(ids)) != len(ids):
        dup = sorted({i for i in ids if ids.count(i) > 1})
        raise ValueError(f"scene ids must be unique within one file, got duplicates {dup[:5]}")
    scans, boxes = [], {}
    for scene in scenes:
        objects = {str(o.id): o.cls for o in scene.objects}
        rels = [[int(r.subject), int(r.object), int(r.predicate) + 1, PREDICATES[r.predicate]]
                for r in scene.relations]
        scans.append({"scan": scene.scene_id, "objects": objects, "relationships": rels,
                      "room_type": scene.room_type, "floor": _floor_yup(scene.floor)})
        entry: dict[str, Any] = {}
        for o in scene.objects:
            if not np.all(np.isfinite(o.box.as_array())):
                raise ValueError(f"scene {scene.scene_id!r} object {o.id}: box must be finite, "
                                 f"got {o.box.as_array().tolist()}")
            p7 = [_num(v) for v in box_to_param7(o.box)]  # 8points from the rounded box: stable bytes
            entry[str(o.id)] = {
                "param7": p7,
                "8points": [[_num(v) for v in pt] for pt in eight_points(p7)],
                "scale": [1, 1, 1],
                "model_path": f"assets/meshes/{o.asset_id}.ply" if o.asset_id else None,
                **({"asset_id": o.asset_id} if o.asset_id else {}),
            }
        entry["scene_center"] = [_num(v) for v in _scene_center_yup(scene)]
        boxes[scene.scene_id] = entry
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rel_path = out / f"relationships_{room_type}_{split}.json"
    box_path = out / f"obj_boxes_{room_type}_{split}.json"
    _write_json(rel_path, {"scans": scans})
    _write_json(box_path, boxes)
    return rel_path, box_path


def _scene_center_yup(scene: Scene) -> list[float]:
    """SG-FRONT ``scene_center`` ([x, 0, z], y-up): the floor centre, else the objects' mean."""
    xmin, ymin, xmax, ymax = scene.floor
    if xmax > xmin and ymax > ymin:
        cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    elif scene.objects:
        cx, cy = np.mean([o.box.centre[:2] for o in scene.objects], axis=0)
    else:
        cx = cy = 0.0
    return [float(cy), 0.0, float(cx)]


# ---------------------------------------------------------------------------------------------
# reader
# ---------------------------------------------------------------------------------------------

def _load_json(path: Path, what: str) -> Any:
    if path.is_dir():
        raise SGFrontError(f"SG-FRONT {what} file {path} is a directory, expected a JSON file")
    if not path.is_file():
        raise FileNotFoundError(f"SG-FRONT {what} file {path} does not exist")
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise SGFrontError(f"{path}: not UTF-8 (byte 0x{data[exc.start]:02x} at offset {exc.start}, line {line}); "
                           "SG-FRONT files are UTF-8 JSON") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise SGFrontError(f"{path}: not valid JSON ({exc})") from exc
    except RecursionError:
        raise SGFrontError(f"{path}: not valid JSON (nested too deeply)") from None


def _room_type_from_path(path: Path) -> str | None:
    m = re.match(r"^relationships_(.+)_[^_]+\.json$", path.name)
    if m and m.group(1) in ROOM_TYPES:
        return m.group(1)
    return None


def _room_type_from_scan(scan: str) -> str:
    prefix = scan.split("-")[0].lower()
    if "bedroom" in prefix:
        return "bedroom"
    if prefix.startswith("library"):
        return "library"
    if "livingroom" in prefix or prefix.startswith("livingdining"):
        return "livingroom"
    if prefix.startswith("diningroom"):
        return "diningroom"
    return "unknown"


def _asset_id_from(obj_box: dict, where: str = "") -> str | None:
    if obj_box.get("asset_id"):
        if not isinstance(obj_box["asset_id"], str):
            raise SGFrontError(f"{where}'asset_id' must be a string, got {obj_box['asset_id']!r}")
        return obj_box["asset_id"]
    path = obj_box.get("model_path")
    if not isinstance(path, str) or not path:
        return None
    p = Path(path.replace("\\", "/"))
    if p.name == "raw_model.obj" and p.parent.name:
        return p.parent.name
    if p.suffix.lower() == ".ply":
        return p.stem
    return None


def _parse_param7(scan: str, oid: int, obj_box: Any, where: Path) -> Box:
    if not isinstance(obj_box, dict) or "param7" not in obj_box:
        keys = sorted(obj_box) if isinstance(obj_box, dict) else type(obj_box).__name__
        raise SGFrontError(f"{where}: scan {scan!r} object {oid}: box has no 'param7' (got {keys})")
    p7 = obj_box["param7"]
    numbers = isinstance(p7, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p7)
    arr = np.asarray(p7, dtype=np.float64) if numbers else np.zeros(0)  # no "1" or true for a number
    if arr.shape != (7,) or not np.all(np.isfinite(arr)):
        raise SGFrontError(f"{where}: scan {scan!r} object {oid}: 'param7' must be 7 finite numbers "
                           f"[sx, h, sz, x, y_bottom, z, angle], got {p7!r}")
    if np.any(arr[:3] <= 0):
        raise SGFrontError(f"{where}: scan {scan!r} object {oid}: box sizes must be > 0, got {arr[:3].tolist()}")
    return box_from_param7(arr)


def _footprint_floor(objects: list[SceneObject]) -> np.ndarray:
    if not objects:
        return np.zeros(4)
    pts = np.concatenate([o.box.footprint() for o in objects])
    return np.array([pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max()])


def read_sgfront_report(relationships_path: str | os.PathLike, boxes_path: str | os.PathLike,
                        assets=None, skip_unknown: bool = False) -> tuple[list[Scene], ImportReport]:
    """Read an SG-FRONT relationships/boxes pair; see the module docstring for every rule.

    Args:
        relationships_path: ``relationships_*.json``.
        boxes_path: ``obj_boxes_*.json``.
        assets: optional :class:`inc3d.assets.AssetDatabase` to fill shape features.
        skip_unknown: skip objects of unknown classes (and their edges) instead of raising.

    Returns:
        (scenes in the relationships file's scan order, :class:`ImportReport`).
    """
    rel_path, box_path = Path(relationships_path), Path(boxes_path)
    rel = _load_json(rel_path, "relationships")
    boxes = _load_json(box_path, "boxes")
    if not isinstance(rel, dict) or not isinstance(rel.get("scans"), list):
        got = sorted(rel)[:5] if isinstance(rel, dict) else type(rel).__name__
        raise SGFrontError(f"{rel_path}: expected an object with a 'scans' list, got {got}")
    if not isinstance(boxes, dict):
        raise SGFrontError(f"{box_path}: expected an object keyed by scan id, got {type(boxes).__name__}")
    report = ImportReport()
    file_room_type = _room_type_from_path(rel_path)
    scenes: list[Scene] = []
    seen_scans: set[str] = set()
    for n, scan_entry in enumerate(rel["scans"]):
        if not isinstance(scan_entry, dict) or "scan" not in scan_entry or "objects" not in scan_entry:
            raise SGFrontError(f"{rel_path}: scans[{n}] must have 'scan' and 'objects', "
                               f"got {sorted(scan_entry) if isinstance(scan_entry, dict) else scan_entry!r}")
        scan = scan_entry["scan"]
        if not isinstance(scan, str) or not scan:
            raise SGFrontError(f"{rel_path}: scans[{n}]: 'scan' must be a non-empty string id, got {scan!r}")
        if scan in seen_scans:
            raise SGFrontError(f"{rel_path}: scan {scan!r} appears twice")
        seen_scans.add(scan)
        if scan not in boxes:
            report.only_in_relationships.append(scan)
            continue
        scenes.append(_read_scan(scan_entry, scan, boxes[scan], rel_path, box_path, file_room_type,
                                 assets, skip_unknown, report))
    report.only_in_boxes = sorted(s for s in boxes if s not in seen_scans)
    report.scans = len(scenes)
    dropped = report.only_in_relationships or report.only_in_boxes or report.unknown_classes
    log.log(logging.WARNING if dropped else logging.INFO, "read %s: %s", rel_path.name, report.summary())
    return scenes, report


def read_sgfront(relationships_path: str | os.PathLike, boxes_path: str | os.PathLike, assets=None,
                 skip_unknown: bool = False) -> list[Scene]:
    """Scenes of an SG-FRONT file pair (the report is logged; see :func:`read_sgfront_report`)."""
    return read_sgfront_report(relationships_path, boxes_path, assets, skip_unknown)[0]


def _read_scan(entry: dict, scan: str, box_entry: Any, rel_path: Path, box_path: Path,
               file_room_type: str | None, assets, skip_unknown: bool, report: ImportReport) -> Scene:
    if not isinstance(box_entry, dict):
        raise SGFrontError(f"{box_path}: scan {scan!r}: expected an object keyed by object id, "
                           f"got {type(box_entry).__name__}")
    nodes = entry["objects"]
    if not isinstance(nodes, dict):
        raise SGFrontError(f"{rel_path}: scan {scan!r}: 'objects' must map id -> class, got "
                           f"{type(nodes).__name__}")
    objects: list[SceneObject] = []
    dropped: dict[int, str] = {}  # id -> "floor" or "unknown"
    known_ids: set[int] = set()
    for key, cls in sorted(nodes.items(), key=lambda kv: _int_key(kv[0], scan, rel_path)):
        oid = _int_key(key, scan, rel_path)
        known_ids.add(oid)
        if not isinstance(cls, str):
            raise SGFrontError(f"{rel_path}: scan {scan!r} object {oid}: the class must be a string, got {cls!r}")
        if cls == FLOOR_CLASS:
            dropped[oid] = "floor"
            report.floor_nodes += 1
            continue
        if cls not in FINE_TO_COARSE:
            if not skip_unknown:
                raise UnknownClassError(scan, oid, cls)
            dropped[oid] = "unknown"
            report.unknown_classes[str(cls)] = report.unknown_classes.get(str(cls), 0) + 1
            continue
        if str(key) not in box_entry:
            raise SGFrontError(f"{box_path}: scan {scan!r} object {oid} ({cls}) has no box")
        obj_box = box_entry[str(key)]
        box = _parse_param7(scan, oid, obj_box, box_path)
        asset_id = _asset_id_from(obj_box, f"{box_path}: scan {scan!r} object {oid}: ")
        objects.append(SceneObject(oid, cls, box, None, asset_id))
    report.boxes_without_node += sum(1 for k in box_entry if k.isdigit() and int(k) not in known_ids)

    relations: list[Relation] = []
    triplets = entry.get("relationships", []) or []
    if not isinstance(triplets, list):
        raise SGFrontError(f"{rel_path}: scan {scan!r}: 'relationships' must be a list of "
                           f"[subject, object, predicate_id, name], got {type(triplets).__name__}")
    for t in triplets:
        rel = _parse_triplet(t, scan, rel_path, known_ids)
        s, o, pred = rel
        why = dropped.get(s) or dropped.get(o)
        if why == "floor":
            report.floor_edges += 1
            continue
        if why == "unknown":
            report.unknown_edges += 1
            continue
        relations.append(Relation(s, pred, o))

    if "floor" in entry:
        floor = _floor_from_yup(entry["floor"], f"{rel_path}: scan {scan!r}")
        for ob in objects:
            x, y = ob.box.centre[:2]
            if not (floor[0] <= x <= floor[2] and floor[1] <= y <= floor[3]):
                report.outside_floor += 1
    else:
        floor = _footprint_floor(objects)
    room_type = entry.get("room_type") or file_room_type or _room_type_from_scan(scan)
    if room_type not in ROOM_TYPES:
        raise SGFrontError(f"{rel_path}: scan {scan!r}: room_type must be one of "
                           f"{', '.join(ROOM_TYPES)}, got {room_type!r}")
    if assets is not None:
        _fill_shapes(objects, assets, report)
    report.objects += len(objects)
    report.relations += len(relations)
    return Scene(scan, room_type, objects, relations, floor)


def _int_key(key: Any, scan: str, where: Path) -> int:
    if not isinstance(key, str) or not re.fullmatch(r"[0-9]+", key):  # no "1.5", "-3", " 2"
        raise SGFrontError(f"{where}: scan {scan!r}: object ids must be non-negative integers, got {key!r}")
    return int(key)


def _parse_triplet(t: Any, scan: str, where: Path, known_ids: set[int]) -> tuple[int, int, int]:
    """[subject, object, predicate_id(1-based), name] -> (subject, object, 0-based predicate)."""
    if not isinstance(t, (list, tuple)) or len(t) not in (3, 4):
        raise SGFrontError(f"{where}: scan {scan!r}: a relationship must be [subject, object, "
                           f"predicate_id, name], got {t!r}")
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in t[:3]):  # no 2.5, "2" or true
        raise SGFrontError(f"{where}: scan {scan!r}: relationship {t!r} must start with three integers")
    s, o, pid = t[0], t[1], t[2]
    if not 1 <= pid <= NUM_PREDICATES:
        raise SGFrontError(f"{where}: scan {scan!r}: relationship {t!r} has predicate id {pid}; "
                           f"expected 1..{NUM_PREDICATES}")
    if len(t) == 4 and t[3] != PREDICATES[pid - 1]:
        raise SGFrontError(f"{where}: scan {scan!r}: relationship {t!r}: predicate id {pid} is "
                           f"{PREDICATES[pid - 1]!r}, not {t[3]!r}")
    for end in (s, o):
        if end not in known_ids:
            raise SGFrontError(f"{where}: scan {scan!r}: relationship {t!r} names object {end}, "
                               f"which is not in 'objects'")
    if s == o:
        raise SGFrontError(f"{where}: scan {scan!r}: relationship {t!r} links object {s} to itself")
    return s, o, pid - 1


def _fill_shapes(objects: list[SceneObject], assets, report: ImportReport) -> None:
    for o in objects:
        if o.asset_id is not None and o.asset_id in assets:
            o.shape_feature = assets[o.asset_id].feature.copy()
            report.assets_by_id += 1
            continue
        rec = assets.best_fit(o.cls, o.box.size)
        if rec is None:
            report.assets_missing += 1
            continue
        o.asset_id = rec.asset_id
        o.shape_feature = rec.feature.copy()
        report.assets_best_fit += 1


def split_paths(directory: str | os.PathLike, room_type: str, split: str) -> tuple[Path, Path]:
    """The two file paths of one split: ``relationships_{room_type}_{split}.json`` and
    ``obj_boxes_{room_type}_{split}.json`` under ``directory``."""
    d = Path(directory)
    return d / f"relationships_{room_type}_{split}.json", d / f"obj_boxes_{room_type}_{split}.json"


def load_split(directory: str | os.PathLike, room_type: str, split: str, assets=None,
               skip_unknown: bool = False) -> list[Scene]:
    """Read one split written by :func:`write_sgfront` (or real SG-FRONT files).

    Raises:
        FileNotFoundError: naming the missing file and the splits that do exist in ``directory``.
    """
    rel_path, box_path = split_paths(directory, room_type, split)
    for p in (rel_path, box_path):
        if not p.is_file():
            found = sorted(q.name[len("relationships_"):-len(".json")]
                           for q in Path(directory).glob("relationships_*.json"))
            raise FileNotFoundError(f"{p} does not exist; {directory} holds relationships files for "
                                    f"{found or 'nothing'} (as <room_type>_<split>)")
    return read_sgfront(rel_path, box_path, assets=assets, skip_unknown=skip_unknown)
