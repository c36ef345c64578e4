"""Furniture groups shared by several room types: a desk with its chair, a table with a seat,
a pair of side objects, a dining set (table, matching chairs, pendant lamp)."""

from __future__ import annotations

import math

import numpy as np

from inc3d.graph import Box

from teleop_sim.world.layouts.common import Placer


def table_with_seat(p: Placer, table_cls: str, table_role: str, seat_cls: str, seat_role: str,
                    seat_prob: float = 0.9) -> list[int]:
    """A table against a wall and, with ``seat_prob``, a seat in front of it facing it.

    The seat's front faces the table (yaw = table yaw + pi), ``[0.05, 0.15]`` m in front of it.
    Returns the indices placed (empty when nothing fits)."""
    if not p.available([table_cls]) or p.room_left() < 1:
        return []
    t_size, t_asset = p.sized_asset(table_cls, table_role)
    seat = None
    if p.available([seat_cls]) and p.rng.random() < seat_prob and p.room_left() >= 2:
        seat = p.sized_asset(seat_cls, seat_role)
    for _ in range(p.max_tries):
        k = int(p.rng.integers(4))
        half = p.along_range(k, max(t_size[1], seat[0][1] if seat else 0.0))
        if half < 0:
            continue
        table = p.wall_box(k, float(p.rng.uniform(-half, half)), t_size, p.wall_gap())
        boxes = [table]
        if seat is not None:
            s_size = seat[0]
            gap = float(p.rng.uniform(0.05, 0.15))
            boxes.append(p.local_box(table, t_size[0] / 2 + gap + s_size[0] / 2, 0.0, s_size, math.pi))
        if p.all_free(boxes):
            out = [p.add(table_cls, table, t_asset)]
            if seat is not None:
                out.append(p.add(seat_cls, boxes[1], seat[1]))
            return out
    return []


def desk_with_chair(p: Placer, desk_cls: str, chair_cls: str, chair_role: str, chair_prob: float = 0.9):
    """A desk against a wall with its chair in front (see :func:`table_with_seat`)."""
    return table_with_seat(p, desk_cls, "desk", chair_cls, chair_role, seat_prob=chair_prob)


def side_pair(p: Placer, anchor: int, cls: str, role: str, group: str, gap_range=(0.05, 0.2),
              count: int = 2) -> list[int]:
    """``count`` (1 or 2) objects beside the anchor's ends along its local y, backs aligned with
    the anchor's back, mirrored about the anchor's x-z plane and sharing one asset."""
    if not p.available([cls]) or p.room_left() < count:
        return []
    a = p.items[anchor].box
    size, asset = p.sized_asset(cls, role)
    gap = float(p.rng.uniform(*gap_range))
    dy = a.size[1] / 2 + gap + size[1] / 2
    dx = -a.size[0] / 2 + size[0] / 2
    sides = [1.0, -1.0] if count == 2 else [float(p.rng.choice([1.0, -1.0]))]
    boxes = [p.local_box(a, dx, s * dy, size, 0.0) for s in sides]
    if not p.all_free(boxes):
        return []
    return [p.add(cls, b, asset, group if count == 2 else None) for b in boxes]


