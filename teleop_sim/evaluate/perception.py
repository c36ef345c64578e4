"""How well the robot perceived: its emitted nodes against the truth, and its odometry drift.

Method-independent, from the simulator's diagnostics of a rendered session (an oracle log has
none, and gives an empty table and no perception numbers):

- :func:`node_table`: one row per emitted node: pairing status (``matched`` / ``false_positive``
  / ``duplicate``, :mod:`teleop_sim.evaluate.pairing`), true and estimated class, visible
  fraction, frames seen, points, and for a node with a true object the errors of the robot's
  estimate **as emitted** (``est_box`` of the diagnostics, in the robot's drifting frame, so
  drift is part of the error) against the true box: E_pos, E_size (L2, cm), E_ang (deg).
- :func:`drift_summary`: odometry drift from the per-frame poses: final position error (m),
  final yaw error (deg), path length (m, along the true poses) and the drift per metre travelled.
- :func:`perception_summary`: the session's perception numbers (node counts, misclassification
  rate over matched nodes, mean errors of matched nodes, drift).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from inc3d.graph import Box, wrap_angle
from inc3d.metrics import layout_errors

NODE_COLUMNS = ("node_id", "status", "true_id", "true_class", "est_class", "misclassified", "visible_fraction",
                "frames_seen", "n_points", "emit_frame", "emit_time_ns", "step", "e_pos_cm", "e_size_cm", "e_ang_deg")


_NODE_DTYPES = {"node_id": "int64", "status": "string", "true_id": "Int64", "true_class": "string",
                "est_class": "string", "misclassified": "boolean", "visible_fraction": "float64",
                "frames_seen": "int64", "n_points": "int64", "emit_frame": "int64", "emit_time_ns": "int64",
                "step": "Int64", "e_pos_cm": "float64", "e_size_cm": "float64", "e_ang_deg": "float64"}


def _typed(df: pd.DataFrame) -> pd.DataFrame:
    """One dtype per column whatever the rows (nullable ints and booleans), so that every
    session's ``nodes.parquet`` has the same schema and the tables concatenate."""
    return df.astype(_NODE_DTYPES)


_EMPTY_NODES = _typed(pd.DataFrame({c: pd.Series(dtype=object) for c in NODE_COLUMNS}))


def node_table(session, pairing=None) -> pd.DataFrame:
    """One row per emitted node of a rendered session (columns :data:`NODE_COLUMNS`)."""
    diags = session.perception.get("diagnostics", []) if session.perception else []
    if not diags:  # an oracle session: the empty table (a copy of one made once)
        return _EMPTY_NODES.copy()
    pairing = pairing if pairing is not None else session.pairing()
    gt = session.ground_truth.object_by_id()
    fp, dup = set(pairing.false_positives), set(pairing.duplicates)
    rows = []
    for d in diags:
        node = int(d["node_id"])
        status = "false_positive" if node in fp else "duplicate" if node in dup else "matched"
        t = d.get("true_id")
        truth = gt.get(int(t)) if t is not None else None
        e = (math.nan, math.nan, math.nan)
        box = d.get("est_box")
        if truth is not None and box is not None:
            err = layout_errors([Box(box["centre"], box["size"], box["yaw"])], [truth.box])
            e = (float(err.pos_cm[0]), float(err.size_cm[0]), float(err.ang_deg[0]))
        true_class = d.get("true_class")
        rows.append({"node_id": node, "status": status, "true_id": None if t is None else int(t),
                     "true_class": true_class, "est_class": d.get("est_class"),
                     "misclassified": None if true_class is None else bool(d.get("est_class") != true_class),
                     "visible_fraction": float(d.get("visible_fraction", math.nan)),
                     "frames_seen": int(d.get("frames_seen", 0)), "n_points": int(d.get("n_points", 0)),
                     "emit_frame": int(d.get("emit_frame", 0)), "emit_time_ns": int(d.get("emit_time_ns", 0)),
                     "step": d.get("step"), "e_pos_cm": e[0], "e_size_cm": e[1], "e_ang_deg": e[2]})
    return _typed(pd.DataFrame(rows, columns=list(NODE_COLUMNS)))


def flags(series) -> np.ndarray:
    """(N,) float64 of a boolean column (1.0 / 0.0, NaN where unknown)."""
    return pd.Series(series).astype("Float64").to_numpy(dtype=np.float64, na_value=np.nan)


def drift_summary(frames: dict) -> dict:
    """Odometry drift of the per-frame poses (``true_pose``, ``est_pose``: (F, 3) x, y m, yaw rad).

    Returns:
        ``drift_final_m`` (position error at the last frame), ``drift_final_deg`` (absolute wrapped
        yaw error at the last frame), ``path_m`` (length of the true path), ``drift_per_m``
        (``drift_final_m / path_m``, NaN on a path shorter than 1 cm), ``drift_max_m``, ``n_frames``,
        ``n_frames_skipped``; NaN values when there is no frame.
    """
    tp = np.asarray(frames.get("true_pose", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
    ep = np.asarray(frames.get("est_pose", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
    skipped = frames.get("skipped", [])
    n = len(tp)
    if n == 0 or len(ep) != n:
        return {"drift_final_m": math.nan, "drift_final_deg": math.nan, "path_m": math.nan, "drift_per_m": math.nan,
                "drift_max_m": math.nan, "n_frames": n, "n_frames_skipped": 0}
    pos = np.linalg.norm(ep[:, :2] - tp[:, :2], axis=1)
    yaw = abs(float(wrap_angle(ep[-1, 2] - tp[-1, 2])))
    path = float(np.linalg.norm(np.diff(tp[:, :2], axis=0), axis=1).sum())
    return {"drift_final_m": float(pos[-1]), "drift_final_deg": math.degrees(yaw), "path_m": path,
            "drift_per_m": float(pos[-1]) / path if path >= 0.01 else math.nan, "drift_max_m": float(pos.max()),
            "n_frames": n, "n_frames_skipped": int(sum(s is not None for s in skipped))}


def perception_summary(session, nodes: pd.DataFrame, pairing) -> dict:
    """The session's perception numbers (keys prefixed ``perc_`` in the session row)."""
    mode = session.perception_mode
    out = {"perception": mode, **pairing.counts(), "n_nodes_emitted": int(len(nodes))}
    if mode != "rendered":
        return out
    m = nodes[nodes["status"] == "matched"]
    mis = pd.Series(flags(m["misclassified"])) if len(m) else pd.Series(dtype=float)
    out.update({
        "perc_misclass_rate": float(mis.mean()) if len(mis) else math.nan,
        "perc_e_pos_cm": float(m["e_pos_cm"].mean()) if len(m) else math.nan,
        "perc_e_size_cm": float(m["e_size_cm"].mean()) if len(m) else math.nan,
        "perc_e_ang_deg": float(m["e_ang_deg"].mean()) if len(m) else math.nan,
        "perc_visible_mean": float(m["visible_fraction"].mean()) if len(m) else math.nan,
    })
    out.update({f"perc_{k}": v for k, v in drift_summary(session.perception.get("frames", {})).items()})
    return out
