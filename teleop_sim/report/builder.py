"""Write ``reports/NAME/README.md`` and its PNGs from a results directory.

Every number comes from the results files written by ``teleop-sim evaluate`` (unit directories,
``summary.json``) and, when present, ``run.json`` written by ``teleop-sim run`` (stage timings and
the job's config). Nothing is typed in except the paper's published figures
(:mod:`teleop_sim.report.paper`), which are printed in their own, labelled rows.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import uuid
from pathlib import Path

import pandas as pd

from teleop_sim.evaluate.provenance import git_commit, machine_info
from teleop_sim.evaluate.sweep import load_units, read_results
from teleop_sim.report.comparisons import comparison_sections
from teleop_sim.report import figures, tables
from teleop_sim.report.perception import perception_section
from teleop_sim.report.paper import PAPER_HARDWARE, PAPER_NOTES


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + f".tmp-{uuid.uuid4().hex[:8]}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _section(title: str, body: str, note: str = "") -> str:
    out = f"## {title}\n\n"
    if note:
        out += note.strip() + "\n\n"
    return out + (body.strip() or "_No results of this kind in the results directory._") + "\n\n"


def build_report(results_dir: str | os.PathLike, name: str, reports_root: str | os.PathLike = "reports",
                 n_scenes: int = 3, noise_method: str = "incremental3d", link: str | None = None) -> Path:
    """Build the report; returns the path of its README.md.

    Args:
        results_dir: a ``teleop-sim evaluate`` output directory.
        name: report name; written to ``reports_root/name/``.
        reports_root: parent directory of reports.
        n_scenes: number of rooms drawn from above (ground truth beside each method).
        noise_method: the method whose noise sweep fills Table 5 (falls back to any swept method).
        link: restrict Tables 1-5 and the pictures to sessions over this link (the link table
            always covers every link); default: ``default_link`` of ``run.json``, else all links.
    """
    if not name or "/" in name or name.startswith("."):
        raise ValueError(f"report name must be a plain directory name, got {name!r}")
    if not isinstance(n_scenes, int) or n_scenes < 0:
        raise ValueError(f"--scenes must be >= 0, got {n_scenes!r}")
    results_dir = Path(results_dir)
    t = read_results(results_dir)
    units = load_units(results_dir)
    sessions, objects, updates = t["sessions"], t["objects"], t["updates"]
    summary = json.loads((results_dir / "summary.json").read_text()) if (results_dir / "summary.json").is_file() else {}
    run = json.loads((results_dir / "run.json").read_text()) if (results_dir / "run.json").is_file() else {}
    out = Path(reports_root) / name
    out.mkdir(parents=True, exist_ok=True)
    machine = summary.get("machine") or machine_info()
    all_sessions = sessions
    link = link or run.get("default_link")
    if link is not None and link in set(sessions["link"]):
        sessions, objects = sessions[sessions["link"] == link], objects[objects["link"] == link]
        updates = updates[updates["link"] == link]
    else:
        link = None
    clean = sessions[sessions["noise"] == "none"]

    parts = [f"# Report `{name}`\n"]
    parts.append(
        f"Generated {_dt.datetime.now(_dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} from `{results_dir}` "
        f"({len(units)} evaluation units: {clean['session'].nunique()} sessions x "
        f"{clean['method'].nunique()} methods noise-free, {int((sessions['noise'] != 'none').sum())} noisy units). "
        "Every table below is computed from those results files"
        + (f"; Tables 1-5 and the pictures use the sessions over the default link `{link}`, the link "
           "table every link.\n" if link else ".\n"))
    if run:
        parts.append(job_line(run))
    parts.append(f"Machine (evaluation): **{machine.get('cpu')}**, {machine.get('cores')} logical cores, "
                 f"torch {machine.get('torch')} (playback timed on {summary_threads(units)} thread(s)), "
                 f"Python {machine.get('python')}, {machine.get('os')}.\n")
    parts.append(_conventions(units))
    absent = accuracy_absent_note(all_sessions)
    if absent:
        parts.append(_section("Accuracy absent: sessions without ground truth", absent))

    t1 = tables.runtime_table(sessions)
    t1_body = tables.markdown(t1, 4, col_digits={"Hz": 1})
    if len(updates) and "n_scene" in updates:
        figures.compute_vs_scene_figure(updates, out / "compute_vs_scene.png")
        t1_body += "\n\n![compute time against scene size](compute_vs_scene.png)"
    parts.append(_section("Table 1: runtime per update", t1_body,
                          "Compute time from an update handed to the generator to its placed meshes out "
                          "(network, retrieval and mesh placement), mean over updates; Hz = 1 / mean. "
                          "`output rate` is the rate at which placed scenes came out when updates were handed "
                          "over at their arrival times (bounded by the robot's send rate)."))
    parts.append(_section("Table 2: layout errors", tables.markdown(tables.layout_table(objects), 2),
                          "Final scene after the last update, per generated object, paired with the ground truth "
                          "(by object id for oracle sessions; through the perception diagnostics for rendered ones, "
                          "false nodes excluded): E_pos, E_size (L2, cm), E_ang (absolute wrapped, degrees)."))
    parts.append(_section("Table 3: shape (Chamfer distance and F-score)",
                          tables.markdown(tables.shape_table(objects), 3),
                          "Per object, between the generated mesh (retrieved asset on the predicted box) and the "
                          "ground-truth mesh (GT asset on the GT box), on sampled surface points in metres. A "
                          "missing object (lost on the link, or never emitted by the robot's perception) counts as "
                          "one point at its GT centre and F-score 0."))
    parts.append(_section("Table 4: curriculum ablation", tables.markdown(tables.curriculum_table(objects), 3)))
    parts.extend(comparison_sections(objects, run, _section))
    graph_use = graph_use_section(results_dir)
    if graph_use:
        parts.append(graph_use)

    swept = sessions[sessions["noise"] != "none"]["method"].unique().tolist()
    nm = noise_method if noise_method in swept else (swept[0] if swept else noise_method)
    long = tables.noise_table(objects, nm)
    body = ""
    if not long.empty:
        figures.noise_figure(long, out / "noise_robustness.png", nm)
        n_sess = sessions[(sessions["method"] == nm) & (sessions["noise"] != "none")]["session"].nunique()
        body = (f"Method: {tables.label(nm)}, {n_sess} sessions. Chamfer distance (m):\n\n"
                + tables.markdown(tables.noise_wide(long, "CD m"), 3) + "\n\nF-score:\n\n"
                + tables.markdown(tables.noise_wide(long, "F-score"), 3)
                + "\n\nItems corrupted (nodes or edges, summed over the sessions; floor(p N) per session, so "
                  "a room with N items sees none below p = 1/N):\n\n"
                + tables.markdown(tables.noise_counts(sessions, nm))
                + "\n\n![noise robustness](noise_robustness.png)\n\n"
                  "CD_0/CD_i and F_i/F_0 as in the paper's Figure 5 (1 = unaffected).")
    parts.append(_section("Table 5: noise robustness", body,
                          "Noise injected on load (Appendix A.2): exactly floor(p N) nodes or edges of each session."))

    nodes = t.get("nodes")
    if nodes is not None and "session" in nodes and len(nodes):
        nodes = nodes[nodes["session"].isin(set(sessions["session"]))]
    parts.append(_section("Perception (the robot side)",
                          perception_section(results_dir, sessions, nodes if nodes is not None else pd.DataFrame(),
                                             out, tables.markdown)))

    lt = tables.link_table(all_sessions, units)
    parts.append(_section("Link comparison", tables.markdown(lt, 1, col_digits={"F-score": 3}),
                          "Scene-graph updates against raw RGB-D and point-cloud streaming over the very same links "
                          "(the comparison streams are recorded in each log on a copy of the link; their frame sizes "
                          "are measured, each rendered frame encoded with real codecs, for rendered sessions and "
                          "nominal for oracle ones, as each row says). "
                          "For the scene-graph stream the latency is end to end (robot send to placed meshes); "
                          "for the comparison streams it is delivery only (send to arrival), before any decoding."))
    st = tables.stress_table(all_sessions)
    if not st.empty:
        parts.append(_section("Stress test: fixed send rate", tables.markdown(st, 2),
                              "The robot sends one update every 1/rate s regardless of walking (stress mode), "
                              "updates are handed over at arrival (realtime pacing): a method slower than the "
                              "send rate falls behind, and its queueing delay and latency grow. The output rate is measured "
                              "between the first and the last placed scene of a session; it exceeds the send rate "
                              "when the link delivers updates in bursts."))
    if len(updates):
        figures.latency_figure(updates, out / "latency_cdf.png")
        parts.append("![latency](latency_cdf.png)\n\n")

    pics = []
    methods = tables._order(clean["method"])
    by_room: dict[str, list[str]] = {}
    for sid, room in sorted(set(zip(clean["session"], clean["room_type"]))):
        by_room.setdefault(room, []).append(sid)
    picks = [sids[k] for k in range(max(map(len, by_room.values()), default=0))
             for sids in by_room.values() if k < len(sids)][:n_scenes]  # round robin over room types
    with_truth = set(objects["session"]) if "session" in objects else set()
    for sid in (p for p in picks if p in with_truth):  # a session without ground truth has nothing to draw
        fn = f"topdown_{sid}.png".replace("/", "_")
        figures.topdown_figure(objects, sid, methods, out / fn)
        pics.append(f"![{sid}]({fn})")
    parts.append(_section("Scenes from above (paper Figure 4)", "\n\n".join(pics),
                          "Ground truth beside each method's final scene; grey outlines are the ground truth, "
                          "dashed red outlines are missing objects, arrows point to each object's front."))

    parts.append(_section("The paper's figures beside ours", tables.markdown(tables.paper_table(sessions, objects), 3, col_digits={"s/update": 4}),
                          f"**Other data and other hardware**: the paper's rows were measured on {PAPER_HARDWARE}; "
                          f"ours on {machine.get('cpu')} (CPU) with synthetic procedural rooms. They are not a "
                          f"like-for-like comparison. {PAPER_NOTES}"))
    parts.append(_section("Provenance", _provenance(units, summary, run, machine)))
    if run.get("skipped_methods"):
        parts.append(_section("Methods not evaluated", "\n".join(
            f"- {m}: {why}" for m, why in run["skipped_methods"].items())))
    if summary.get("warnings") or summary.get("failed"):
        notes = [f"- warning: {w}" for w in summary.get("warnings", [])]
        notes += [f"- failed unit {k}: {v}" for k, v in summary.get("failed", {}).items()]
        parts.append(_section("Damaged logs and failures", "\n".join(notes)))
    readme = out / "README.md"
    _write(readme, "\n".join(parts))
    return readme


def graph_use_section(results_dir) -> str:
    """The "Graph use" section from ``graph_use.parquet`` (``teleop-sim graph-use``), or "" when
    the results directory has none (docs/evaluation.md, "Graph use")."""
    from teleop_sim.evaluate.graph_use import markdown_tables, read_graph_use

    rows, job = read_graph_use(results_dir)
    if rows is None or rows.empty:
        return ""
    n = rows["session"].nunique()
    modes = ", ".join(f"{k} {v}" for k, v in sorted(rows.groupby("perception")["session"].nunique().items()))
    where = (f"{n} sessions ({modes}), checkpoints `{Path(str(job.get('checkpoint_dir', '?'))).name}`"
             + (f", {job['elapsed_s']:.0f} s" if "elapsed_s" in job else ""))
    note = (f"Measured by `teleop-sim graph-use` on {where}: each session replayed noise-free through the same "
            "checkpoint with every relation removed from every update (`no edges`), or without the global "
            "context (`no context`: no CLS node and E_g = 0, as Baseline 2 runs a network; Baseline 1: its mean "
            "context set to 0; Baseline 2 has none), or with neither edges nor the relation pooling over the same-class "
            "nodes of an update (`no graph`: a node sees the others only through the context; docs/model.md). "
            "Final scene, objects paired with the truth as in Table 2 "
            "(missed objects left out). Deltas are ablated minus full (positive = worse for errors); |Δcentre| and "
            "|Δsize| are the mean change of the predicted boxes per object, which shows whether the output depends "
            "on the graph even where the mean error does not move. An identical sibling is another object of the "
            "same room with the same class and asset in the ground truth; the last row averages the robot's own "
            "size estimates over each set of identical siblings using the **ground-truth grouping**, which no "
            "method is given: an upper bound of what such relations could give.")
    return _section("Graph use: edges and context removed at test time", markdown_tables(rows), note)


def accuracy_absent_note(sessions) -> str:
    """The report's note on sessions whose logs carry no ground truth (empty when there are none)."""
    if "accuracy" not in sessions:
        return ""
    none = sessions[sessions["accuracy"] == "absent"]
    if none.empty:
        return ""
    names = sorted(set(none["session"]))
    why = str(none["accuracy_note"].iloc[0])
    return (f"{len(names)} of {sessions['session'].nunique()} sessions have no accuracy columns ("
            + ", ".join(f"`{n}`" for n in names[:10]) + (", ..." if len(names) > 10 else "")
            + f"): {why}. Their rows count in the runtime, latency and link tables; the layout, shape and "
              "noise tables and the pictures are computed from the other sessions only.")