def chair_slots(t_size: np.ndarray, c_size: np.ndarray, n_chairs: int, rng: np.random.Generator):
    """Local chair placements around a rectangular table.

    The table's long side is its width along local y, so side chairs stand at local
    x = +-(depth/2 + gap + chair depth/2), evenly spread along y, in mirrored pairs; the 7th and
    8th chairs (or the 3rd and 4th at a small table) go to the two ends; every chair faces the table.

    Returns:
        list of (dx, dy, yaw_offset) in the table frame.
    """
    gap = float(rng.uniform(0.04, 0.12))
    per_side = max(1, min(3, int((t_size[1] - 0.05) // max(c_size[1] + 0.12, 0.6))))
    slots_side = []
    for side, yaw_off in ((1.0, math.pi), (-1.0, 0.0)):
        dx = side * (t_size[0] / 2 + gap + c_size[0] / 2)
        for i in range(per_side):
            dy = (i - (per_side - 1) / 2) * (t_size[1] / per_side)
            slots_side.append((dx, dy, yaw_off))
    ends = [(0.0, side * (t_size[1] / 2 + gap + c_size[0] / 2), -side * math.pi / 2) for side in (1.0, -1.0)]
    # order: pairs of mirrored side slots first, then the two ends
    n_side = len(slots_side)
    half = n_side // 2
    ordered = []
    for i in range(half):
        ordered += [slots_side[i], slots_side[half + i]]
    ordered += ends
    return ordered[:n_chairs]


def dining_set(p: Placer, centre_xy: np.ndarray | None = None, spread: float = 0.6,
               pendant_prob: float = 0.8, table_cls: str = "dining_table") -> list[int]:
    """A dining table with matching chairs around it (one shared asset) and a pendant lamp above.

    The chair count follows the table length: up to 3 per long side plus the two ends, median 4,
    at most 8 (REAL_STATS.md). The table centre is drawn around ``centre_xy`` (default: the room
    centre) within ``spread`` x the free half-extent of the room. When the whole set does not
    fit, chairs are dropped (ends first) and the set is retried. Returns the indices placed."""
    if not p.available([table_cls]) or p.room_left() < 1:
        return []
    rng = p.rng
    t_size, t_asset = p.sized_asset(table_cls, "dining_table")
    chair_cls = p.choose_class({"dining_chair": 0.85, "chair": 0.1, "chinese_chair": 0.05})
    c = p.sized_asset(chair_cls, "dining_chair") if chair_cls else None
    per_side = max(1, min(3, int((t_size[1] - 0.05) // max((c[0][1] + 0.12) if c else 0.6, 0.6))))
    wanted = 0
    if c is not None:
        full_sides = 2 * per_side
        wanted = int(rng.choice([full_sides, full_sides + 2, max(2, full_sides - 1)], p=[0.65, 0.2, 0.15]))
        if per_side == 1:
            wanted = int(rng.choice([2, 4], p=[0.35, 0.65]))
        wanted = min(wanted, 8, p.room_left() - 1)
    centre = p.centre if centre_xy is None else np.asarray(centre_xy, dtype=np.float64)
    x0, y0, x1, y1 = p.floor
    while True:
        for _ in range(p.max_tries):
            yaw = float(rng.choice([0.0, math.pi / 2]))
            if rng.random() < p.free_yaw_prob * 0.5:
                yaw = float(rng.uniform(-math.pi, math.pi))
            cx = centre[0] + rng.uniform(-1, 1) * spread * max(0.0, (x1 - x0) / 2 - 0.8)
            cy = centre[1] + rng.uniform(-1, 1) * spread * max(0.0, (y1 - y0) / 2 - 0.8)
            table = Box([cx, cy, t_size[2] / 2], t_size, yaw)
            boxes = [table]
            if c is not None and wanted:
                for dx, dy, yo in chair_slots(t_size, c[0], wanted, rng):
                    boxes.append(p.local_box(table, dx, dy, c[0], yo))
            if p.all_free(boxes):
                out = [p.add(table_cls, table, t_asset)]
                for b in boxes[1:]:
                    out.append(p.add(chair_cls, b, c[1], "dining_chairs"))
                if rng.random() < pendant_prob and p.room_left() > 0:
                    lamp_cls = p.choose_class({"pendant_lamp": 1.0})
                    if lamp_cls:
                        size, asset = p.sized_asset(lamp_cls, "pendant_lamp")
                        lamp = p.local_box(table, 0.0, 0.0, size, 0.0, z_bottom=p.ceiling - size[2])
                        idx = p.try_add(lamp_cls, lamp, asset)
                        if idx is not None:
                            out.append(idx)
                return out
        if wanted <= 0:
            return []
        wanted = max(0, wanted - 2) if wanted > 2 else 0
