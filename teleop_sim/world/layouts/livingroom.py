"""Living-room layout: a sofa facing a TV stand with a coffee table between them, armchairs
turned towards the coffee table, a symmetric pair of side tables with lamps at the sofa's ends,
often a dining set in the other half of the room, and storage against the walls.

Tuned to the livingroom column of ``../shared/REAL_STATS.md`` (chair 3.70, table 3.07, lamp 1.71,
sofa 1.04, tv_stand 0.69, cabinet 0.35, bookshelf 0.19 per room; 3-21 objects, median 11).
"""

from __future__ import annotations

import math

import numpy as np

from inc3d.graph import Box

from teleop_sim.world.layouts.common import Placer, RestartRoom
from teleop_sim.world.layouts.furniture import dining_set, side_pair


def lounge(p: Placer) -> int:
    """Sofa, TV stand facing it and coffee table between them; returns the sofa's index.

    The TV stand stands against a wall; the sofa faces it at 1.9-3.2 m (front to front), against
    the opposite wall when the room is shallower than that. The space between them (sofa wide,
    1.5 m high) is reserved so no later furniture blocks the view. Raises RestartRoom when
    nothing fits."""
    rng = p.rng
    if not p.available(["sofa"]):
        raise KeyError("asset database has no 'sofa' asset (needed for living rooms)")
    s_size, s_asset = p.sized_asset("sofa", "sofa")
    tv = p.sized_asset("tv_stand", "tv_stand") if p.available(["tv_stand"]) and rng.random() < 0.72 else None
    ct = p.sized_asset("coffee_table", "coffee_table") if p.available(["coffee_table"]) and rng.random() < 0.9 \
        else None
    for _ in range(p.max_tries):
        k = int(rng.integers(4))
        mid, n, t, length = p.wall(k)
        depth = p.wall(k ^ 1)[0] - mid
        room_depth = float(abs(np.dot(depth, n)))
        half = p.along_range(k, max(s_size[1], tv[0][1] if tv else 0.0))
        if half < 0:
            continue
        along = float(rng.uniform(-half, half))  # off-centre lounges leave room for a dining area
        boxes, names = [], []
        tv_depth = tv[0][0] if tv else 0.0
        if tv:
            boxes.append(p.wall_box(k, along, tv[0], p.wall_gap()))
            names.append("tv_stand")
        dist = float(rng.uniform(1.9, 3.2))  # TV front to sofa front
        sofa_front = 0.03 + tv_depth + dist
        sofa_back = sofa_front + s_size[0]
        if sofa_back > room_depth - 0.01:
            sofa_back = room_depth - p.wall_gap()
            sofa_front = sofa_back - s_size[0]
        if sofa_front - tv_depth < 1.0:
            continue
        centre_n = (sofa_front + sofa_back) / 2
        xy = mid + n * centre_n + t * along
        sofa = Box([xy[0], xy[1], s_size[2] / 2], s_size, math.atan2(-n[1], -n[0]))
        boxes.append(sofa)
        names.append("sofa")
        if ct:
            gap = float(rng.uniform(0.3, 0.5))
            boxes.append(p.local_box(sofa, s_size[0] / 2 + gap + ct[0][0] / 2, 0.0, ct[0], 0.0))
            names.append("coffee_table")
        if not p.all_free(boxes):
            continue
        sofa_idx = -1
        for name, b in zip(names, boxes):
            asset = {"tv_stand": tv[1] if tv else None, "sofa": s_asset, "coffee_table": ct[1] if ct else None}[name]
            idx = p.add(name, b, asset)
            if name == "sofa":
                sofa_idx = idx
        # keep the view from the sofa to the TV (below 1.5 m) free of later furniture
        view = sofa_front - tv_depth - 0.03
        p.reserve(p.local_box(sofa, s_size[0] / 2 + view / 2, 0.0, np.array([view, s_size[1], 1.5]), 0.0))
        return sofa_idx
    raise RestartRoom("sofa group does not fit")


