"""``teleop-sim graph-use``: does a learned method use the graph? Measured at test time on logs.

For each log and each learned method (default: every registered method made from a checkpoint)
the session is replayed noise-free four times through the same checkpoint
(:class:`inc3d.methods.ablation.GraphAblation`): ``full``; ``no_edges`` (every relation dropped
from every update, nodes unchanged); ``no_context`` (no CLS node and E_g = 0, as Baseline 2 runs a
network; Baseline 1: its mean-of-embeddings context set to 0; Baseline 2 has none: n/a);
``no_graph`` (no edges and no relation pooling over the same-class nodes of an update: a node sees
the others only through the context; equal to ``no_edges`` for a network without pooling). The
passthrough (the robot's own boxes) is replayed once. Only the final scene is scored, as in the
evaluator's ``objects`` table: each ground-truth object is paired with the robot node it came from
(:meth:`teleop_sim.evaluate.session.SessionData.pairing`: the diagnostics of a rendered log, the
identity for an oracle one); missed and lost objects have no layout error and are left out, false
nodes are never scored. No meshes are sampled (no CD / F-score): the measurement is cheap.

**Identical siblings.** An object has an identical sibling when another object of the same room
has the same class and the same ``asset_id`` in the ground truth (the chairs of a dining set,
mirrored nightstands); :func:`sibling_groups`. The grouping is the truth's, by true object id,
mapped to the robot's nodes through the pairing.

**Reference row** ``sibling_mean``: the passthrough's boxes with each object's size replaced by the
mean of the robot's size estimates over the paired members of its set of identical siblings
(centre, yaw and asset unchanged). It uses the *truth* grouping, which no method is given: an
upper bound of what relations between identical objects could give a method.

Output: ``OUT/graph_use.parquet``, one row per (session, method, mode, paired object) with the
predicted box, the errors and ``has_sibling``; ``OUT/graph_use.json``, the job (logs, methods,
checkpoints, wall time). :func:`graph_use_table`, :func:`sibling_table` and
:func:`sibling_by_category` turn the rows into the
report's tables (docs/evaluation.md, "Graph use").
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Sequence

#: what a graph-use row's ``method`` is for the reference (truth-grouped sibling mean of the robot's sizes)
SIBLING_MEAN = "sibling_mean"
GRAPH_USE_FILE = "graph_use.parquet"
GRAPH_USE_JOB = "graph_use.json"
_BOX = ("cx", "cy", "cz", "sx", "sy", "sz", "yaw")
#: an object whose predicted centre or size moved by more than CHANGE_TOL_M (0.1 mm), or its yaw by
#: more than CHANGE_TOL_RAD (0.1 deg), counts as changed: well above float32 rounding (~1e-6 m at
#: 10 m), which summing a graph layer's messages in another order can move a prediction by
CHANGE_TOL_M = 1e-4
CHANGE_TOL_RAD = math.radians(0.1)


def sibling_groups(scene) -> dict[int, int]:
    """True object id -> size of its set of identical siblings (same class and same ``asset_id``
    in the room; 1 = no sibling). An object without an asset id has no sibling."""
    key = {o.id: (o.cls, o.asset_id) for o in scene.objects}
    counts = Counter(k for k in key.values() if k[1] is not None)
    return {i: (counts[k] if k[1] is not None else 1) for i, k in key.items()}


def replay(session, generator) -> dict:
    """Hand every received update of ``session`` to ``generator`` in arrival order (noise-free, on
    one torch thread, untimed) and return its final ``scene()`` (node id -> PlacedObject)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        generator.reset(session.ground_truth.scene_id)
        for a in session.arrivals:
            u = a.update
            if u.new_objects or u.new_relations:
                generator.apply(u)
        return dict(generator.scene())
    finally:
        torch.set_num_threads(threads)


def object_rows(session, placed: dict, method: str, mode: str, pairing=None, groups=None) -> list[dict]:
    """One row per ground-truth object that has a final placement (paired through ``pairing``)."""
    import numpy as np

    from inc3d.metrics import layout_errors

    pairing = pairing or session.pairing()
    groups = groups if groups is not None else sibling_groups(session.ground_truth)
    to_node = pairing.truth_to_node
    pairs = [(o, placed[n]) for o in session.ground_truth.objects
             if (n := to_node.get(o.id)) is not None and n in placed]
    if not pairs:
        return []
    err = layout_errors([p.box for _, p in pairs], [o.box for o, _ in pairs])
    rows = []
    for k, (o, p) in enumerate(pairs):
        box = np.asarray(p.box.as_array(), dtype=np.float64)
        rows.append({"session": session.session_id, "room_type": session.room_type,
                     "perception": session.perception_mode, "method": method, "mode": mode,
                     "object_id": int(o.id), "node_id": int(to_node[o.id]), "gt_cls": o.cls,
                     "gt_asset": o.asset_id, "sibling_group": int(groups.get(o.id, 1)),
                     "has_sibling": bool(groups.get(o.id, 1) > 1),
                     "e_pos_cm": float(err.pos_cm[k]), "e_size_cm": float(err.size_cm[k]),
                     "e_ang_deg": float(err.ang_deg[k]), "pred_asset": p.asset_id,
                     "same_asset": p.asset_id is not None and p.asset_id == o.asset_id,
                     **{f"pred_{c}": float(v) for c, v in zip(_BOX, box)}})
    return rows


