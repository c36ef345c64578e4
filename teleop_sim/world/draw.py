"""Top-down drawing of a room: floor rectangle, oriented footprints, class labels, insertion order.

Objects are filled by coarse class; a short tick from each box centre marks its front (+x).
Objects that stand on or hang above others are drawn with a dashed outline on top. With ``order``
(object id -> 0-based step index, e.g. from :func:`insertion_order`) each object gets its step
number in a circle.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle

from inc3d.graph import Scene
from inc3d.vocab import COARSE_CLASSES

_PALETTE = ["#8dd3c7", "#ffffb3", "#bebada", "#fb8072", "#80b1d3", "#fdb462", "#b3de69", "#fccde5",
            "#d9d9d9", "#bc80bd", "#ccebc5", "#ffed6f"]
CLASS_COLOURS = {c: _PALETTE[i % len(_PALETTE)] for i, c in enumerate(COARSE_CLASSES)}


def insertion_order(scene: Scene, config=None) -> dict[int, int]:
    """Object id -> step index of the incremental sequence (:func:`inc3d.datasets.sequences.build_sequence`)."""
    from inc3d.datasets.sequences import build_sequence

    return {o.id: u.step for u in build_sequence(scene, config) for o in u.new_objects}


def draw_room(scene: Scene, path: str | os.PathLike, order: dict[int, int] | None = None,
              dpi: int = 110) -> Path:
    """Write a top-down PNG of ``scene`` to ``path`` (parent directories are created).

    Args:
        scene: the room (floor rectangle in metres).
        path: output ``.png`` path.
        order: optional object id -> step index; numbers are drawn when given.
        dpi: resolution of the PNG.

    Returns:
        the path written.
    """
    if order is not None:
        unknown = sorted(set(order) - {o.id for o in scene.objects})
        if unknown:
            raise ValueError(f"order names object ids {unknown[:5]} that scene {scene.scene_id} does not have")
    x0, y0, x1, y1 = scene.floor
    w, h = max(x1 - x0, 1e-3), max(y1 - y0, 1e-3)
    scale = 6.0 / max(w, h)
    fig = Figure(figsize=(w * scale + 1.2, h * scale + 1.0), dpi=dpi)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.add_patch(Rectangle((x0, y0), w, h, facecolor="#f7f4ee", edgecolor="black", linewidth=2.0))
    floor_objs = sorted(scene.objects, key=lambda o: (o.box.bottom > 0.05, o.id))
    for o in floor_objs:
        fp = o.box.footprint()
        elevated = o.box.bottom > 0.05
        ax.add_patch(Polygon(fp, closed=True, facecolor="none" if elevated else CLASS_COLOURS[o.coarse],
                             edgecolor="#333333", linewidth=1.0, linestyle="--" if elevated else "-",
                             alpha=0.95, zorder=3 if elevated else 2))
        c = o.box.centre[:2]
        front = c + 0.5 * o.box.size[0] * np.array([math.cos(o.box.yaw), math.sin(o.box.yaw)])
        ax.plot([c[0], front[0]], [c[1], front[1]], color="#555555", linewidth=0.8, zorder=3)
        label = o.cls.replace("_", " ")
        dy = -0.12 if elevated else 0.0
        ax.text(c[0], c[1] + dy, label, ha="center", va="center", fontsize=6.5, zorder=4)
        if order is not None and o.id in order:
            ax.text(c[0], c[1] + dy + 0.18, str(order[o.id]), ha="center", va="center", fontsize=7,
                    color="white", zorder=5,
                    bbox={"boxstyle": "circle,pad=0.2", "facecolor": "#c0392b", "edgecolor": "none"})
    ax.set_xlim(x0 - 0.2, x1 + 0.2)
    ax.set_ylim(y0 - 0.2, y1 + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    title = f"{scene.scene_id} ({scene.room_type}, {len(scene)} objects)"
    if order is not None:
        title += ", numbers = insertion step"
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", metadata={"Software": None})
    return path
