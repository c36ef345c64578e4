"""Perceived training sequences: what a robot sent for a room, paired with the room's truth.

The learned methods are trained on pairs (input, target). With augmented ground truth
(:mod:`inc3d.train.augment`) the input is a perturbed copy of the true object. A *perceived*
sequence is instead the update stream a robot really produced for a training room (for the
synthetic world: the rendered robot of ``teleop_sim``, Algorithm 2), with, for every node it
sent, the id of the true object it stands for. The trainer then learns to map what the robot
perceives (partial views, drifted poses, wrong classes, partial-surface descriptors) to the truth.

File format (JSON Lines, UTF-8), one file per room category and split,
``{category}_{split}.jsonl`` in a directory that also holds ``manifest.json``:

- every line is one room: ``{"scene_id": str, "seed": int, "steps": [step, ...]}``;
- a step is an :meth:`inc3d.graph.IncrementalUpdate.to_dict` (the robot's own node ids, its
  boxes and descriptors; REP-103 frame, metres, radians) plus ``"true_ids"``: one entry per
  object of ``new_objects``, in order, the id of the true object in the room's ground truth, or
  null for a node that stands for no object (a false or duplicate node);
- ``manifest.json``: ``{"format": "inc3d-perceived-sequences", "version": 1, "perception": str,
  "source": {...}}``; ``perception`` names the robot that produced the inputs (e.g. ``rendered``),
  ``source`` whatever the producer wants to record (its configuration, versions).

Lines are appended one room at a time, so an interrupted producer leaves every finished room
readable; :func:`read_perceived` skips a damaged last line and reports it.

Targets (:func:`training_pairs`): each node's target is its true object's box, shape feature and
asset id, with the node's own id and the class the robot sent (the class is an input, not a
target). A node with no true object gets its own input as a placeholder target and is listed in
``ignore_ids``: the trainer takes no loss on it, but it stays in the graph as the robot sent it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterable, Sequence

from inc3d.errors import InputError
from inc3d.graph import IncrementalUpdate, Scene

FORMAT = "inc3d-perceived-sequences"
VERSION = 1


@dataclass
class PerceivedRoom:
    """One room's perceived sequence.

    Attributes:
        scene_id: the room.
        seed: the perception seed of the session.
        updates: the robot's updates in send order (its node ids).
        true_ids: per update, per new object: the true object id, or None (false node).
    """

    scene_id: str
    seed: int
    updates: list[IncrementalUpdate]
    true_ids: list[list[int | None]]

    def to_json(self) -> str:
        steps = []
        for u, t in zip(self.updates, self.true_ids):
            steps.append({**u.to_dict(), "true_ids": [None if i is None else int(i) for i in t]})
        return json.dumps({"scene_id": self.scene_id, "seed": int(self.seed), "steps": steps},
                          separators=(",", ":"))

    @classmethod
    def from_dict(cls, d: dict) -> "PerceivedRoom":
        updates, true_ids = [], []
        for s in d["steps"]:
            u = IncrementalUpdate.from_dict(s)
            t = s["true_ids"]
            if len(t) != len(u.new_objects):
                raise ValueError(f"step {u.step}: {len(u.new_objects)} objects but {len(t)} true_ids")
            updates.append(u)
            true_ids.append([None if i is None else int(i) for i in t])
        return cls(str(d["scene_id"]), int(d["seed"]), updates, true_ids)


@dataclass
class PerceivedSplit:
    """The rooms of one ``{category}_{split}.jsonl`` and what was wrong with the file."""

    rooms: list[PerceivedRoom]
    perception: str
    manifest: dict
    problems: list[str] = field(default_factory=list)


def split_file(directory: str | os.PathLike, category: str, split: str) -> Path:
    return Path(directory) / f"{category}_{split}.jsonl"


def write_manifest(directory: str | os.PathLike, perception: str, source: dict) -> Path:
    """Write (or overwrite) ``manifest.json``; returns its path."""
    path = Path(directory) / "manifest.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"format": FORMAT, "version": VERSION, "perception": str(perception),
                                "source": source}, indent=1, sort_keys=True))
    return path


def read_manifest(directory: str | os.PathLike) -> dict:
    path = Path(directory) / "manifest.json"
    if not path.is_file():
        raise InputError(f"{path} does not exist: {directory} is not a perceived-sequences directory "
                         f"(made by `teleop-sim perceive`)")
    try:
        man = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as e:
        raise InputError(f"{path} is not valid JSON ({e})") from None
    if not isinstance(man, dict) or man.get("format") != FORMAT or man.get("version") != VERSION:
        got = (man.get("format"), man.get("version")) if isinstance(man, dict) else type(man).__name__
        raise InputError(f"{path}: expected format {FORMAT!r} version {VERSION}, got {got}")
    if not isinstance(man.get("perception"), str) or not man["perception"]:
        raise InputError(f"{path}: expected a non-empty string 'perception', got {man.get('perception')!r}")
    return man


def done_scene_ids(path: str | os.PathLike) -> set[str]:
    """Scene ids of the intact lines of a (possibly partial) split file; empty when it is absent."""
    p = Path(path)
    if not p.is_file():
        return set()
    out = set()
    with open(p, encoding="utf-8") as fh:
        for line in fh:
            try:
                out.add(str(json.loads(line)["scene_id"]))
            except (ValueError, KeyError, TypeError):
                continue
    return out


def read_perceived(directory: str | os.PathLike, category: str, split: str) -> PerceivedSplit:
    """Read one split; a damaged line is skipped and named in ``problems``.

    Raises:
        InputError: no manifest, or no file for this category and split.
    """
    man = read_manifest(directory)
    path = split_file(directory, category, split)
    if not path.is_file():
        found = sorted(p.stem for p in Path(directory).glob("*.jsonl"))
        raise InputError(f"{path} does not exist; {directory} holds perceived sequences for "
                         f"{found or 'nothing'} (as <category>_<split>)")
    rooms, problems, seen = [], [], set()
    with open(path, encoding="utf-8", errors="replace") as fh:
        for n, line in enumerate(fh, 1):
            if not line.strip():
                continue
            try:
                room = PerceivedRoom.from_dict(json.loads(line))
            except (ValueError, KeyError, TypeError) as e:
                problems.append(f"{path}:{n}: skipped a damaged room ({type(e).__name__}: {e})"[:300])
                continue
            if room.scene_id in seen:
                problems.append(f"{path}:{n}: room {room.scene_id!r} appears twice; the first is kept")
                continue
            seen.add(room.scene_id)
            rooms.append(room)
    return PerceivedSplit(rooms, man["perception"], man, problems)


@dataclass
class TrainingPair:
    """Inputs and targets of one room, step for step (same ids, same order).

    Attributes:
        inputs: the robot's updates.
        targets: the same updates with each object's box, shape feature and asset id replaced by
            its true object's (class and id kept).
        ignore_ids: ids of nodes without a true object (no loss on them).
    """

    inputs: list[IncrementalUpdate]
    targets: list[IncrementalUpdate]
    ignore_ids: set[int]


def training_pairs(rooms: Iterable[PerceivedRoom], scenes: Sequence[Scene]) -> tuple[dict[str, TrainingPair], list[str]]:
    """Pair perceived rooms with their ground-truth scenes (matched by scene id).

    Returns:
        ``(pairs by scene id, problems)``: a room whose scene is missing, or whose true id is not
        an object of the scene, is left out and named in ``problems``.
    """
    by_id = {s.scene_id: s for s in scenes}
    out, problems = {}, []
    for room in rooms:
        scene = by_id.get(room.scene_id)
        if scene is None:
            problems.append(f"perceived room {room.scene_id!r} has no ground-truth scene; left out")
            continue
        objects = scene.object_by_id()
        targets, ignore, bad = [], set(), None
        for u, tids in zip(room.updates, room.true_ids):
            objs = []
            for o, t in zip(u.new_objects, tids):
                if t is None:
                    ignore.add(o.id)
                    objs.append(o)
                    continue
                truth = objects.get(t)
                if truth is None:
                    bad = t
                    break
                objs.append(replace(o, box=truth.box, shape_feature=truth.shape_feature, asset_id=truth.asset_id))
            if bad is not None:
                break
            targets.append(IncrementalUpdate(u.scene_id, u.step, objs, list(u.new_relations)))
        if bad is not None:
            problems.append(f"perceived room {room.scene_id!r} names true object {bad}, which the scene lacks; left out")
            continue
        out[room.scene_id] = TrainingPair(list(room.updates), targets, ignore)
    return out, problems