def sibling_mean_placements(session, placed: dict, pairing=None) -> dict:
    """The reference: ``placed`` (the passthrough's final scene) with each paired object's size
    replaced by the mean size of the paired members of its set of identical siblings (truth
    grouping: same class and asset id in the ground truth); centre, yaw and asset unchanged."""
    import numpy as np

    from inc3d.graph import Box, PlacedObject

    pairing = pairing or session.pairing()
    to_node = pairing.truth_to_node
    members: dict[tuple, list[int]] = {}
    for o in session.ground_truth.objects:
        n = to_node.get(o.id)
        if o.asset_id is not None and n is not None and n in placed:
            members.setdefault((o.cls, o.asset_id), []).append(n)
    out = dict(placed)
    for nodes in members.values():
        if len(nodes) < 2:
            continue
        mean = np.mean([placed[n].box.size for n in nodes], axis=0)
        for n in nodes:
            p = placed[n]
            out[n] = PlacedObject(p.id, p.cls, Box(p.box.centre, mean, p.box.yaw), p.asset_id)
    return out


def measure_session(session, methods: Sequence[str], build, modes_of=None) -> tuple[list[dict], dict]:
    """Rows of one session: passthrough, its sibling-mean reference, and each method in each mode.

    Args:
        session: a :class:`teleop_sim.evaluate.session.SessionData`.
        methods: learned method names.
        build: ``build(method) -> Generator`` (the method as the evaluator would build it).
        modes_of: ``modes_of(method) -> modes`` (default :func:`inc3d.methods.ablation.applicable_modes`).

    Returns:
        (rows, seconds spent per method).
    """
    from inc3d.methods.ablation import GraphAblation, applicable_modes

    modes_of = modes_of or applicable_modes
    pairing = session.pairing()
    groups = sibling_groups(session.ground_truth)
    rows, spent = [], {}
    t = time.perf_counter()
    base = replay(session, build("passthrough"))
    rows += object_rows(session, base, "passthrough", "full", pairing, groups)
    rows += object_rows(session, sibling_mean_placements(session, base, pairing), SIBLING_MEAN, "full",
                        pairing, groups)
    spent["passthrough"] = time.perf_counter() - t
    for m in methods:
        t = time.perf_counter()
        gen = build(m)
        for mode in modes_of(m):
            rows += object_rows(session, replay(session, GraphAblation(gen, mode)), m, mode, pairing, groups)
        spent[m] = time.perf_counter() - t
    return rows, spent


def run_graph_use(logs: Sequence[str], out_dir, methods: Sequence[str] | None = None,
                  checkpoint_dir=None, assets_dir=None, progress=None) -> dict:
    """Measure every log; write ``OUT/graph_use.parquet`` and ``OUT/graph_use.json``; return the job.

    Methods are built as the evaluator builds them (:func:`teleop_sim.evaluate.sweep.default_method_factory`,
    the checkpoint of the session's room category) with the asset database the log names
    (:func:`teleop_sim.evaluate.sweep.resolve_assets`); ``checkpoint_dir`` None: each log the
    checkpoint set of its perception mode (:mod:`teleop_sim.evaluate.checkpoint_sets`).
    """
    import warnings

    import pandas as pd

    from inc3d.methods.ablation import learned_methods
    from teleop_sim.evaluate.session import load_session
    from teleop_sim.evaluate.sweep import default_method_factory, resolve_assets
    from teleop_sim.evaluate.checkpoint_sets import choose_checkpoints

    methods = list(learned_methods() if methods is None else methods)
    explicit = None if checkpoint_dir is None else str(checkpoint_dir)
    used_dirs: list[str] = []
    t0 = time.perf_counter()
    rows, spent = [], Counter()
    for i, log in enumerate(logs):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the evaluator reports damaged logs and assumed libraries
            session = load_session(log)
            assets = resolve_assets(None if assets_dir is None else str(assets_dir), session.config, log=f"log {log}")

        ckpt = choose_checkpoints(session.perception_mode, explicit).directory
        if ckpt not in used_dirs:
            used_dirs.append(ckpt)

        def build(m, session=session, assets=assets, ckpt=ckpt):
            return default_method_factory(m, assets=assets, checkpoint_dir=ckpt, category=session.room_type)

        r, s = measure_session(session, methods, build)
        rows += r
        spent.update(s)
        if progress:
            progress(i + 1, len(logs))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    df = pd.DataFrame(rows)
    df.to_parquet(out / GRAPH_USE_FILE, index=False)
    job = {"logs": [Path(p).name for p in logs], "methods": methods,
           "checkpoint_dir": "; ".join(used_dirs) or explicit,
           "elapsed_s": time.perf_counter() - t0, "seconds_per_method": dict(spent), "n_rows": len(df)}
    (out / GRAPH_USE_JOB).write_text(json.dumps(job, indent=1, sort_keys=True))
    return job


