"""Comparison tables of the default job: the same methods under other robots, checkpoints and seeds.

``teleop-sim run`` (rendered robot) evaluates, besides its main sweep, four *comparison legs*,
each into its own results directory listed in ``run.json`` under ``comparisons``:

- ``oracle_robot``: the same rooms recorded by the **oracle robot** (true boxes plus noise) on the
  default link, every method with the checkpoint set of that robot (``oracle``): the oracle robot's
  Tables 2 and 3, printed beside the rendered robot's;
- ``oracle_set``: the learned methods with the **oracle set** (trained on augmented ground truth)
  on the rendered robot's sessions, against the rendered set (trained on what the rendered robot
  perceives) on the same sessions: what training on perceived inputs buys;
- ``all_models``: the learned methods with the rendered set's ``{method}-all.pt``, models trained
  on the union of the three categories' training rooms (the paper's fourth column), on every
  category's sessions;
- ``seed1``: Incremental3D and Baseline 2 retrained with a second seed (``rendered/seed1/``):
  the seed spread.

Each table pools the final scenes' objects as Table 2 and 3 do (noise-free units, missed objects
left out of the layout errors and counted in the shape columns).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from teleop_sim.report import tables

#: The comparison legs, in report order: (key, title).
LEGS = (("oracle_robot", "oracle robot"), ("oracle_set", "oracle set on the rendered robot"),
        ("all_models", "models trained on all categories"), ("seed1", "second seed"))


def _objects(results_dir) -> pd.DataFrame | None:
    from teleop_sim.evaluate.session import EvaluationError
    from teleop_sim.evaluate.sweep import read_results

    try:
        return read_results(results_dir)["objects"]
    except EvaluationError:  # a leg with no finished unit: no table
        return None


def accuracy_by_method(objects: pd.DataFrame, sessions: set | None = None) -> pd.DataFrame:
    """Per method and category (+ ``all``): objects, E_pos, E_size (cm), E_ang (deg), CD (m),
    F-score, retrieval accuracy; ``sessions`` restricts to those session ids."""
    o = tables._clean(objects)
    if sessions is not None:
        o = o[o["session"].isin(sessions)]
    rows = []
    for m in tables._order(o["method"]):
        for cat in [*sorted(o["room_type"].unique()), "all"]:
            g = o[(o["method"] == m) & ((o["room_type"] == cat) if cat != "all" else True)]
            if not len(g):
                continue
            seen = g[~g["missing"]]
            rows.append({"method": m, "category": cat, "objects": len(g), "E_pos cm": seen["e_pos_cm"].mean(),
                         "E_size cm": seen["e_size_cm"].mean(), "E_ang deg": seen["e_ang_deg"].mean(),
                         "CD m": g["cd"].mean(), "F-score": g["fscore"].mean(),
                         "retrieval acc": g["same_asset"].astype(float).mean()})
    return pd.DataFrame(rows)


def side_by_side(left: pd.DataFrame, right: pd.DataFrame, left_name: str, right_name: str,
                 columns=("E_pos cm", "E_size cm", "E_ang deg", "CD m", "F-score")) -> pd.DataFrame:
    """One row per (method, category) present in both, ``column (left_name)`` then ``(right_name)``."""
    key = ["method", "category"]
    a = left[key + list(columns)].rename(columns={c: f"{c} ({left_name})" for c in columns})
    b = right[key + list(columns)].rename(columns={c: f"{c} ({right_name})" for c in columns})
    out = a.merge(b, on=key, how="inner")
    order = key + [f"{c} ({n})" for c in columns for n in (left_name, right_name)]
    out = out[order]
    out["method"] = out["method"].map(tables.label)
    return out


def seed_table(seed0: pd.DataFrame, seed1: pd.DataFrame,
               columns=("E_pos cm", "E_size cm", "E_ang deg", "CD m", "F-score")) -> pd.DataFrame:
    """Per (method, category) in both: each column as ``mean ± half the range`` over the two seeds."""
    key = ["method", "category"]
    both = seed0.merge(seed1, on=key, suffixes=(" s0", " s1"), how="inner")
    rows = []
    for _, r in both.iterrows():
        row = {"method": tables.label(r["method"]), "category": r["category"]}
        for c in columns:
            a, b = r[f"{c} s0"], r[f"{c} s1"]
            row[c] = f"{(a + b) / 2:.3f} ± {abs(a - b) / 2:.3f}"
        rows.append(row)
    return pd.DataFrame(rows)


def ordering(main: pd.DataFrame, spread: dict[str, float], column: str) -> str:
    """The methods of ``main`` (category ``all`` rows) ordered by ``column``, best first, joined
    by ``<``, or by ``≈`` where two neighbours differ by less than ``spread[column]`` (the larger
    seed half-range of that column; 0 when unknown)."""
    rows = main[main["category"] == "all"].sort_values(column)
    tol = spread.get(column, 0.0)
    parts = []
    prev = None
    for _, r in rows.iterrows():
        if prev is not None:
            parts.append("≈" if abs(r[column] - prev) < tol else "<")
        parts.append(f"{tables.label(r['method'])} ({r[column]:.2f})")
        prev = r[column]
    return " ".join(parts)


def seed_half_ranges(seed0: pd.DataFrame, seed1: pd.DataFrame, columns) -> dict[str, float]:
    """Per column, the largest half-difference between the two seeds over the (method, category)
    rows of both (category ``all`` included)."""
    both = seed0.merge(seed1, on=["method", "category"], suffixes=(" s0", " s1"), how="inner")
    return {c: float((both[f"{c} s0"] - both[f"{c} s1"]).abs().max() / 2) if len(both) else 0.0 for c in columns}


def _leg_accuracy(legs: dict, key: str, main_objects: pd.DataFrame):
    """``(main accuracy on the leg's sessions, the leg's accuracy, number of sessions)`` of the
    methods the leg ran, or None when the leg is absent or empty."""
    o = _objects(legs[key]) if key in legs else None
    if o is None or not len(o):
        return None
    sess = set(o["session"])
    other = accuracy_by_method(o)
    mine = accuracy_by_method(main_objects, sess)
    return mine[mine["method"].isin(set(other["method"]))], other, len(sess)


def comparison_sections(main_objects: pd.DataFrame, run: dict, section) -> list[str]:
    """The report sections of the comparison legs named in ``run['comparisons']`` (absent: none).

    Args:
        main_objects: the objects table of the main results (default link, rendered robot).
        run: the job record (``run.json``).
        section: the report's ``_section(title, body, note)`` formatter.
    """
    legs = run.get("comparisons") or {}
    if not legs:
        return []
    out = []
    main = accuracy_by_method(main_objects)
    main_set = run.get("checkpoint_set") or "rendered"
    fmt = dict(digits=3)

    o = _objects(legs["oracle_robot"]) if "oracle_robot" in legs else None
    if o is not None and len(main):
        other = accuracy_by_method(o)
        t = side_by_side(main, other, "rendered", "oracle")
        out.append(section(
            "Tables 2 and 3 beside: rendered robot and oracle robot", tables.markdown(t, **fmt),
            f"The same test rooms recorded by each robot over the default link; each robot's sessions are played "
            f"through the checkpoint set trained for it (rendered: set `{main_set}`, trained on what the rendered "
            f"robot perceives; oracle: set `oracle`, trained on ground truth with Gaussian noise). Errors as in "
            f"Tables 2 and 3 (E in cm / deg, CD in m)."))

    leg = _leg_accuracy(legs, "oracle_set", main_objects)
    if leg is not None and len(main):
        mine, other, n_sess = leg
        t = side_by_side(mine, other, "rendered set", "oracle set",
                         columns=("E_pos cm", "E_size cm", "E_ang deg", "CD m", "F-score", "retrieval acc"))
        out.append(section(
            "Training on perceived inputs: rendered set against oracle set, same sessions", tables.markdown(t, **fmt),
            f"The rendered robot's sessions ({n_sess}) played through the checkpoints trained on what the rendered "
            "robot perceives in the training rooms (`rendered` set) and through those trained on ground truth "
            "with Gaussian noise (`oracle` set, evaluated with `--allow-perception-mismatch`). Same training "
            "rooms, same loss; the inputs differ, and the rendered set's network has relation pooling "
            "(docs/model.md), which the oracle set predates."))

    leg = _leg_accuracy(legs, "all_models", main_objects)
    if leg is not None and len(main):
        mine, other, _ = leg
        t = side_by_side(mine, other, "per category", "all model")
        out.append(section(
            "Models trained on all categories (the paper's fourth column)", tables.markdown(t, **fmt),
            "Each learned method with its per-category checkpoint (the main tables) and with one checkpoint "
            "trained on the union of the bedroom, living-room and dining-room training rooms (`{method}-all.pt`), "
            "on the same rendered sessions."))

    leg = _leg_accuracy(legs, "seed1", main_objects)
    if leg is not None and len(main):
        s0, s1, _ = leg
        cols = ("E_pos cm", "E_size cm", "E_ang deg")
        spread = seed_half_ranges(s0, s1, cols)
        order = "\n".join(f"- {c}: {ordering(main, spread, c)}" for c in cols)
        out.append(section(
            "Seed spread", tables.markdown(seed_table(s0, s1))
            + "\n\nOrdering of the methods on all the main sessions (mean over the objects of every category, best "
              "first; `≈` where two neighbours differ by less than the largest seed half-range of that error, "
            + ", ".join(f"{c} {spread[c]:.2f}" for c in cols) + "):\n\n" + order,
            "Incremental3D and Baseline 2 trained twice on the same perceived training rooms with seeds 0 (the "
            "packaged set) and 1 (`rendered/seed1/`), evaluated on the same sessions: mean ± half the difference. "
            "A difference between two methods smaller than this spread is not a ranking."))
    return out