JOB_LINE_PREFIX = "**The job (`teleop-sim run"


def job_line(run: dict) -> str:
    """The report's line on the job's wall time, from ``run.json``."""
    stages = run.get("stages_s", {})
    order = ["world", "record", "evaluate", "evaluate_links", "noise_sweep", "graph_use", "report"]
    names = [k for k in order if k in stages] + [k for k in stages if k not in order]
    scope = "" if "report" in stages else " up to this report"
    return (f"{JOB_LINE_PREFIX}{' --quick' if run.get('quick') else ''}`) took "
            f"{run.get('elapsed_s', float('nan')):.0f} s**{scope}, wall time on this machine ("
            + ", ".join(f"{k} {stages[k]:.0f} s" for k in names) + ").\n")


def update_job_line(readme: str | os.PathLike, run: dict) -> None:
    """Rewrite the job line of a written report with the final ``run.json`` (total time known)."""
    readme = Path(readme)
    lines = readme.read_text().split("\n")
    lines = [job_line(run).rstrip("\n") if ln.startswith(JOB_LINE_PREFIX) else ln for ln in lines]
    _write(readme, "\n".join(lines))


def summary_threads(units: list[dict]) -> str:
    vals = sorted({str(u.get("eval", {}).get("torch_threads", "?")) for u in units})
    return "/".join(vals)