def read_graph_use(results_dir):
    """``(rows, job)`` of a results directory, or ``(None, {})`` when it has no graph-use data."""
    import pandas as pd

    p = Path(results_dir) / GRAPH_USE_FILE
    if not p.is_file():
        return None, {}
    j = Path(results_dir) / GRAPH_USE_JOB
    return pd.read_parquet(p), (json.loads(j.read_text()) if j.is_file() else {})


# -- tables ----------------------------------------------------------------------------------------
def _mean(x) -> float:
    import numpy as np
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def graph_use_table(rows):
    """Per learned method and ablation: the full graph's errors and the signed change of removing
    the edges or the context, over the objects both runs placed.

    Columns: ``method``, ``ablation``, ``objects``, ``E_pos cm`` / ``E_size cm`` / ``E_ang deg`` /
    ``retrieval %`` of the full graph, ``ΔE_pos cm``, ``ΔE_size cm``, ``ΔE_ang deg``,
    ``Δretrieval %`` (ablated minus full; positive = worse for errors), ``|Δcentre| mm`` and
    ``|Δsize| mm`` (mean over objects of the L2 change of the predicted centre and size between
    the two runs: whether the output depends on the graph at all, even where the mean error does
    not move), ``|Δyaw| deg`` (mean absolute wrapped yaw change), ``changed %`` (objects whose
    centre or size moved by more than 0.1 mm or whose yaw moved by more than 0.1 deg, :data:`CHANGE_TOL_M`).
    A mode that does not apply (Baseline 2 has no context) is a row of n/a.
    """
    import numpy as np
    import pandas as pd

    from inc3d.methods.ablation import MODES
    from teleop_sim.report.tables import _order, label

    learned = rows[(rows["method"] != "passthrough") & (rows["method"] != SIBLING_MEAN)]
    key = ["session", "method", "object_id"]
    out = []
    for m in _order(learned["method"]):
        g = learned[learned["method"] == m]
        full = g[g["mode"] == "full"].set_index(key)
        for mode in MODES[1:]:
            ab = g[g["mode"] == mode].set_index(key)
            row = {"method": label(m), "ablation": mode.replace("_", " ")}
            if ab.empty:
                out.append({**row, "objects": "n/a"})
                continue
            f, a = full.align(ab, join="inner", axis=0)
            dc = np.linalg.norm(a[[f"pred_{c}" for c in _BOX[:3]]].to_numpy() - f[[f"pred_{c}" for c in _BOX[:3]]].to_numpy(), axis=1)
            ds = np.linalg.norm(a[[f"pred_{c}" for c in _BOX[3:6]]].to_numpy() - f[[f"pred_{c}" for c in _BOX[3:6]]].to_numpy(), axis=1)
            dyaw = np.abs(np.angle(np.exp(1j * (a["pred_yaw"].to_numpy() - f["pred_yaw"].to_numpy()))))
            changed = (dc > CHANGE_TOL_M) | (ds > CHANGE_TOL_M) | (dyaw > CHANGE_TOL_RAD)
            out.append({**row, "objects": int(len(f)),
                        "E_pos cm": _mean(f["e_pos_cm"]), "E_size cm": _mean(f["e_size_cm"]),
                        "E_ang deg": _mean(f["e_ang_deg"]), "retrieval %": 100 * _mean(f["same_asset"]),
                        "ΔE_pos cm": _mean(a["e_pos_cm"]) - _mean(f["e_pos_cm"]),
                        "ΔE_size cm": _mean(a["e_size_cm"]) - _mean(f["e_size_cm"]),
                        "ΔE_ang deg": _mean(a["e_ang_deg"]) - _mean(f["e_ang_deg"]),
                        "Δretrieval %": 100 * (_mean(a["same_asset"]) - _mean(f["same_asset"])),
                        "|Δcentre| mm": 1000 * _mean(dc), "|Δsize| mm": 1000 * _mean(ds),
                        "|Δyaw| deg": float(np.degrees(_mean(dyaw))),
                        "changed %": 100 * _mean(changed)})
    return pd.DataFrame(out)


