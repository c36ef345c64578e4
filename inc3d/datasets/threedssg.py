"""Import 3RScan / 3DSSG scene graphs into the project's :class:`inc3d.graph.Scene` (docs/datasets.md).

Inputs, in their published layout (3DSSG.zip and each 3RScan scan directory):

- ``relationships.json``: ``{"scans": [{"scan": ID, "relationships": [[subject, object,
  relationship id, "name"], ...]}, ...]}``; subject and object are the scan's instance ids, the id
  is the line number in 3DSSG's ``relationships.txt`` (:data:`RELATIONSHIPS_3DSSG`, 0 = ``none``).
- ``objects.json``: ``{"scans": [{"scan": ID, "objects": [{"id": "1", "global_id": "6",
  "label": "floor", ...}, ...]}, ...]}``.
- ``{scans_dir}/{ID}/semseg.v2.json``: ``{"segGroups": [{"objectId": 1, "label": "floor",
  "obb": {"centroid": [x, y, z], "axesLengths": [a, b, c], "normalizedAxes": [9 numbers]}}, ...]}``;
  ``normalizedAxes`` holds three unit axes, axis i = entries ``3i..3i+2``, with full length
  ``axesLengths[i]`` (metres, the scan's frame, z up).

Mapping onto SG-FRONT (tables :data:`CLASS_MAP`, :data:`PREDICATE_MAP`, :data:`DROPPED_PREDICATES`):

- classes: a 3RScan label maps to a fine SG-FRONT class where one exists; every other label
  (floor, wall, ceiling, door, pillow, plant, ...) is dropped, with its count in the report;
- predicates: by name (the name is the reliable field: 3DSSG's training subset renumbers its 27
  relationships); an id that disagrees with the full release's numbering is counted
  (``predicate_id_mismatch``); a name that 3DSSG does not define (or a 3-element relation whose id
  is out of range) is a *foreign predicate*: counted and skipped; a known predicate without an
  SG-FRONT counterpart is dropped and counted by name;
- relations that name an instance absent from ``objects.json`` or without an ``obb`` are
  *dangling*: counted and skipped; relations to objects of dropped classes are counted apart;
  duplicates after mapping (``supported by`` and ``standing on`` of one pair) are merged.

Boxes: the axis of the OBB closest to +z is the height; of the two others the shorter is the
object's x (depth), so ``size = (shorter, longer horizontal length, height)`` and ``yaw`` =
the direction of that axis in the floor plane. A 3RScan OBB carries no front: the yaw is known
modulo 180 degrees. Boxes tilted more than ``max_tilt_deg`` from upright are counted (the box is
made upright). Heights: ``z`` is shifted so that the top of the scan's ``floor`` object (else the
lowest bottom of the imported objects) is at 0; the floor rectangle is the floor object's
footprint (else the objects' footprints).

Anomalies produce one :class:`ThreeDSSGImportWarning` per call naming every count.
"""

from __future__ import annotations

import json
import logging
import math
import os
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from inc3d.graph import Box, Relation, Scene, SceneObject
from inc3d.vocab import PREDICATE_INDEX

log = logging.getLogger(__name__)

#: 3DSSG's ``relationships.txt`` (full release, 41 lines): index = relationship id.
RELATIONSHIPS_3DSSG: tuple[str, ...] = (
    "none", "supported by", "left", "right", "front", "behind", "close by", "inside", "bigger than",
    "smaller than", "higher than", "lower than", "same symmetry as", "same as", "attached to", "standing on",
    "lying on", "hanging on", "connected to", "leaning against", "part of", "belonging to", "build in",
    "standing in", "cover", "lying in", "hanging in", "same color", "same material", "same texture",
    "same shape", "same state", "same object type", "messier than", "cleaner than", "fuller than",
    "more closed", "more open", "brighter than", "darker than", "more comfortable than",
)

#: 3DSSG predicate -> SG-FRONT predicate (``inc3d.vocab.PREDICATES``), where one means the same.
PREDICATE_MAP: dict[str, str] = {
    "left": "left", "right": "right", "front": "front", "behind": "behind", "close by": "close by",
    "bigger than": "bigger than", "smaller than": "smaller than",
    "standing on": "standing on", "supported by": "standing on", "lying on": "standing on",
    "same material": "same material as",
    "same object type": "same super category as",  # same class implies same super category
}

