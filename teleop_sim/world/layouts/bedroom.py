"""Bedroom layout: a bed against a wall flanked by a symmetric pair of nightstands with lamps on
them, wardrobes against walls, a TV stand facing the bed, optionally a desk with its chair, a
dressing table with a stool, storage and a ceiling lamp.

Probabilities are tuned so that the mean count per coarse class matches the bedroom column of
``../shared/REAL_STATS.md`` (bed 1.00, nightstand 1.30, lamp 1.01, wardrobe 0.80, chair 0.27,
table 0.28, tv_stand 0.17, cabinet 0.15, desk 0.10, bookshelf 0.04, shelf 0.02, sofa 0.01).
"""

from __future__ import annotations

import math

import numpy as np

from teleop_sim.world.layouts.common import Placer, RestartRoom
from teleop_sim.world.layouts.furniture import desk_with_chair, table_with_seat

BED_CLASSES = {"double_bed": 0.92, "single_bed": 0.05, "kids_bed": 0.03}


def place_bed(p: Placer, ns_count: int) -> tuple[int, list[int]]:
    """Bed against a wall with ``ns_count`` (0-2) nightstands beside its head; returns
    (bed index, nightstand indices). Raises RestartRoom when the bed does not fit."""
    bed_cls = p.choose_class(BED_CLASSES)
    if bed_cls is None:
        raise KeyError(f"asset database has no bed (needs one of {sorted(BED_CLASSES)})")
    size, asset = p.sized_asset(bed_cls, bed_cls)
    ns = None
    if ns_count and p.available(["nightstand"]):
        ns = p.sized_asset("nightstand", "nightstand")
    ns_gap = float(p.rng.uniform(0.03, 0.12))
    side = (ns[0][1] + ns_gap) if ns is not None else 0.0
    for _ in range(p.max_tries):
        k = int(p.rng.integers(4))
        half = p.along_range(k, size[1] + 2 * side)
        if half < 0:
            continue
        along = float(p.rng.uniform(-half, half)) * float(p.rng.uniform(0.3, 1.0))
        bed = p.wall_box(k, along, size, p.wall_gap())
        if not p.free(bed):
            continue
        bed_idx = p.add(bed_cls, bed, asset)
        ns_idx = []
        if ns is not None:
            ns_size, ns_asset = ns
            sides = [1.0, -1.0] if ns_count == 2 else [float(p.rng.choice([1.0, -1.0]))]
            dy = size[1] / 2 + ns_gap + ns_size[1] / 2
            dx = -size[0] / 2 + ns_size[0] / 2
            boxes = [p.local_box(bed, dx, sgn * dy, ns_size, 0.0) for sgn in sides]
            if p.all_free(boxes):
                group = "nightstands" if len(boxes) == 2 else None
                ns_idx = [p.add("nightstand", b, ns_asset, group) for b in boxes]
        return bed_idx, ns_idx
    raise RestartRoom("bed does not fit")


def layout_bedroom(p: Placer) -> None:
    """Fill ``p`` with a bedroom (see the module docstring)."""
    rng = p.rng
    ns_count = int(rng.choice([0, 1, 2], p=[0.27, 0.17, 0.56]))
    bed_idx, ns_idx = place_bed(p, ns_count)
    bed_wall_normal = np.array([math.cos(p.items[bed_idx].box.yaw), math.sin(p.items[bed_idx].box.yaw)])

    # lamps standing on the nightstands: a pair shares one asset
    if ns_idx and p.available(["lamp"]) and rng.random() < 0.72:
        sa = p.sized_asset("lamp", "table_lamp")
        group = "nightstand_lamps" if len(ns_idx) == 2 else None
        for i in ns_idx:
            p.place_on_top(i, "lamp", "table_lamp", group=group, size_asset=sa)

    # wardrobes against walls
    n_wardrobes = int(rng.choice([0, 1, 2], p=[0.25, 0.7, 0.05]))
    if n_wardrobes and p.available(["wardrobe"]):
        sa = p.sized_asset("wardrobe", "wardrobe")
        for _ in range(n_wardrobes):
            p.place_on_wall("wardrobe", "wardrobe", size_asset=sa)

    # TV stand facing the bed: on the wall the bed's foot points at
    if rng.random() < 0.17 and p.available(["tv_stand"]):
        walls = [k for k in range(4) if np.dot(p.wall(k)[1], bed_wall_normal) < -0.5]
        p.place_on_wall("tv_stand", "tv_stand", walls=walls or (0, 1, 2, 3))

    if rng.random() < 0.12:
        desk_with_chair(p, "desk", "chair", "desk_chair", chair_prob=0.9)
    if rng.random() < 0.15:
        table = p.choose_class({"dressing_table": 1.0, "console_table": 0.3, "corner_side_table": 0.1})
        seat = p.choose_class({"dressing_chair": 1.0, "stool": 1.0})
        if table:
            table_with_seat(p, table, "dressing_table", seat or "stool", "stool", seat_prob=0.7 if seat else 0.0)
    if rng.random() < 0.15 and p.available(["cabinet"]):
        p.place_on_wall("cabinet", "cabinet")
    if rng.random() < 0.04 and p.available(["bookshelf"]):
        p.place_on_wall("bookshelf", "bookshelf")
    if rng.random() < 0.02 and p.available(["shelf"]):
        p.place_on_wall("shelf", "shelf")
    if rng.random() < 0.07 and p.available(["armchair"]):
        p.place_anywhere("armchair", "armchair", free_yaw=True)
    if rng.random() < 0.13:
        cls = p.choose_class({"corner_side_table": 1.0, "round_end_table": 1.0})
        if cls:
            p.place_anywhere(cls, "side_table")
    if rng.random() < 0.01 and p.available(["sofa"]):
        p.place_on_wall("sofa", "sofa")
    if rng.random() < 0.28:
        cls = p.choose_class({"ceiling_lamp": 3.0, "pendant_lamp": 1.0})
        if cls:
            p.place_anywhere(cls, "ceiling_lamp" if cls == "ceiling_lamp" else "pendant_lamp", z_top=p.ceiling,
                             free_yaw=True)
    # a bedroom needs at least 3 objects: fill with storage the way real rooms do
    for cls, role in (("wardrobe", "wardrobe"), ("cabinet", "cabinet"), ("nightstand", "nightstand"),
                      ("shelf", "shelf")):
        if len(p.items) >= 3:
            break
        if p.available([cls]):
            p.place_on_wall(cls, role)