def armchairs(p: Placer, sofa: int, count: int) -> None:
    """``count`` armchairs (one shared asset) beside the sofa's seating area, facing the space in
    front of the sofa; with ``free_yaw_prob`` turned 30-45 degrees towards it."""
    if count <= 0 or not p.available(["armchair"]):
        return
    rng = p.rng
    sofa_box = p.items[sofa].box
    size, asset = p.sized_asset("armchair", "armchair")
    sides = [1.0, -1.0] if count == 2 else [float(rng.choice([1.0, -1.0]))]
    for _ in range(p.max_tries // 2):
        fwd = float(rng.uniform(0.9, 1.6))
        dy = sofa_box.size[1] / 2 + float(rng.uniform(0.25, 0.6)) + size[1] / 2
        turn = 0.0
        if rng.random() < p.free_yaw_prob:
            turn = float(rng.uniform(math.radians(20), math.radians(45)))
        boxes = [p.local_box(sofa_box, fwd, s * dy, size, -s * (math.pi / 2 - turn)) for s in sides]
        if p.all_free(boxes) and p.room_left() >= len(boxes):
            for b in boxes:
                p.add("armchair", b, asset, "armchairs" if len(boxes) == 2 else None)
            return


def layout_livingroom(p: Placer) -> None:
    """Fill ``p`` with a living room (see the module docstring)."""
    rng = p.rng
    sofa = lounge(p)
    armchairs(p, sofa, int(rng.choice([0, 1, 2], p=[0.35, 0.35, 0.3])))
    if rng.random() < 0.55:
        cls = p.choose_class({"corner_side_table": 1.0, "round_end_table": 1.0})
        if cls:
            pair = side_pair(p, sofa, cls, "side_table", "side_tables", count=int(rng.choice([1, 2], p=[0.3, 0.7])))
            if pair and rng.random() < 0.6 and p.available(["lamp"]):
                sa = p.sized_asset("lamp", "table_lamp")
                for i in pair:
                    p.place_on_top(i, "lamp", "table_lamp", "side_table_lamps" if len(pair) == 2 else None, sa)
    if rng.random() < 0.5:
        cls = p.choose_class({"pendant_lamp": 1.0, "ceiling_lamp": 2.0})
        if cls:
            p.place_anywhere(cls, cls, z_top=p.ceiling, free_yaw=True)
    if rng.random() < 0.9 and p.room_left() > 2:  # most 3D-FRONT living rooms are living-dining rooms
        dining_set(p, spread=1.0, pendant_prob=0.6)
    if rng.random() < 0.1 and p.available(["sofa"]):
        p.place_on_wall("sofa", "sofa")
    n_cab = int(rng.choice([0, 1, 2], p=[0.72, 0.21, 0.07]))
    for _ in range(n_cab):
        cls = p.choose_class({"cabinet": 2.0, "wine_cabinet": 1.0, "children_cabinet": 0.3})
        if cls:
            p.place_on_wall(cls, "wine_cabinet" if cls == "wine_cabinet" else "cabinet")
    if rng.random() < 0.18 and p.available(["bookshelf"]):
        p.place_on_wall("bookshelf", "bookshelf")
    if rng.random() < 0.04 and p.available(["shelf"]):
        p.place_on_wall("shelf", "shelf")
    if rng.random() < 0.3 and p.available(["console_table"]):
        p.place_on_wall("console_table", "console_table")
    if rng.random() < 0.35 and p.available(["lamp"]):
        p.place_anywhere("lamp", "floor_lamp", free_yaw=True)
    if rng.random() < 0.3:
        cls = p.choose_class({"corner_side_table": 1.0, "round_end_table": 1.0})
        if cls:
            p.place_anywhere(cls, "side_table")
    if rng.random() < 0.5:
        cls = p.choose_class({"lounge_chair": 1.0, "stool": 1.0, "chair": 1.0})
        if cls:
            p.place_anywhere(cls, "stool" if cls == "stool" else "armchair", free_yaw=True)