def _conventions(units: list[dict]) -> str:
    ev = units[0].get("eval", {}) if units else {}
    return (f"Conventions: CD = Eq. 10 with the two directed means "
            f"{'summed' if ev.get('chamfer_directions', 'sum') == 'sum' else 'averaged'}, "
            f"{ev.get('n_points')} surface points per object, F-score threshold {ev.get('fscore_threshold')} m, "
            f"pacing {', '.join(sorted({u.get('eval', {}).get('pacing', '?') for u in units}))}.\n")


def _provenance(units: list[dict], summary: dict, run: dict, machine: dict) -> str:
    links = sorted({str(u["summary"].get("link")) for u in units})
    seeds = sorted({str(u.get("session_config", {}).get("seed")) for u in units})
    rooms = sorted({str(u["summary"].get("room_type")) for u in units})
    versions = {}
    for u in units:
        v = u.get("session_config", {}).get("versions")
        if isinstance(v, dict):
            versions.update(v)
    lines = [f"- results git commit: `{summary.get('git_commit', 'unknown')}`; report built at `{git_commit()}`",
             f"- machine: {json.dumps(machine, sort_keys=True)}",
             f"- sessions: {len({u['summary']['session'] for u in units})} ({', '.join(rooms)}); links: {', '.join(links)}",
             f"- session seeds ({len(seeds)}): {', '.join(seeds[:8])}{', ...' if len(seeds) > 8 else ''} "
             "(each unit's `session.json` keeps its session's full config)",
             f"- recorder versions: {json.dumps(versions, sort_keys=True) if versions else 'not recorded'}",
             f"- evaluation config: `{json.dumps(units[0].get('eval', {}), sort_keys=True) if units else '{}'}`"]
    if run:
        lines.append(f"- job config: `{json.dumps(run.get('config', {}), sort_keys=True)}`")
    return "\n".join(lines)
