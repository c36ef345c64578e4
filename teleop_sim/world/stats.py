"""REAL_STATS-style figures of a set of rooms, to compare the procedural world with 3D-FRONT.

:func:`room_stats` computes the same quantities as ``../shared/REAL_STATS.md`` (objects per room,
floor sizes, mean count per coarse class, size percentiles by coarse class, yaw on the 90-degree
grid, nightstand symmetry, chairs per table, shared chair models, centres outside the floor) and
:func:`format_stats` renders them as markdown in that page's layout. Sizes are reported the
REAL_STATS way: width (our y) x height (z) x depth (our x), metres.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from inc3d.graph import Scene
from inc3d.vocab import COARSE_CLASSES


def _pct(values, q) -> float:
    return float(np.percentile(np.asarray(values, dtype=np.float64), q)) if len(values) else float("nan")


def room_stats(scenes: list[Scene]) -> dict:
    """Figures of ``scenes`` grouped by ``room_type`` (see the module docstring).

    Returns:
        dict with ``rooms`` (per room type: count, objects min/median/max, floor median and max),
        ``class_means`` (room type -> coarse class -> mean count), ``sizes`` (coarse class ->
        n, median, p10, p90 as (width, height, depth)), and ``regularities`` (named figures).
    """
    by_type: dict[str, list[Scene]] = defaultdict(list)
    for s in scenes:
        by_type[s.room_type].append(s)
    rooms, class_means = {}, {}
    for rt, ss in sorted(by_type.items()):
        n_obj = [len(s) for s in ss]
        dims = np.array([[s.floor[2] - s.floor[0], s.floor[3] - s.floor[1]] for s in ss])
        rooms[rt] = {"rooms": len(ss), "objects_min": int(min(n_obj)), "objects_median": float(np.median(n_obj)),
                     "objects_max": int(max(n_obj)), "floor_median": np.median(dims, axis=0).tolist(),
                     "floor_max": dims.max(axis=0).tolist()}
        counts = {c: 0 for c in COARSE_CLASSES}
        for s in ss:
            for o in s.objects:
                counts[o.coarse] += 1
        class_means[rt] = {c: counts[c] / len(ss) for c in COARSE_CLASSES}
    sizes_raw: dict[str, list] = defaultdict(list)
    yaws_on_grid, n_objects, outside = 0, 0, 0
    for s in scenes:
        for o in s.objects:
            sizes_raw[o.coarse].append([o.box.size[1], o.box.size[2], o.box.size[0]])
            r = abs(math.remainder(o.box.yaw, math.pi / 2))
            yaws_on_grid += r < math.radians(1.0)
            n_objects += 1
            x, y = o.box.centre[:2]
            outside += not (s.floor[0] <= x <= s.floor[2] and s.floor[1] <= y <= s.floor[3])
    sizes = {}
    for c, v in sorted(sizes_raw.items(), key=lambda kv: -len(kv[1])):
        a = np.array(v)
        sizes[c] = {"n": len(a), "median": np.median(a, axis=0).tolist(), "p10": np.percentile(a, 10, axis=0).tolist(),
                    "p90": np.percentile(a, 90, axis=0).tolist()}
    # nightstand pairs
    pair_diffs, n_bedrooms = [], len(by_type.get("bedroom", []))
    for s in by_type.get("bedroom", []):
        ns = [o for o in s.objects if o.coarse == "nightstand"]
        beds = [o for o in s.objects if o.coarse == "bed"]
        if len(ns) == 2 and beds:
            c = beds[0].box.centre[:2]
            d = [float(np.linalg.norm(n.box.centre[:2] - c)) for n in ns]
            pair_diffs.append(abs(d[0] - d[1]))
    # chairs per table (each chair to its nearest table) in dining rooms
    per_table = []
    for s in by_type.get("diningroom", []):
        tables = [o for o in s.objects if o.coarse == "table"]
        chairs = [o for o in s.objects if o.coarse == "chair"]
        if not tables:
            continue
        k = np.zeros(len(tables), dtype=int)
        for ch in chairs:
            k[int(np.argmin([np.linalg.norm(ch.box.centre[:2] - t.box.centre[:2]) for t in tables]))] += 1
        per_table += [int(v) for v in k if v > 0]
    shared, multi = 0, 0
    for s in scenes:
        chairs = [o.box.size for o in s.objects if o.coarse == "chair"]
        if len(chairs) >= 2:
            multi += 1
            shared += bool(np.all(np.abs(np.array(chairs) - chairs[0]).max(axis=1) <= 0.01))
    regularities = {
        "yaw_on_grid": yaws_on_grid / max(n_objects, 1),
        "bedrooms_with_two_nightstands": len(pair_diffs),
        "bedrooms": n_bedrooms,
        "nightstand_pair_diff_median_cm": 100 * _pct(pair_diffs, 50),
        "nightstand_pair_diff_p90_cm": 100 * _pct(pair_diffs, 90),
        "chairs_per_table_median": _pct(per_table, 50),
        "chairs_per_table_max": int(max(per_table)) if per_table else 0,
        "rooms_all_chairs_one_size": shared / multi if multi else float("nan"),
        "centres_outside_floor": outside / max(n_objects, 1),
    }
    return {"rooms": rooms, "class_means": class_means, "sizes": sizes, "regularities": regularities}


def _dims(v) -> str:
    return " x ".join(f"{x:.2f}" for x in v)


def format_stats(stats: dict, title: str = "Figures of generated rooms") -> str:
    """Markdown tables in the layout of REAL_STATS.md."""
    lines = [f"# {title}", "", "## Rooms", "",
             "| room type | rooms | objects per room min / median / max | floor median (m) | floor max (m) |",
             "|---|---|---|---|---|"]
    for rt, r in stats["rooms"].items():
        lines.append(f"| {rt} | {r['rooms']} | {r['objects_min']} / {r['objects_median']:g} / {r['objects_max']} | "
                     f"{r['floor_median'][0]:.1f} x {r['floor_median'][1]:.1f} | "
                     f"{r['floor_max'][0]:.1f} x {r['floor_max'][1]:.1f} |")
    types = list(stats["class_means"])
    lines += ["", "## Objects per room, by class (mean count per room)", "",
              "| class | " + " | ".join(types) + " |", "|---|" + "---|" * len(types)]
    for c in COARSE_CLASSES:
        lines.append(f"| {c} | " + " | ".join(f"{stats['class_means'][t][c]:.2f}" for t in types) + " |")
    lines += ["", "## Sizes by class (m): median, with 10th and 90th percentiles", "",
              "| class | n | median | p10 | p90 |", "|---|---|---|---|---|"]
    for c, s in stats["sizes"].items():
        lines.append(f"| {c} | {s['n']} | {_dims(s['median'])} | {_dims(s['p10'])} | {_dims(s['p90'])} |")
    g = stats["regularities"]
    lines += ["", "## Regularities", "",
              f"- Yaw is a multiple of 90 degrees for {100 * g['yaw_on_grid']:.0f} % of objects.",
              f"- Bedrooms with exactly two nightstands: {g['bedrooms_with_two_nightstands']} of {g['bedrooms']}; "
              f"equidistant from the bed centre within {g['nightstand_pair_diff_median_cm']:.0f} cm (median), "
              f"{g['nightstand_pair_diff_p90_cm']:.0f} cm (p90).",
              f"- Dining rooms: chairs per table median {g['chairs_per_table_median']:.1f}, "
              f"max {g['chairs_per_table_max']}.",
              f"- Rooms with two or more chairs: in {100 * g['rooms_all_chairs_one_size']:.0f} % of them all chairs "
              f"have one size (within 1 cm).",
              f"- Object centres outside the floor rectangle: {100 * g['centres_outside_floor']:.1f} %.", ""]
    return "\n".join(lines)