#: why the remaining 3DSSG predicates are dropped
DROPPED_PREDICATES: dict[str, str] = {
    "none": "no relation",
    "higher than": "compares heights above the floor, not object heights ('taller than'): no exact counterpart",
    "lower than": "compares heights above the floor, not object heights ('shorter than'): no exact counterpart",
    "same symmetry as": "same symmetry type, not mirror placement ('symmetrical to')",
    "same as": "same object instance kind; SG-FRONT has no identity predicate",
    "hanging on": "mostly on walls, which are not objects; SG-FRONT has no hanging support",
    **{p: "no SG-FRONT counterpart" for p in (
        "inside", "attached to", "connected to", "leaning against", "part of", "belonging to", "build in",
        "standing in", "cover", "lying in", "hanging in", "same color", "same texture", "same shape", "same state",
        "messier than", "cleaner than", "fuller than", "more closed", "more open", "brighter than", "darker than",
        "more comfortable than")},
}

#: 3RScan label -> fine SG-FRONT class; every other label is dropped (counted in the report).
CLASS_MAP: dict[str, str] = {
    "armchair": "armchair", "sofa chair": "armchair",
    "bed": "double_bed", "double bed": "double_bed", "single bed": "single_bed",
    "bookshelf": "bookshelf", "shelf": "shelf", "shelves": "shelf",
    "cabinet": "cabinet", "kitchen cabinet": "cabinet", "cupboard": "cabinet", "commode": "cabinet",
    "chair": "chair", "office chair": "chair", "dining chair": "dining_chair", "stool": "stool",
    "coffee table": "coffee_table", "side table": "corner_side_table", "dining table": "dining_table",
    "table": "table", "desk": "desk", "dressing table": "dressing_table",
    "ceiling light": "ceiling_lamp", "lamp": "lamp",
    "nightstand": "nightstand", "sofa": "sofa", "couch": "sofa", "tv stand": "tv_stand",
    "wardrobe": "wardrobe", "closet": "wardrobe",
}

FLOOR_LABEL = "floor"
SEMSEG_NAME = "semseg.v2.json"


class ThreeDSSGError(ValueError):
    """A 3DSSG / 3RScan file that does not have the published layout (names file and field)."""


class ThreeDSSGImportWarning(UserWarning):
    """Records skipped or dropped during a 3DSSG import (the message names every count)."""


@dataclass
class ThreeDSSGReport:
    """What :func:`read_3dssg` imported and dropped.

    Attributes:
        scans: scans turned into scenes; objects, relations: imported.
        dropped_classes: 3RScan label -> objects dropped (no SG-FRONT class).
        dropped_predicates: 3DSSG predicate -> relations dropped (no SG-FRONT counterpart).
        foreign_predicates: relations whose predicate 3DSSG does not define, by ``"id/name"``.
        predicate_id_mismatch: relations whose id disagrees with the full release's numbering
            (mapped by name).
        dangling_relations: relations naming an instance absent from objects.json or without an obb.
        relations_to_dropped: relations with an end of a dropped class.
        merged_relations: duplicates after mapping.
        objects_without_box: mapped objects with no ``obb`` in semseg.v2.json (dropped).
        tilted_boxes: boxes more than ``max_tilt_deg`` from upright (made upright).
        scans_without_semseg, scans_without_objects, scans_without_mapped_objects: scan ids skipped.
    """

    scans: int = 0
    objects: int = 0
    relations: int = 0
    dropped_classes: Counter = field(default_factory=Counter)
    dropped_predicates: Counter = field(default_factory=Counter)
    foreign_predicates: Counter = field(default_factory=Counter)
    predicate_id_mismatch: int = 0
    dangling_relations: int = 0
    relations_to_dropped: int = 0
    merged_relations: int = 0
    objects_without_box: int = 0
    tilted_boxes: int = 0
    scans_without_semseg: list[str] = field(default_factory=list)
    scans_without_objects: list[str] = field(default_factory=list)
    scans_without_mapped_objects: list[str] = field(default_factory=list)

    @property
    def anomalies(self) -> int:
        """Records that a well-formed release would not contain (foreign, dangling, missing)."""
        return (sum(self.foreign_predicates.values()) + self.predicate_id_mismatch + self.dangling_relations
                + self.objects_without_box + len(self.scans_without_semseg) + len(self.scans_without_objects))

    def summary(self) -> str:
        def top(c: Counter) -> str:
            return ", ".join(f"{k!r} {v}" for k, v in sorted(c.items(), key=lambda kv: (-kv[1], kv[0]))) or "none"
        return (f"3DSSG import: {self.scans} scans, {self.objects} objects, {self.relations} relations; "
                f"dropped classes: {top(self.dropped_classes)}; dropped predicates: {top(self.dropped_predicates)}; "
                f"foreign predicates: {sum(self.foreign_predicates.values())} ({top(self.foreign_predicates)}); "
                f"predicate ids not of the full release: {self.predicate_id_mismatch}; "
                f"dangling relations (absent object): {self.dangling_relations}; "
                f"relations to dropped objects: {self.relations_to_dropped}; merged duplicates: {self.merged_relations}; "
                f"objects without obb: {self.objects_without_box}; tilted boxes: {self.tilted_boxes}; "
                f"scans skipped: {len(self.scans_without_semseg)} without {SEMSEG_NAME}, "
                f"{len(self.scans_without_objects)} not in objects.json, "
                f"{len(self.scans_without_mapped_objects)} without an object of a mapped class")


