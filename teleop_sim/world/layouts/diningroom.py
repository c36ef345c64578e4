"""Dining-room layout: a dining table with matching chairs around it and a pendant lamp above,
storage against the walls, sometimes a console or side table and an extra lamp.

Tuned to the diningroom column of ``../shared/REAL_STATS.md`` (chair 4.86, table 1.45, lamp 1.07,
cabinet 0.39 per room; chairs per table median 4, max 8).
"""

from __future__ import annotations

from teleop_sim.world.layouts.common import Placer, RestartRoom
from teleop_sim.world.layouts.furniture import dining_set


def layout_diningroom(p: Placer) -> None:
    """Fill ``p`` with a dining room (see the module docstring)."""
    rng = p.rng
    if not p.available(["dining_table"]):
        raise KeyError("asset database has no 'dining_table' asset (needed for dining rooms)")
    if not dining_set(p, spread=0.3, pendant_prob=0.8):
        raise RestartRoom("dining set does not fit")
    if rng.random() < 0.12 and p.room_left() > 0:
        dining_set(p, spread=0.9, pendant_prob=0.3)  # a second, smaller set in large rooms
    n_cab = int(rng.choice([0, 1, 2], p=[0.68, 0.25, 0.07]))
    for _ in range(n_cab):
        cls = p.choose_class({"cabinet": 1.0, "wine_cabinet": 1.0})
        if cls:
            p.place_on_wall(cls, cls)
    if rng.random() < 0.2:
        cls = p.choose_class({"console_table": 1.0, "coffee_table": 0.2})
        if cls:
            p.place_on_wall(cls, "console_table")
    if rng.random() < 0.3:
        cls = p.choose_class({"corner_side_table": 1.0, "round_end_table": 1.0})
        if cls:
            p.place_anywhere(cls, "side_table")
    if rng.random() < 0.15 and p.available(["lamp"]):
        p.place_anywhere("lamp", "floor_lamp", free_yaw=True)
    if rng.random() < 0.08 and p.available(["ceiling_lamp"]):
        p.place_anywhere("ceiling_lamp", "ceiling_lamp", z_top=p.ceiling)
    if rng.random() < 0.1:
        cls = p.choose_class({"armchair": 1.0, "stool": 1.0})
        if cls:
            p.place_anywhere(cls, "armchair" if cls == "armchair" else "stool", free_yaw=True)
    for cls, role in (("cabinet", "cabinet"), ("console_table", "console_table"), ("lamp", "floor_lamp")):
        if len(p.items) >= 3:
            break
        if p.available([cls]):
            if cls == "lamp":
                p.place_anywhere(cls, role)
            else:
                p.place_on_wall(cls, role)