#: the reference row's name in the sibling tables
SIBLING_MEAN_LABEL = "robot sizes averaged over identical siblings (truth grouping)"


def _sibling_methods(full) -> list[str]:
    """The methods of the full-graph rows, learned ones first, then passthrough and the reference."""
    from teleop_sim.report.tables import _order

    order = [m for m in _order(full["method"]) if m not in ("passthrough", SIBLING_MEAN)]
    return order + [m for m in ("passthrough", SIBLING_MEAN) if m in set(full["method"])]


def _size_deltas(rows, sel, g, modes) -> dict:
    """``ΔE_size cm {mode}`` of each ablation mode over the rows ``sel`` (a mask of ``rows``)
    against their full-graph rows ``g``, over the objects both runs placed; NaN where the mode did
    not run."""
    key = ["session", "method", "object_id"]
    out = {}
    for mode in modes:
        col = f"ΔE_size cm {mode.replace('_', ' ')}"
        ab = rows[sel & (rows["mode"] == mode)]
        if ab.empty:
            out[col] = math.nan
            continue
        f, a = g.set_index(key).align(ab.set_index(key), join="inner", axis=0)
        out[col] = _mean(a["e_size_cm"]) - _mean(f["e_size_cm"])
    return out


def sibling_table(rows):
    """Objects with an identical sibling in their room against those without, per method (full
    graph), with the passthrough and the truth-grouped sibling-mean reference.

    Columns: ``method``, ``group`` (``with sibling`` / ``no sibling``), ``objects``, ``E_pos cm``,
    ``E_size cm``, ``E_ang deg``, ``retrieval %``, and for the learned methods ``ΔE_size cm no
    edges`` / ``ΔE_size cm no context`` / ``ΔE_size cm no graph`` (the size-error change of the
    ablations within the group).
    """
    import pandas as pd

    from teleop_sim.report.tables import label

    full = rows[rows["mode"] == "full"]
    out = []
    for m in _sibling_methods(full):
        for flag, group in ((True, "with sibling"), (False, "no sibling")):
            g = full[(full["method"] == m) & (full["has_sibling"] == flag)]
            row = {"method": SIBLING_MEAN_LABEL if m == SIBLING_MEAN else label(m), "group": group,
                   "objects": int(len(g)), "E_pos cm": _mean(g["e_pos_cm"]), "E_size cm": _mean(g["e_size_cm"]),
                   "E_ang deg": _mean(g["e_ang_deg"]), "retrieval %": 100 * _mean(g["same_asset"])}
            sel = (rows["method"] == m) & (rows["has_sibling"] == flag)
            row.update(_size_deltas(rows, sel, g, ("no_edges", "no_context", "no_graph")))
            out.append(row)
    return pd.DataFrame(out)


def sibling_by_category(rows):
    """The objects *with* an identical sibling, per room category and method: where relations can
    carry information, does removing them cost anything?

    Columns: ``category``, ``method``, ``objects`` (with a sibling), ``siblings %`` (of the
    category's paired objects), ``E_size cm`` of the full graph, ``ΔE_size cm no edges`` and
    ``ΔE_size cm no graph`` (ablated minus full over the objects both runs placed; NaN where the
    mode did not run); the passthrough and the truth-grouped sibling-mean reference have only
    ``E_size cm``.
    """
    import pandas as pd

    from teleop_sim.report.tables import label

    full = rows[rows["mode"] == "full"]
    out = []
    for cat in sorted(full["room_type"].unique()):
        share = 100 * sibling_share(rows[rows["room_type"] == cat])
        for m in _sibling_methods(full):
            sel = (rows["method"] == m) & (rows["room_type"] == cat) & rows["has_sibling"]
            g = rows[sel & (rows["mode"] == "full")]
            if g.empty:
                continue
            out.append({"category": cat, "method": SIBLING_MEAN_LABEL if m == SIBLING_MEAN else label(m),
                        "objects": int(len(g)), "siblings %": share, "E_size cm": _mean(g["e_size_cm"]),
                        **_size_deltas(rows, sel, g, ("no_edges", "no_graph"))})
    return pd.DataFrame(out)