def _load(path: Path, what: str) -> Any:
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise ThreeDSSGError(f"{what} {path} does not exist") from None
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ThreeDSSGError(f"{what} {path} is not readable JSON ({type(e).__name__}: {e})") from None


def _scans(data: Any, path: Path, what: str) -> list[dict]:
    if not isinstance(data, dict) or not isinstance(data.get("scans"), list):
        raise ThreeDSSGError(f"{what} {path}: expected {{\"scans\": [...]}}, got "
                             f"{type(data).__name__} with keys {sorted(data)[:5] if isinstance(data, dict) else []}")
    for i, s in enumerate(data["scans"]):
        if not isinstance(s, dict) or not isinstance(s.get("scan"), str):
            raise ThreeDSSGError(f"{what} {path}: scans[{i}] has no string 'scan' id")
    return data["scans"]


def obb_to_box(obb: dict, where: str = "obb") -> tuple[Box, float]:
    """An upright :class:`Box` from a 3RScan ``obb`` (module docstring), and its tilt in degrees.

    Raises:
        ThreeDSSGError: missing fields, wrong lengths, non-finite or non-positive values.
    """
    try:
        c = np.asarray(obb["centroid"], dtype=np.float64).reshape(3)
        lengths = np.asarray(obb["axesLengths"], dtype=np.float64).reshape(3)
        axes = np.asarray(obb["normalizedAxes"], dtype=np.float64).reshape(3, 3)
    except (KeyError, TypeError, ValueError) as e:
        raise ThreeDSSGError(f"{where}: expected centroid (3), axesLengths (3) and normalizedAxes (9) numbers "
                             f"({type(e).__name__}: {e})") from None
    if not (np.isfinite(c).all() and np.isfinite(lengths).all() and np.isfinite(axes).all()):
        raise ThreeDSSGError(f"{where}: non-finite obb values")
    if (lengths <= 0).any():
        raise ThreeDSSGError(f"{where}: axesLengths must be > 0, got {lengths.tolist()}")
    norms = np.linalg.norm(axes, axis=1)
    if (norms < 1e-9).any():
        raise ThreeDSSGError(f"{where}: normalizedAxes has a zero axis")
    axes = axes / norms[:, None]
    k = int(np.argmax(np.abs(axes[:, 2])))
    tilt = math.degrees(math.acos(min(1.0, abs(float(axes[k, 2])))))
    i, j = [a for a in range(3) if a != k]
    if lengths[j] < lengths[i]:
        i, j = j, i  # x = the shorter horizontal axis (depth)
    yaw = math.atan2(axes[i, 1], axes[i, 0])
    yaw = (yaw + math.pi / 2) % math.pi - math.pi / 2  # no front known: yaw modulo 180 deg, in [-90, 90)
    return Box(c, [lengths[i], lengths[j], lengths[k]], yaw), tilt


def _semseg_boxes(path: Path, report: ThreeDSSGReport, max_tilt_deg: float) -> dict[int, tuple[str, Box]]:
    data = _load(path, "3RScan semseg")
    groups = data.get("segGroups") if isinstance(data, dict) else None
    if not isinstance(groups, list):
        raise ThreeDSSGError(f"3RScan semseg {path}: expected {{\"segGroups\": [...]}}")
    out = {}
    for n, g in enumerate(groups):
        if not isinstance(g, dict) or "obb" not in g:
            continue
        oid = g.get("objectId", g.get("id"))
        try:
            oid = int(oid)
        except (TypeError, ValueError):
            raise ThreeDSSGError(f"3RScan semseg {path}: segGroups[{n}] objectId must be an integer, got {oid!r}") from None
        box, tilt = obb_to_box(g["obb"], f"3RScan semseg {path}: segGroups[{n}] (object {oid}) obb")
        report.tilted_boxes += int(tilt > max_tilt_deg) if str(g.get("label")) != FLOOR_LABEL else 0
        out[oid] = (str(g.get("label", "")), box)
    return out


