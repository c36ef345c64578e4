"""The report's perception section: how well the rendered robot saw the rooms.

From the results files only: ``nodes`` (one row per emitted node and session,
:func:`teleop_sim.evaluate.perception.node_table`), the session rows (pairing counts and drift,
``perc_*`` columns) and ``RESULTS/sample_frames/<session>/`` (the sample frame the log carried).

- :func:`visibility_table`: E_pos, E_size (cm), E_ang (deg) of the robot's estimate as emitted
  against the truth, and the misclassification rate, of the *matched* nodes by visible-fraction
  bin (:data:`VISIBILITY_BINS`).
- :func:`counts_table`: per room type: ground-truth objects, nodes emitted, matched, false
  positives, duplicates, misses, misclassification rate, odometry drift.
- :func:`error_figure` (error against visible fraction, each node a dot, bin means a line) and
  :func:`sample_frame_figures` (the colour frame as recorded, the depth frame in false colour).
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

from teleop_sim.evaluate.perception import flags

#: Visible-fraction bins of :func:`visibility_table`: [lo, hi), the last one closed.
VISIBILITY_BINS: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)

ORACLE_NOTE = ("The methods' checkpoints were trained on sequences of the **oracle** robot (true boxes plus "
               "Gaussian noise); here they are evaluated on what the **rendered** robot perceived, until they "
               "are retrained on it (the issue \"Learn from what the robot perceives\").")


def _per_session(sessions: pd.DataFrame) -> pd.DataFrame:
    """One row per session (perception numbers are method-independent)."""
    s = sessions[sessions["noise"] == "none"] if "noise" in sessions else sessions
    return s.drop_duplicates("session")


def rendered_sessions(sessions: pd.DataFrame) -> pd.DataFrame:
    s = _per_session(sessions)
    return s[s["perception"] == "rendered"] if "perception" in s else s.iloc[0:0]


def visibility_table(nodes: pd.DataFrame) -> pd.DataFrame:
    """Errors of the matched nodes by visible fraction at emission (plus an ``all`` row)."""
    m = nodes[nodes["status"] == "matched"]
    edges = VISIBILITY_BINS
    rows = []

    def row(name, g):
        mis = pd.Series(flags(g["misclassified"]))
        return {"visible fraction": name, "nodes": int(len(g)),
                "E_pos cm": float(g["e_pos_cm"].mean()) if len(g) else math.nan,
                "E_size cm": float(g["e_size_cm"].mean()) if len(g) else math.nan,
                "E_ang deg": float(g["e_ang_deg"].mean()) if len(g) else math.nan,
                "misclassified %": 100.0 * float(mis.mean()) if len(g) else math.nan}

    vis = m["visible_fraction"].to_numpy(dtype=np.float64)
    for k in range(len(edges) - 1):
        lo, hi = edges[k], edges[k + 1]
        last = k == len(edges) - 2
        sel = (vis >= lo) & ((vis <= hi) if last else (vis < hi))
        rows.append(row(f"[{lo:.2f}, {hi:.2f}{']' if last else ')'}", m[sel]))
    rows.append(row("all", m))
    return pd.DataFrame(rows)


def counts_table(sessions: pd.DataFrame, nodes: pd.DataFrame) -> pd.DataFrame:
    """Per room type: what was emitted, what paired, what was missed, and the drift."""
    s = rendered_sessions(sessions)
    rows = []
    groups = [(rt, g) for rt, g in s.groupby("room_type")] + ([("all", s)] if s["room_type"].nunique() > 1 else [])
    for rt, g in groups:
        n = nodes[nodes["session"].isin(set(g["session"]))]
        m = n[n["status"] == "matched"]
        gt = int(g["n_objects_gt"].sum())
        rows.append({"rooms": rt, "sessions": int(len(g)), "GT objects": gt, "nodes emitted": int(len(n)),
                     "matched": int(len(m)), "false positives": int(g["n_false_positive"].sum()),
                     "duplicates": int(g["n_duplicate"].sum()), "missed": int(g["n_missed_perception"].sum()),
                     "missed %": 100.0 * g["n_missed_perception"].sum() / max(gt, 1),
                     "misclassified %": 100.0 * float(np.nanmean(flags(m["misclassified"]))) if len(m) else math.nan,
                     "drift final cm": 100.0 * float(g["perc_drift_final_m"].mean()),
                     "drift final deg": float(g["perc_drift_final_deg"].mean()),
                     "path m": float(g["perc_path_m"].mean()),
                     "drift cm/m": 100.0 * float(g["perc_drift_per_m"].mean())})
    return pd.DataFrame(rows)


def error_figure(nodes: pd.DataFrame, path: str | Path) -> Path:
    """Centre, size and yaw error of the matched nodes against their visible fraction."""
    from teleop_sim.report.figures import _save, plt

    m = nodes[nodes["status"] == "matched"]
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4))
    vt = visibility_table(nodes).iloc[:-1]
    centres = [(a + b) / 2 for a, b in zip(VISIBILITY_BINS[:-1], VISIBILITY_BINS[1:])]
    for ax, col, tcol, title in zip(axes, ("e_pos_cm", "e_size_cm", "e_ang_deg"), ("E_pos cm", "E_size cm", "E_ang deg"),
                                    ("centre error (cm)", "size error (cm)", "yaw error (deg)")):
        mis = flags(m["misclassified"]) == 1.0
        ax.scatter(m["visible_fraction"][~mis], m[col][~mis], s=8, alpha=0.45, label="class right")
        ax.scatter(m["visible_fraction"][mis], m[col][mis], s=10, alpha=0.7, marker="x", label="misclassified")
        ax.plot(centres, vt[tcol], "k-o", ms=4, label="bin mean")
        ax.set_xlabel("visible fraction at emission")
        ax.set_title(title, fontsize=10)
        ax.set_xlim(0, 1)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Rendered robot: emitted estimate vs truth ({len(m)} matched nodes)", fontsize=11)
    return _save(fig, path)


def sample_frame_figures(results_dir: str | Path, sessions: list[str], out: str | Path) -> tuple[str, list[str]] | None:
    """Copy the colour frame and draw the depth frame of the first of ``sessions`` that has a sample
    frame; returns ``(session, [file names])`` in ``out``, or None."""
    from teleop_sim.log.perception import decode_depth_png
    from teleop_sim.report.figures import _save, plt

    root = Path(results_dir) / "sample_frames"
    for sid in sorted(sessions):
        d = root / sid
        if not (d / "colour.png").is_file() or not (d / "depth.png").is_file():
            continue
        out = Path(out)
        shutil.copyfile(d / "colour.png", out / "perception_colour.png")
        depth = decode_depth_png((d / "depth.png").read_bytes())
        fig, ax = plt.subplots(figsize=(5.2, 3.9))
        im = ax.imshow(np.ma.masked_invalid(depth), cmap="viridis")
        fig.colorbar(im, ax=ax, label="depth (m); white = invalid")
        ax.set_title(f"depth, {depth.shape[1]}x{depth.shape[0]}, {int(np.isnan(depth).sum())} invalid px", fontsize=9)
        ax.axis("off")
        _save(fig, out / "perception_depth.png")
        return sid, ["perception_colour.png", "perception_depth.png"]
    return None


def perception_section(results_dir: str | Path, sessions: pd.DataFrame, nodes: pd.DataFrame, out: str | Path,
                       markdown) -> str:
    """The section's markdown body (figures written into ``out``)."""
    rs = rendered_sessions(sessions)
    per = _per_session(sessions)
    if rs.empty:
        return (f"All {per['session'].nunique()} sessions used the oracle robot (true boxes plus Gaussian noise, "
                "`--perception oracle`): there are no perception diagnostics to report.")
    nodes = nodes[nodes["session"].isin(set(rs["session"]))] if len(nodes) else nodes
    parts = [ORACLE_NOTE,
             f"{len(rs)} sessions recorded with `--perception rendered` (of {len(per)}). Nodes are paired with "
             "the true objects they came from through the simulator's diagnostics channel; the first node "
             "emitted for an object is matched, later ones are duplicates, and false positives and duplicates "
             "are placed by the methods but scored against nothing; a missed object counts as missing "
             "(CD: one point at its centre; F-score 0). Errors below are the robot's own estimate as emitted, "
             "in its drifting frame, against the true box (matched nodes only); the visible fraction is the "
             "object's at the time of emission."]
    parts.append(markdown(visibility_table(nodes), 2))
    if len(nodes):
        error_figure(nodes, Path(out) / "perception_errors.png")
        parts.append("![error against visible fraction](perception_errors.png)")
    parts.append("Emitted, missed and false nodes, misclassification, and odometry drift (final position "
                 "and heading error of the estimated pose, and that position error per metre walked):")
    parts.append(markdown(counts_table(sessions, nodes), 2))
    pics = sample_frame_figures(results_dir, list(rs["session"]), out)
    if pics:
        sid, files = pics
        parts.append(f"A rendered frame of `{sid}` (the sample frame its log carries), colour and depth:\n\n"
                     + " ".join(f"![{f}]({f})" for f in files))
    return "\n\n".join(parts)
