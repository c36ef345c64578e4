"""The report's figures (matplotlib, Agg backend, PNG), drawn from the results tables."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from inc3d.graph import Box  # noqa: E402
from inc3d.vocab import COARSE_CLASSES  # noqa: E402
from teleop_sim.report.tables import label  # noqa: E402

_CMAP = plt.get_cmap("tab20")


def _colour(coarse: str):
    i = COARSE_CLASSES.index(coarse) if coarse in COARSE_CLASSES else len(COARSE_CLASSES)
    return _CMAP(i % 20)


def _save(fig, path: str | Path) -> Path:
    """Lay out, write (PNG, 110 dpi) and close a figure; returns the path."""
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def noise_figure(long: pd.DataFrame, path: str | Path, method: str = "incremental3d") -> Path:
    """The paper's Figure 5: CD_0/CD_i and F_i/F_0 against the noise rate, one curve per noise kind."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
    styles = [("o", "-"), ("s", "--"), ("^", "-."), ("D", ":")]  # overlapping curves stay visible
    for k, (kind, g) in enumerate(long.groupby("noise", sort=False)):
        g = g.sort_values("rate %")
        mk, ls = styles[k % len(styles)]
        for ax, col in zip(axes, ("CD_0/CD_i", "F_i/F_0")):
            ax.plot(g["rate %"], g[col], marker=mk, ls=ls, label=kind, alpha=0.85)
    for ax, t in zip(axes, ("CD$_0$ / CD$_i$ (1 = no degradation)", "F$_i$ / F$_0$ (1 = no degradation)")):
        ax.set_xlabel("noise rate (%)")
        ax.set_title(t, fontsize=10)
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"Noise robustness of {label(method)}", fontsize=11)
    return _save(fig, path)


def _draw_boxes(ax, rows: pd.DataFrame, prefix: str, missing_outline: bool):
    for r in rows.itertuples(index=False):
        d = r._asdict()
        gt = Box([d["gt_cx"], d["gt_cy"], d["gt_cz"]], [d["gt_sx"], d["gt_sy"], d["gt_sz"]], d["gt_yaw"])
        if prefix == "gt":
            ax.add_patch(Polygon(gt.footprint(), closed=True, fc=_colour(d["coarse"]), ec="k", lw=0.6, alpha=0.8))
            continue
        if d["missing"]:
            if missing_outline:
                ax.add_patch(Polygon(gt.footprint(), closed=True, fill=False, ec="red", ls="--", lw=0.8))
            continue
        b = Box([d["pred_cx"], d["pred_cy"], d["pred_cz"]], [d["pred_sx"], d["pred_sy"], d["pred_sz"]], d["pred_yaw"])
        ax.add_patch(Polygon(gt.footprint(), closed=True, fill=False, ec="0.6", lw=0.5))
        ax.add_patch(Polygon(b.footprint(), closed=True, fc=_colour(d["coarse"]), ec="k", lw=0.6, alpha=0.8))
        # front arrow: the object's +x
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        ax.annotate("", xy=(b.centre[0] + c * b.size[0] / 2, b.centre[1] + s * b.size[0] / 2),
                    xytext=(b.centre[0], b.centre[1]), arrowprops={"arrowstyle": "->", "lw": 0.6})


def topdown_figure(objects: pd.DataFrame, session: str, methods: list[str], path: str | Path) -> Path:
    """The paper's Figure 4: one room from above, ground truth beside each method's final scene.

    Generated footprints are filled by coarse class over the GT outline (grey); an arrow marks each
    object's front (+x); missing objects are a dashed red GT outline.
    """
    o = objects[(objects["session"] == session) & (objects["noise"] == "none")]
    panels = ["gt"] + [m for m in methods if m in set(o["method"])]
    fig, axes = plt.subplots(1, len(panels), figsize=(2.8 * len(panels), 3.0), squeeze=False)
    ref = o[o["method"] == panels[1]] if len(panels) > 1 else o
    xs = np.r_[ref["gt_cx"] - ref[["gt_sx", "gt_sy"]].max(axis=1), ref["gt_cx"] + ref[["gt_sx", "gt_sy"]].max(axis=1)]
    ys = np.r_[ref["gt_cy"] - ref[["gt_sx", "gt_sy"]].max(axis=1), ref["gt_cy"] + ref[["gt_sx", "gt_sy"]].max(axis=1)]
    for ax, p in zip(axes[0], panels):
        rows = ref if p == "gt" else o[o["method"] == p]
        _draw_boxes(ax, rows, "gt" if p == "gt" else "pred", True)
        ax.set_xlim(xs.min() - 0.3, xs.max() + 0.3)
        ax.set_ylim(ys.min() - 0.3, ys.max() + 0.3)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title("ground truth" if p == "gt" else label(p), fontsize=8)
    room = o["room_type"].iloc[0] if len(o) else ""
    fig.suptitle(f"{session} ({room}), top view: x right, y up", fontsize=9)
    return _save(fig, path)


def latency_figure(updates: pd.DataFrame, path: str | Path) -> Path:
    """End-to-end latency CDF per method (noise-free, realtime pacing)."""
    u = updates[(updates["noise"] == "none") & (updates["pacing"] == "realtime")]
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    for m, g in u.groupby("method"):
        lat = np.sort(g["latency_ns"].to_numpy() / 1e6)
        ax.plot(lat, np.arange(1, lat.size + 1) / lat.size, label=label(m))
    ax.set_xscale("log")
    ax.set_xlabel("end-to-end latency, send to placed meshes (ms)")
    ax.set_ylabel("fraction of updates")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)


def compute_vs_scene_figure(updates: pd.DataFrame, path: str | Path) -> Path:
    """Median compute time per update against the number of objects placed so far, per method.

    Full regeneration (Baseline 1) grows with the scene; the incremental methods should not.
    """
    u = updates[(updates["noise"] == "none") & (updates["n_new"] > 0)]
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    for m, g in u.groupby("method"):
        med = g.groupby("n_scene")["compute_ns"].median() / 1e6
        ax.plot(med.index, med.to_numpy(), marker=".", label=label(m))
    ax.set_xlabel("objects in the scene after the update")
    ax.set_ylabel("compute per update, median (ms)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return _save(fig, path)