def _predicate(rel: Sequence, report: ThreeDSSGReport) -> str | None:
    """The 3DSSG predicate name of a relation, or None (foreign: counted)."""
    rid = rel[2] if len(rel) > 2 else None
    name = rel[3] if len(rel) > 3 else None
    if isinstance(name, str) and name in RELATIONSHIPS_3DSSG:
        if not (isinstance(rid, int) and 0 <= rid < len(RELATIONSHIPS_3DSSG) and RELATIONSHIPS_3DSSG[rid] == name):
            report.predicate_id_mismatch += 1
        return name
    if name is None and isinstance(rid, int) and 0 <= rid < len(RELATIONSHIPS_3DSSG):
        return RELATIONSHIPS_3DSSG[rid]
    report.foreign_predicates[f"{rid}/{name}"] += 1
    return None


def read_3dssg(relationships_path: str | os.PathLike, objects_path: str | os.PathLike,
               scans_dir: str | os.PathLike, room_type: str = "all", scans: Iterable[str] | None = None,
               max_tilt_deg: float = 10.0) -> tuple[list[Scene], ThreeDSSGReport]:
    """Read 3DSSG scene graphs and 3RScan boxes into scenes (module docstring).

    Args:
        relationships_path: 3DSSG ``relationships.json``.
        objects_path: 3DSSG ``objects.json``.
        scans_dir: directory of 3RScan scans (``{scans_dir}/{scan id}/semseg.v2.json``).
        room_type: the scenes' room type (3DSSG has none): one of
            :data:`inc3d.datasets.sgfront.ROOM_TYPES`; ``all`` (the default) gives ``unknown``.
        scans: only these scan ids (default: every scan of ``relationships.json``).
        max_tilt_deg: boxes tilted more than this from upright are counted.

    Returns:
        (scenes in the order of ``relationships.json``, report). Scene ids are the scan ids,
        object ids the 3RScan instance ids.

    Raises:
        ThreeDSSGError: a file that is not in the published layout (names the file and field).
    """
    from inc3d.datasets.sgfront import ROOM_TYPES

    if not max_tilt_deg >= 0:
        raise ValueError(f"max_tilt_deg must be >= 0, got {max_tilt_deg}")
    room_type = "unknown" if room_type == "all" else room_type
    if room_type not in ROOM_TYPES:
        raise ValueError(f"room_type must be one of {', '.join(ROOM_TYPES)} or all, got {room_type!r}")
    rel_path, obj_path, scans_dir = Path(relationships_path), Path(objects_path), Path(scans_dir)
    rel_scans = _scans(_load(rel_path, "3DSSG relationships"), rel_path, "3DSSG relationships")
    obj_scans = {s["scan"]: s for s in _scans(_load(obj_path, "3DSSG objects"), obj_path, "3DSSG objects")}
    wanted = None if scans is None else set(scans)
    report = ThreeDSSGReport()
    out: list[Scene] = []
    for entry in rel_scans:
        scan = entry["scan"]
        if wanted is not None and scan not in wanted:
            continue
        if scan not in obj_scans:
            report.scans_without_objects.append(scan)
            continue
        semseg = scans_dir / scan / SEMSEG_NAME
        if not semseg.is_file():
            report.scans_without_semseg.append(scan)
            continue
        scene = _read_scan(scan, entry, obj_scans[scan], _semseg_boxes(semseg, report, max_tilt_deg), room_type,
                           report, rel_path, obj_path)
        if scene is None:
            report.scans_without_mapped_objects.append(scan)
            continue
        out.append(scene)
        report.scans += 1
        report.objects += len(scene.objects)
        report.relations += len(scene.relations)
    log.info(report.summary())
    if report.anomalies:
        warnings.warn(ThreeDSSGImportWarning(report.summary()), stacklevel=2)
    return out, report