def sibling_share(rows) -> float:
    """Fraction of the passthrough's paired objects that have an identical sibling."""
    p = rows[(rows["method"] == "passthrough") & (rows["mode"] == "full")]
    return _mean(p["has_sibling"]) if len(p) else math.nan


#: decimals per column-name suffix in the markdown tables (first match wins: the deltas first)
DIGITS = {"ΔE_pos cm": 4, "ΔE_size cm": 4, "ΔE_ang deg": 4, "Δretrieval %": 2, "|Δyaw| deg": 4, "no edges": 4,
          "no context": 4, "no graph": 4, "mm": 3, "cm": 2, "deg": 2, "%": 1}


def markdown_tables(rows) -> str:
    """Both tables as markdown (4 decimals for the deltas, 2 for the errors, 3 for the mm)."""
    from teleop_sim.report.tables import markdown

    return ("Removing the edges / the context at test time (signed change against the full graph):\n\n"
            + markdown(graph_use_table(rows), 2, col_digits=DIGITS)
            + f"\n\nObjects with an identical sibling in their room ({100 * sibling_share(rows):.1f} % of the "
              "robot's paired objects) against those without, full graph:\n\n"
            + markdown(sibling_table(rows), 2, col_digits=DIGITS)
            + "\n\nThe objects with an identical sibling, per room category (the size-error change when the edges, "
              "or the edges and the same-class pooling, are removed):\n\n"
            + markdown(sibling_by_category(rows), 2, col_digits=DIGITS))


# -- command line ----------------------------------------------------------------------------------
def register(subparsers) -> None:
    p = subparsers.add_parser("graph-use", help="does a learned method use the graph? edges / context removed at "
                                                "test time, and objects with identical siblings apart",
                              description=__doc__.splitlines()[0])
    p.add_argument("logs", nargs="+", help="MCAP session logs, or directories of them")
    p.add_argument("--out", required=True, help="results directory: graph_use.parquet / graph_use.json go there "
                                                "(an evaluate results directory: the report then has the section)")
    p.add_argument("--methods", default=None, help="comma-separated learned methods (default: every method made "
                                                   "from a checkpoint)")
    p.add_argument("--checkpoints", default=None,
                   help="checkpoint directory (default: each log the packaged set of its perception mode)")
    p.add_argument("--assets", default=None, help="asset database dir (default: from the log config)")
    p.add_argument("--sessions", type=int, default=None,
                   help="use only the first N logs of each room category (default: all)")
    p.set_defaults(func=main)


def first_per_category(logs: Sequence[str], n: int | None) -> list[str]:
    """The first ``n`` logs of each room category, in the given order; the category is the log
    name's part before ``-`` (``bedroom-test-00003__...``); all when ``n`` is None."""
    if n is None:
        return list(logs)
    seen: Counter = Counter()
    out = []
    for p in logs:
        c = Path(p).name.split("-", 1)[0]
        if seen[c] < n:
            seen[c] += 1
            out.append(p)
    return out


def main(args) -> int:
    from inc3d.errors import check_output_dir
    from teleop_sim.evaluate.command import expand_logs
    from teleop_sim.evaluate.session import EvaluationError

    try:
        if args.sessions is not None and args.sessions < 1:
            raise ValueError(f"--sessions must be >= 1, got {args.sessions}")
        check_output_dir(args.out, "--out results directory", create=False)
        logs = first_per_category(expand_logs(args.logs), args.sessions)
        missing = [p for p in logs if not Path(p).is_file()]
        if missing:
            raise EvaluationError(f"log {missing[0]} does not exist")
        methods = None
        if args.methods is not None:
            from inc3d.methods.ablation import learned_methods
            methods = [m.strip() for m in args.methods.split(",") if m.strip()]
            bad = [m for m in methods if m not in learned_methods()]
            if bad or not methods:
                raise ValueError(f"--methods: expected learned methods among {', '.join(learned_methods())}, "
                                 f"got {args.methods!r}")
        job = run_graph_use(logs, args.out, methods, args.checkpoints, args.assets,
                            progress=lambda i, n: print(f"\rgraph-use {i}/{n}", end="", file=sys.stderr))
        print(file=sys.stderr)
    except (EvaluationError, ValueError) as e:
        print(f"teleop-sim graph-use: error: {e}", file=sys.stderr)
        return 2
    rows, _ = read_graph_use(args.out)
    print(markdown_tables(rows))
    print(f"\n{len(job['logs'])} logs, {len(job['methods'])} methods, {job['elapsed_s']:.1f} s -> "
          f"{Path(args.out) / GRAPH_USE_FILE}")
    return 0
