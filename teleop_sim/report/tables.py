"""The report's tables, computed from the results files (never typed in).

Every function takes the tables of :func:`teleop_sim.evaluate.read_results` (``sessions``,
``objects``) and returns a :class:`pandas.DataFrame` ready for :func:`markdown`. Only noise-free
units (``noise == "none"``) enter Tables 1-4 and the link table; Table 5 uses the noise sweep.

Averaging: layout errors are means over *generated* objects (missing objects have none); CD and
F-score are means over *all* ground-truth objects, a missing object counting as one point at its
GT centre and F-score 0; runtime is the mean over updates of a session, then over sessions.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from inc3d.noise import NOISE_TYPES

#: Method order in tables (others follow alphabetically).
METHOD_ORDER = ("incremental3d", "incremental3d_nocurriculum", "baseline1", "baseline2", "passthrough")
METHOD_LABELS = {"incremental3d": "Incremental3D", "incremental3d_nocurriculum": "Incremental3D w/o curriculum",
                 "baseline1": "Baseline 1 (full regeneration)", "baseline2": "Baseline 2 (local only)",
                 "passthrough": "Passthrough (robot estimates)"}
STREAM_LABELS = {"rgbd_raw": "raw RGB-D", "rgbd_compressed": "compressed RGB-D", "pointcloud": "point cloud"}
NOISE_LABELS = {"node_label": "wrong node labels", "edge_predicate": "wrong edge predicates",
                "missing_edge": "missing edges", "missing_node": "missing nodes"}


def _order(methods) -> list[str]:
    present = list(dict.fromkeys(methods))
    return [m for m in METHOD_ORDER if m in present] + sorted(m for m in present if m not in METHOD_ORDER)


def label(method: str) -> str:
    return METHOD_LABELS.get(method, method)


def _clean(df: pd.DataFrame) -> pd.DataFrame:
    return df[df["noise"] == "none"] if "noise" in df else df


def _fmt(v, digits=3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f"{v:.{digits}f}"
    return str(v)


def markdown(df: pd.DataFrame, digits: int = 3, index: bool = False, col_digits: dict | None = None) -> str:
    """A GitHub markdown table of ``df`` (floats with ``digits`` decimals, NaN as an en dash).

    ``col_digits`` maps a column-name suffix (e.g. ``"Hz"``) to its own number of decimals.
    """
    if index:
        df = df.reset_index()
    if df.empty:
        return ""
    cols = [str(c) for c in df.columns]
    per = [next((d for suf, d in (col_digits or {}).items() if c.endswith(suf)), digits) for c in cols]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for row in df.itertuples(index=False):
        lines.append("| " + " | ".join(_fmt(v, d) for v, d in zip(row, per)) + " |")
    return "\n".join(lines)


def runtime_table(sessions: pd.DataFrame) -> pd.DataFrame:
    """Table 1: seconds per update (mean, p95) and Hz per method and room category."""
    s = _clean(sessions)
    rows = []
    for m in _order(s["method"]):
        row = {"method": label(m)}
        for cat in sorted(s["room_type"].unique()):
            g = s[(s["method"] == m) & (s["room_type"] == cat)]
            if len(g):
                mean = g["compute_s_mean"].mean()
                row[f"{cat} s/update"] = mean
                row[f"{cat} Hz"] = 1.0 / mean if mean > 0 else math.nan
        g = s[s["method"] == m]
        row["all p95 s"] = g["compute_s_p95"].mean()
        row["output rate Hz (realtime)"] = g["update_rate_hz"].mean()
        rows.append(row)
    return pd.DataFrame(rows)


def layout_table(objects: pd.DataFrame) -> pd.DataFrame:
    """Table 2: E_pos (cm), E_size (cm), E_ang (deg) per method and room category."""
    o = _clean(objects)
    o = o[~o["missing"]]
    rows = []
    for m in _order(o["method"]):
        for cat in [*sorted(o["room_type"].unique()), "all"]:
            g = o[(o["method"] == m) & ((o["room_type"] == cat) if cat != "all" else True)]
            if len(g):
                rows.append({"method": label(m), "category": cat, "objects": len(g), "E_pos cm": g["e_pos_cm"].mean(),
                             "E_size cm": g["e_size_cm"].mean(), "E_ang deg": g["e_ang_deg"].mean()})
    return pd.DataFrame(rows)


def shape_table(objects: pd.DataFrame) -> pd.DataFrame:
    """Table 3: Chamfer distance (m) and F-score@0.1 m per method and room category."""
    o = _clean(objects)
    rows = []
    for m in _order(o["method"]):
        for cat in [*sorted(o["room_type"].unique()), "all"]:
            g = o[(o["method"] == m) & ((o["room_type"] == cat) if cat != "all" else True)]
            if len(g):
                rows.append({"method": label(m), "category": cat, "objects": len(g), "missing": int(g["missing"].sum()),
                             "CD m": g["cd"].mean(), "F-score": g["fscore"].mean(),
                             "retrieval acc": g["same_asset"].astype(float).mean()})
    return pd.DataFrame(rows)


def curriculum_table(objects: pd.DataFrame) -> pd.DataFrame:
    """Table 4: Incremental3D with and without the curriculum, per category."""
    o = _clean(objects)
    o = o[o["method"].isin(["incremental3d", "incremental3d_nocurriculum"])]
    rows = []
    for cat in [*sorted(o["room_type"].unique()), "all"]:
        for m in _order(o["method"]):
            g = o[(o["method"] == m) & ((o["room_type"] == cat) if cat != "all" else True)]
            if not len(g):
                continue
            p = g[~g["missing"]]
            rows.append({"category": cat, "training": "curriculum" if m == "incremental3d" else "no curriculum",
                         "E_pos cm": p["e_pos_cm"].mean(), "E_size cm": p["e_size_cm"].mean(),
                         "E_ang deg": p["e_ang_deg"].mean(), "CD m": g["cd"].mean(), "F-score": g["fscore"].mean(),
                         "retrieval acc": g["same_asset"].astype(float).mean()})
    return pd.DataFrame(rows)


def noise_table(objects: pd.DataFrame, method: str = "incremental3d") -> pd.DataFrame:
    """Table 5 (long form): CD and F-score per noise kind and rate, with CD_0/CD_i and F_i/F_0.

    The rate-0 reference is the noise-free evaluation of the same sessions (those in the sweep).
    """
    o = objects[objects["method"] == method]
    noisy_sessions = set(o[o["noise"] != "none"]["session"])
    if not noisy_sessions:
        return pd.DataFrame()
    o = o[o["session"].isin(noisy_sessions)]
    base = o[o["noise"] == "none"]
    cd0, f0 = base["cd"].mean(), base["fscore"].mean()
    rows = []
    for kind in NOISE_TYPES:
        rows.append({"noise": NOISE_LABELS[kind], "rate %": 0, "CD m": cd0, "F-score": f0, "CD_0/CD_i": 1.0,
                     "F_i/F_0": 1.0})
        for r in sorted(o[o["noise_kind"] == kind]["noise_rate"].unique()):
            g = o[(o["noise_kind"] == kind) & np.isclose(o["noise_rate"], r)]
            cd, f = g["cd"].mean(), g["fscore"].mean()
            rows.append({"noise": NOISE_LABELS[kind], "rate %": int(round(r * 100)), "CD m": cd, "F-score": f,
                         "CD_0/CD_i": cd0 / cd if cd > 0 else math.nan, "F_i/F_0": f / f0 if f0 > 0 else math.nan})
    return pd.DataFrame(rows)


def noise_counts(sessions: pd.DataFrame, method: str = "incremental3d") -> pd.DataFrame:
    """Items actually corrupted per noise kind and rate: sum of floor(p N) over sessions / sum of N.

    With N nodes in a room, floor(p N) is 0 for p < 1 / N: small rooms see no corruption at low rates.
    """
    s = sessions[(sessions["method"] == method) & (sessions["noise"] != "none")]
    if s.empty:
        return pd.DataFrame()
    rows = []
    for kind in NOISE_TYPES:
        row = {"noise": NOISE_LABELS[kind]}
        for r in sorted(s[s["noise_kind"] == kind]["noise_rate"].unique()):
            g = s[(s["noise_kind"] == kind) & np.isclose(s["noise_rate"], r)]
            row[f"{int(round(r * 100))} %"] = f"{int(g['noise_corrupted'].sum())}/{int(g['noise_items'].sum())}"
        rows.append(row)
    return pd.DataFrame(rows)


def noise_wide(long: pd.DataFrame, value: str) -> pd.DataFrame:
    """Table 5 (wide form): one row per noise kind, one column per rate (%)."""
    if long.empty:
        return long
    w = long.pivot_table(index="noise", columns="rate %", values=value, aggfunc="mean")
    w.columns = [f"{c} %" for c in w.columns]
    order = [NOISE_LABELS[k] for k in NOISE_TYPES if NOISE_LABELS[k] in w.index]
    return w.loc[order].reset_index()


def link_table(sessions: pd.DataFrame, units: list[dict], method: str = "incremental3d") -> pd.DataFrame:
    """Link comparison: scene-graph updates next to raw RGB-D / point-cloud streams, per link.

    Per link: mean wire bytes per update, the scene-graph stream's mean bandwidth (all wire bytes
    over all session time, robot start to last arrival), the end-to-end latency (send to placed meshes, realtime pacing) of ``method``
    (passthrough if absent); then each comparison stream recorded in the logs: bytes per frame,
    offered load, delivery latency p50/p95 and frames lost. The scene-graph rows also give the share
    of ground-truth objects missing from the final scene and the F-score (what a lost update costs).
    A session whose link statistics are incomplete (``link_stats_complete`` False: a truncated or
    damaged log) is left out of bytes/msg and kbit/s; its loss is counted over the statistics
    present; the ``link stats`` column says how many sessions that concerns.
    """
    s = _clean(sessions)
    if method not in set(s["method"]):
        method = "passthrough" if "passthrough" in set(s["method"]) else (s["method"].iloc[0] if len(s) else method)
    streams: dict[tuple[str, str], dict] = {}
    seen = set()
    for u in units:
        summ = u.get("summary", {})
        if summ.get("noise") != "none" or u.get("source") in seen:
            continue
        seen.add(u.get("source"))
        spec_source = {d.get("name"): d.get("frame_bytes_source", "nominal")
                       for d in (u.get("session_config", {}).get("streams") or []) if isinstance(d, dict)}
        for name, st in (u.get("streams") or {}).items():
            acc = streams.setdefault((summ.get("link"), name), {"bytes": [], "kbps": [], "lat": [], "lost": 0,
                                                                "frames": 0})
            acc["bytes"].append(st.get("bytes_per_msg", 0.0))
            acc["kbps"].append(st.get("offered_kbps", 0.0))
            acc["lat"] += list(st.get("latencies_ns", []))
            acc["lost"] += int(st.get("lost", 0))
            acc["frames"] += int(st.get("frames", 0))
            acc["rate_hz"] = float(st.get("rate_hz", 0.0))
            acc.setdefault("sources", set()).add(spec_source.get(name, "nominal"))
    rows = []
    for link in sorted(s["link"].unique()):
        g = s[(s["link"] == link) & (s["method"] == method)]
        if not len(g):
            continue
        # Sessions whose link statistics are incomplete (a truncated log) count for latency and
        # accuracy, but not for bytes, bandwidth or loss: what is missing is missing, not lost.
        complete = g["link_stats_complete"].fillna(True).astype(bool) if "link_stats_complete" in g else \
            pd.Series(True, index=g.index)
        gc = g[complete]
        if "n_link_stats" in g:
            n_stats, n_lost = g["n_link_stats"].fillna(0).sum(), g["n_link_lost"].fillna(0).sum()
        else:
            n_stats, n_lost = gc["n_sent"].sum(), gc["n_sent"].sum() - gc["n_updates"].sum()
        rows.append({"link": link, "stream": f"scene-graph updates ({label(method)})",
                     "bytes/msg": gc["wire_bytes_total"].sum() / gc["n_updates"].sum()
                     if gc["n_updates"].sum() > 0 else math.nan,
                     "offered kbit/s": 8e-3 * gc["wire_bytes_total"].sum() / gc["duration_s"].sum()
                     if gc["duration_s"].sum() > 0 else math.nan,
                     "latency p50 ms": g["latency_ms_p50"].mean(), "latency p95 ms": g["latency_ms_p95"].mean(),
                     "lost %": 100.0 * n_lost / n_stats if n_stats > 0 else math.nan,
                     "link stats": "complete" if complete.all() else
                     f"incomplete in {int((~complete).sum())} of {len(g)} sessions",
                     # sessions without ground truth (n_objects_gt 0) have no accuracy: NaN, not 0
                     "missing objects %": 100.0 * g["n_missing"].sum() / g["n_objects_gt"].sum()
                     if g["n_objects_gt"].sum() > 0 else float("nan"),
                     "F-score": float((pd.to_numeric(g["fscore"]).fillna(0) * g["n_objects_gt"]).sum()
                                      / g["n_objects_gt"].sum()) if g["n_objects_gt"].sum() > 0 else float("nan")})
        for (lk, name), acc in sorted(streams.items()):
            if lk != link:
                continue
            lat = np.asarray(acc["lat"], dtype=np.float64) / 1e6
            rate = acc.get("rate_hz", 0.0)
            rows.append({"link": link, "stream": f"{STREAM_LABELS.get(name, name)}"
                                                 + (f" {rate:g} Hz" if rate else "")
                                                 + f" ({'/'.join(sorted(acc.get('sources', {'nominal'})))})",
                         "bytes/msg": float(np.mean(acc["bytes"])),
                         "offered kbit/s": float(np.mean(acc["kbps"])),
                         "latency p50 ms": float(np.percentile(lat, 50)) if lat.size else math.nan,
                         "latency p95 ms": float(np.percentile(lat, 95)) if lat.size else math.nan,
                         "lost %": 100.0 * acc["lost"] / max(acc["frames"], 1)})
    return pd.DataFrame(rows)


def stress_table(sessions: pd.DataFrame) -> pd.DataFrame:
    """Stress test: robots sending at a fixed rate (links labelled ``...@<rate>Hz``), realtime pacing.

    Per link and method: the send rate, the rate placed scenes came out, compute time, the mean
    queueing delay and the end-to-end latency p50/p95. A method slower than the send rate queues.
    """
    s = _clean(sessions)
    s = s[s["link"].astype(str).str.contains("@") & (s["pacing"] == "realtime")]
    rows = []
    for link in sorted(s["link"].unique()):
        for m in _order(s[s["link"] == link]["method"]):
            g = s[(s["link"] == link) & (s["method"] == m)]
            rows.append({"link": link, "method": label(m), "sessions": len(g),
                         "send rate Hz": float(str(link).rsplit("@", 1)[1].rstrip("Hz")),
                         "output rate Hz": g["update_rate_hz"].mean(), "compute ms": 1e3 * g["compute_s_mean"].mean(),
                         "queue ms": g["queue_ms_mean"].mean(), "latency p50 ms": g["latency_ms_p50"].mean(),
                         "latency p95 ms": g["latency_ms_p95"].mean()})
    return pd.DataFrame(rows)


def paper_table(sessions: pd.DataFrame, objects: pd.DataFrame) -> pd.DataFrame:
    """Our headline numbers beside the paper's published ones (other data and hardware)."""
    from teleop_sim.report.paper import PAPER
    s, o = _clean(sessions), _clean(objects)
    rows = []
    for m, ref in PAPER.items():
        g, go = s[s["method"] == m], o[o["method"] == m]
        p = go[~go["missing"]] if len(go) else go
        ours = {"s/update": g["compute_s_mean"].mean() if len(g) else math.nan,
                "E_pos cm": p["e_pos_cm"].mean() if len(p) else math.nan,
                "E_size cm": p["e_size_cm"].mean() if len(p) else math.nan,
                "E_ang deg": p["e_ang_deg"].mean() if len(p) else math.nan,
                "CD m": go["cd"].mean() if len(go) else math.nan,
                "F-score": go["fscore"].mean() if len(go) else math.nan}
        rows.append({"method": label(m), "source": "paper (RTX 3070, SG-FRONT)", **ref})
        rows.append({"method": label(m), "source": "this run (CPU, synthetic rooms)", **ours})
    return pd.DataFrame(rows)