def _read_scan(scan: str, rel_entry: dict, obj_entry: dict, boxes: dict[int, tuple[str, Box]], room_type: str,
               report: ThreeDSSGReport, rel_path: Path, obj_path: Path) -> Scene | None:
    objs = obj_entry.get("objects")
    if not isinstance(objs, list):
        raise ThreeDSSGError(f"3DSSG objects {obj_path}: scan {scan} has no 'objects' list")
    labels: dict[int, str] = {}
    for n, o in enumerate(objs):
        try:
            labels[int(o["id"])] = str(o.get("label", ""))
        except (KeyError, TypeError, ValueError):
            raise ThreeDSSGError(f"3DSSG objects {obj_path}: scan {scan} objects[{n}] needs an integer 'id', "
                                 f"got {o!r:.80}") from None
    kept: dict[int, SceneObject] = {}
    no_box: set[int] = set()
    floor_box = next((b for lab, b in boxes.values() if lab == FLOOR_LABEL), None)
    for oid, label in labels.items():
        cls = CLASS_MAP.get(label.strip().lower())
        if cls is None:
            report.dropped_classes[label] += 1
        elif oid not in boxes:
            report.objects_without_box += 1
            no_box.add(oid)
        else:
            kept[oid] = SceneObject(oid, cls, boxes[oid][1])
    if not kept:
        return None
    floor_z = floor_box.top if floor_box is not None else min(o.box.bottom for o in kept.values())
    for o in kept.values():
        o.box = Box(o.box.centre - [0.0, 0.0, floor_z], o.box.size, o.box.yaw)
    fp = np.concatenate([floor_box.footprint()] if floor_box is not None else [o.box.footprint() for o in kept.values()])
    floor = [fp[:, 0].min(), fp[:, 1].min(), fp[:, 0].max(), fp[:, 1].max()]
    rels = rel_entry.get("relationships", [])
    if not isinstance(rels, list):
        raise ThreeDSSGError(f"3DSSG relationships {rel_path}: scan {scan} 'relationships' must be a list")
    seen: set[tuple[int, int, int]] = set()
    relations: list[Relation] = []
    for n, r in enumerate(rels):
        if not isinstance(r, (list, tuple)) or len(r) < 3:
            raise ThreeDSSGError(f"3DSSG relationships {rel_path}: scan {scan} relationships[{n}] must be "
                                 f"[subject, object, id, name], got {r!r:.80}")
        try:
            s, o = int(r[0]), int(r[1])
        except (TypeError, ValueError):
            report.dangling_relations += 1
            continue
        name = _predicate(r, report)
        if name is None:
            continue
        if s not in labels or o not in labels or s in no_box or o in no_box or s == o:
            report.dangling_relations += 1  # an instance absent from objects.json, or without a box
            continue
        if s not in kept or o not in kept:
            report.relations_to_dropped += 1
            continue
        target = PREDICATE_MAP.get(name)
        if target is None:
            report.dropped_predicates[name] += 1
            continue
        key = (s, PREDICATE_INDEX[target], o)
        if key in seen:
            report.merged_relations += 1
            continue
        seen.add(key)
        relations.append(Relation(*key))
    objects = [kept[i] for i in sorted(kept)]
    return Scene(scan, room_type, objects, sorted(relations), floor)


def import_3dssg(relationships_path, objects_path, scans_dir, out_dir, room_type: str = "all",
                 split: str = "test", scans: Iterable[str] | None = None,
                 max_tilt_deg: float = 10.0) -> tuple[tuple[Path, Path], ThreeDSSGReport]:
    """:func:`read_3dssg`, then write the scenes as SG-FRONT JSON (``relationships_{room_type}_{split}.json``
    and ``obj_boxes_...json`` in ``out_dir``; :func:`inc3d.datasets.sgfront.write_sgfront`)."""
    from inc3d.datasets.sgfront import write_sgfront

    scenes, report = read_3dssg(relationships_path, objects_path, scans_dir, room_type, scans, max_tilt_deg)
    if not scenes:
        raise ThreeDSSGError(f"no scan could be imported: {report.summary()}")
    return write_sgfront(scenes, out_dir, room_type, split), report


def mapping_table() -> str:
    """Markdown of both mappings (docs/datasets.md embeds it; a test checks they agree)."""
    lines = ["| 3RScan label | SG-FRONT class |", "|---|---|"]
    lines += [f"| {k} | {v} |" for k, v in sorted(CLASS_MAP.items())]
    lines += ["", "| 3DSSG predicate (id) | SG-FRONT predicate |", "|---|---|"]
    for i, p in enumerate(RELATIONSHIPS_3DSSG):
        lines.append(f"| {p} ({i}) | {PREDICATE_MAP[p] if p in PREDICATE_MAP else 'dropped: ' + DROPPED_PREDICATES[p]} |")
    return "\n".join(lines)

