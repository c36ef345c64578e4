"""Play one session through one generator and measure time, latency, rate and accuracy.

Per update (one row of ``updates.parquet``):

- ``compute_ns``: from the update handed to the generator to its placed meshes out: the
  generator's ``apply`` (encoding, decoding, retrieval) plus placing every returned asset mesh in
  the world (vertices transformed by the object's transform), timed with ``clock`` (default
  :func:`time.perf_counter_ns`). This is what the paper's Table 1 times.
- ``start_ns`` / ``finish_ns``: on a *virtual* operator clock (log time base, nanoseconds), so
  nothing sleeps and tests get exact numbers:

  * ``realtime``: an update is handed over when it arrives, or when the generator has finished the
    previous one, whichever is later: ``start = max(arrival, previous finish)``,
    ``finish = start + compute``. A slow method queues, and its latency shows it.
  * ``afap`` (as fast as possible): updates are handed over back to back regardless of arrival
    (``start = previous finish``, the first at its arrival); ``latency_ns`` is then the link delay
    plus the compute time (no queueing), and the rate is the generator's throughput.
- ``latency_ns``: end-to-end, robot send to placed meshes (``finish - send`` in realtime).
- ``queue_ns``: ``start - arrival`` (realtime), 0 in afap. ``link_ns``: ``arrival - send``.
- ``rate_hz``: 1e9 / (finish_i - finish_{i-1}); NaN for the first update.
- layout errors (mean E_pos cm, E_size cm, E_ang deg) and shape accuracy (mean ``cd``, ``fscore``)
  of the objects this update placed, paired with the ground truth (by object id for an oracle
  log; through the perception diagnostics for a rendered one, :mod:`teleop_sim.evaluate.pairing`:
  a false node or a duplicate is placed but scored against nothing); ``scene_cd`` /
  ``scene_fscore``: means over every object placed so far (``n_scene``), i.e. the operator's
  current reconstruction of what has been sent (objects not yet seen are not counted here).

Per object of the ground truth, after the last update (``objects.parquet``): the final placed box,
E_pos / E_size / E_ang, and the Chamfer distance and F-score@t between the generated mesh (the
retrieved asset placed on the predicted box; a box when no asset was retrieved) and the GT mesh (the
GT asset placed on the GT box), each sampled with ``n_points`` area-weighted points in metres,
with the *same* seed for both (common random numbers: identical placed meshes give identical
points, so an exact reconstruction scores CD 0 and F-score 1 at any ``n_points``). An
object that was never generated (lost on the link, removed by noise) is *missing*: it counts as one
point at its GT centre for CD and F-score 0 (:func:`inc3d.metrics.missing_object_metrics`); it has
no layout error (NaN, excluded from layout means, counted in ``n_missing``).

Pairing: a rendered robot numbers its own nodes; each node is paired with the true object it
came from through the diagnostics channel (never through the update the operator sees), by the
rule of :mod:`teleop_sim.evaluate.pairing`. An object perception never emitted (a *miss*) is
missing like one lost on the link; ``objects.parquet`` says which (``perceived`` False) and
carries the node id it was paired with (``node_id``). False nodes (false positives and
duplicates) are counted in the session row (``n_false_nodes``, ``n_false_positive``,
``n_duplicate``, ``n_missed_perception``) and listed in ``nodes`` with the robot's own errors
(:mod:`teleop_sim.evaluate.perception`).

The session row (``summary``) aggregates both.
"""

from __future__ import annotations

import math
import time
import zlib
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import pandas as pd
import trimesh

from inc3d.assets import AssetDatabase
from inc3d.metrics import (CHAMFER_DIRECTIONS, DEFAULT_FSCORE_THRESHOLD, DEFAULT_NUM_POINTS, layout_errors,
                           object_shape_metrics, sample_surface)
from inc3d.noise import NoiseConfig, apply_noise
from teleop_sim.evaluate.perception import node_table, perception_summary
from teleop_sim.evaluate.session import EvaluationError, SessionData

PACINGS = ("realtime", "afap")
_UNIT_CUBE = trimesh.creation.box(extents=(1.0, 1.0, 1.0))


@dataclass
class EvalConfig:
    """How a session is played back and scored.

    Attributes:
        pacing: ``realtime`` (handed over at arrival; queueing shows in latency) or ``afap``.
        n_points: surface points sampled per object mesh for CD and F-score.
        fscore_threshold: F-score distance threshold in metres.
        chamfer_directions: ``sum`` (Eq. 10, default) or ``mean`` of the two directed means.
        seed: seed of the surface sampling and of the noise draws.
        torch_threads: torch intra-op threads during playback (1 = the paper's one-thread timing).
        keep_trace: keep the scene after each update (needed for the Foxglove export).
        warmup: before timing, apply the session's first update once untimed, then ``reset``
            (first-call costs of a fresh process stay out of the per-update times).
    """

    pacing: str = "realtime"  # realtime: handed over at arrival; afap: back to back
    n_points: int = DEFAULT_NUM_POINTS  # surface points per object mesh
    fscore_threshold: float = DEFAULT_FSCORE_THRESHOLD  # metres
    chamfer_directions: str = "sum"  # Eq. 10: sum of the two directed means
    seed: int = 0  # sampling and noise seed
    torch_threads: int = 1  # torch threads while timing
    keep_trace: bool = False  # keep per-update scenes (Foxglove export)
    warmup: bool = True  # one untimed apply of the first update, then reset

    def __post_init__(self):
        if self.pacing not in PACINGS:
            raise ValueError(f"unknown pacing {self.pacing!r}; expected one of: {', '.join(PACINGS)}")
        if int(self.n_points) < 1:
            raise ValueError(f"n_points must be >= 1, got {self.n_points}")
        if not self.fscore_threshold > 0:
            raise ValueError(f"fscore_threshold must be > 0 metres, got {self.fscore_threshold}")
        if self.chamfer_directions not in CHAMFER_DIRECTIONS:
            raise ValueError(f"chamfer_directions must be one of {CHAMFER_DIRECTIONS}, got {self.chamfer_directions!r}")
        if int(self.torch_threads) < 1:
            raise ValueError(f"torch_threads must be >= 1, got {self.torch_threads}")
        self.n_points, self.torch_threads, self.seed = int(self.n_points), int(self.torch_threads), int(self.seed)


@dataclass
class UnitResult:
    """Results of one (session, method, noise) unit.

    Attributes:
        updates: one row per played update (see module docstring).
        objects: one row per ground-truth object.
        summary: the session row (flat dict of numbers and names).
        trace: per update ``(finish_ns, {id: (cls, (7,) box array, asset_id)})`` when kept.
        nodes: one row per node the robot emitted (rendered sessions; empty for oracle ones),
            :func:`teleop_sim.evaluate.perception.node_table`.
    """

    updates: pd.DataFrame
    objects: pd.DataFrame
    summary: dict
    trace: list = field(default_factory=list)
    nodes: pd.DataFrame = field(default_factory=pd.DataFrame)


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence([abs(int(p)) for p in parts]).generate_state(1)[0])


def _place(placed, assets: AssetDatabase) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Placed meshes: object id -> (world vertices (V, 3), faces (F, 3)); a box when no asset."""
    out = {}
    for p in placed:
        mesh = assets.mesh(p.asset_id) if p.asset_id is not None and p.asset_id in assets else _UNIT_CUBE
        t = np.asarray(p.transform, dtype=np.float64)
        out[p.id] = (np.asarray(mesh.vertices) @ t[:3, :3].T + t[:3, 3], mesh.faces)
    return out


def _gt_points(obj, assets: AssetDatabase, n: int, seed: int) -> np.ndarray:
    mesh = assets.mesh(obj.asset_id) if obj.asset_id is not None and obj.asset_id in assets else _UNIT_CUBE
    t = obj.box.transform()
    return sample_surface(np.asarray(mesh.vertices) @ t[:3, :3].T + t[:3, 3], mesh.faces, n, _seed(seed, obj.id, 0))


def _shape(mesh: tuple[np.ndarray, np.ndarray], obj, gt_points: dict, assets, config) -> tuple[float, float]:
    """(CD, F-score) of one placed mesh ``(vertices, faces)`` against GT object ``obj``.

    GT points are cached in ``gt_points``; both clouds use the same seed (see module docstring).
    """
    if obj.id not in gt_points:
        gt_points[obj.id] = _gt_points(obj, assets, config.n_points, config.seed)
    pred = sample_surface(mesh[0], mesh[1], config.n_points, _seed(config.seed, obj.id, 0))
    return object_shape_metrics(pred, gt_points[obj.id], obj.box.centre, config.fscore_threshold,
                                config.chamfer_directions)


def _pctl(x, q) -> float:
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    return float(np.percentile(x, q)) if x.size else math.nan


def _mean(x) -> float:
    x = np.asarray(x, dtype=np.float64)
    x = x[np.isfinite(x)]
    return float(x.mean()) if x.size else math.nan


def evaluate_session(session: SessionData, generator, method: str, assets: AssetDatabase,
                     noise: NoiseConfig | None = None, config: EvalConfig | None = None,
                     clock: Callable[[], int] = time.perf_counter_ns) -> UnitResult:
    """Play ``session`` through ``generator`` (an :class:`inc3d.methods.Generator`) and score it.

    Args:
        session: the received updates and the ground truth.
        generator: object with ``reset(scene_id)``, ``apply(update) -> list[PlacedObject]``, ``scene()``.
        method: the method's name (stored in the rows).
        assets: asset database with the meshes of both the ground truth and the retrieved assets.
        noise: scene-graph noise applied to the received updates before playback (seeded by
            ``noise.seed`` and the session id, so sessions get different but reproducible draws).
        config: playback settings.
        clock: integer-nanosecond clock used to time each update (tests pass a fake one).
    """
    config = config or EvalConfig()
    noise = noise or NoiseConfig()
    gt = session.ground_truth
    gt_by_id = gt.object_by_id()
    unknown = sorted({o.asset_id for o in gt.objects if o.asset_id is not None and o.asset_id not in assets})
    if unknown:
        raise EvaluationError(
            f"session {session.session_id}: {len(unknown)} ground-truth assets are not in the asset database "
            f"({len(assets)} assets), e.g. {unknown[0]!r}; evaluate with the database the session was "
            f"recorded with (--assets DIR)")
    arrivals = session.arrivals
    pairing = session.pairing()
    truth_of = pairing.truth_of
    received_ids = {truth_of(o.id) for a in arrivals for o in a.update.new_objects} - {None}
    noisy = apply_noise([a.update for a in arrivals],
                        NoiseConfig(noise.kind, noise.rate, _seed(noise.seed, config.seed, zlib.crc32(session.session_id.encode()))),
                        classes=assets.classes or None)

    threads = None
    try:
        import torch
        threads = torch.get_num_threads()
        torch.set_num_threads(config.torch_threads)
    except ImportError:  # pragma: no cover - torch is a dependency
        pass
    try:
        if config.warmup:
            first = next((u for u in noisy.updates if u.new_objects), None)
            if first is not None:  # untimed: first-call costs (allocations, lazy loads) stay out
                _place(list(generator.apply(first)), assets)
        generator.reset(gt.scene_id)
        rows, trace, meshes = [], [], {}
        shape: dict[int, tuple] = {}  # id -> (cd, fscore, transform, asset_id) of its last placement
        gt_points: dict[int, np.ndarray] = {}
        prev_finish = None
        for a, upd in zip(arrivals, noisy.updates):
            t0 = clock()
            placed = list(generator.apply(upd)) if (upd.new_objects or upd.new_relations) else []
            placed_meshes = _place(placed, assets)
            compute = int(clock() - t0)
            if config.pacing == "realtime":
                start = a.arrival_time_ns if prev_finish is None else max(a.arrival_time_ns, prev_finish)
            else:
                start = a.arrival_time_ns if prev_finish is None else prev_finish
            finish = start + compute
            link = a.arrival_time_ns - a.send_time_ns
            latency = finish - a.send_time_ns if config.pacing == "realtime" else link + compute
            meshes.update(placed_meshes)
            matched = [(p, gt_by_id[t]) for p in placed if (t := truth_of(p.id)) in gt_by_id]
            err = layout_errors([p.box for p, _ in matched], [g.box for _, g in matched])
            step_shape = []
            for p, g in matched:  # shape accuracy of each placement, kept for the final scene
                cd, f = _shape(placed_meshes[p.id], g, gt_points, assets, config)
                shape[g.id] = (cd, f, np.array(p.transform, dtype=np.float64), p.asset_id)
                step_shape.append((cd, f))
            rows.append({
                "step": int(upd.step), "sequence": int(a.sequence), "n_new": len(upd.new_objects),
                "n_relations": len(upd.new_relations), "n_placed": len(placed),
                "wire_bytes": int(a.wire_bytes),
                "send_ns": int(a.send_time_ns), "arrival_ns": int(a.arrival_time_ns), "start_ns": int(start),
                "finish_ns": int(finish), "compute_ns": compute, "link_ns": int(link),
                "queue_ns": int(start - a.arrival_time_ns) if config.pacing == "realtime" else 0,
                "latency_ns": int(latency),
                "rate_hz": math.nan if prev_finish is None or finish == prev_finish else 1e9 / (finish - prev_finish),
                "e_pos_cm": _mean(err.pos_cm), "e_size_cm": _mean(err.size_cm), "e_ang_deg": _mean(err.ang_deg),
                "cd": _mean([c for c, _ in step_shape]), "fscore": _mean([f for _, f in step_shape]),
                "n_scene": len(shape), "scene_cd": _mean([v[0] for v in shape.values()]),
                "scene_fscore": _mean([v[1] for v in shape.values()]),
            })
            prev_finish = finish
            if config.keep_trace:
                trace.append((int(finish), {i: (p.cls, p.box.as_array(), p.asset_id)
                                            for i, p in generator.scene().items()}))
        final = {t: p for node, p in generator.scene().items() if (t := truth_of(node)) in gt_by_id}
    finally:
        if threads is not None:
            import torch
            torch.set_num_threads(threads)

    missing_ids = {i for i in gt_by_id if i not in final}
    removed_truth = {truth_of(n) for n in noisy.removed_nodes} - {None}
    to_node = pairing.truth_to_node
    missed = set(pairing.missed)
    obj_rows = []
    for obj in gt.objects:
        if obj.id not in gt_points:
            gt_points[obj.id] = _gt_points(obj, assets, config.n_points, config.seed)
        gt_pts = gt_points[obj.id]
        p = final.get(obj.id)
        row = {"object_id": obj.id, "node_id": to_node.get(obj.id), "gt_cls": obj.cls, "coarse": obj.coarse,
               "gt_asset": obj.asset_id, "missing": p is None, "perceived": obj.id not in missed,
               "received": obj.id in received_ids, "removed_by_noise": obj.id in removed_truth,
               **{f"gt_{k}": v for k, v in zip(("cx", "cy", "cz", "sx", "sy", "sz", "yaw"), obj.box.as_array())}}
        if p is None:
            cd, f = object_shape_metrics(None, gt_pts, obj.box.centre, config.fscore_threshold, config.chamfer_directions)
            row.update(pred_cls=None, pred_asset=None, e_pos_cm=math.nan, e_size_cm=math.nan, e_ang_deg=math.nan,
                       **{f"pred_{k}": math.nan for k in ("cx", "cy", "cz", "sx", "sy", "sz", "yaw")})
        else:
            last = shape.get(obj.id)
            if last is not None and last[3] == p.asset_id and np.array_equal(last[2], np.asarray(p.transform)):
                cd, f = last[:2]  # the final placement is the last one scored
            else:
                cd, f = _shape(_place([p], assets)[p.id], obj, gt_points, assets, config)
            e = layout_errors([p.box], [obj.box])
            row.update(pred_cls=p.cls, pred_asset=p.asset_id, e_pos_cm=float(e.pos_cm[0]),
                       e_size_cm=float(e.size_cm[0]), e_ang_deg=float(e.ang_deg[0]),
                       **{f"pred_{k}": float(v) for k, v in zip(("cx", "cy", "cz", "sx", "sy", "sz", "yaw"),
                                                                p.box.as_array())})
        row.update(cd=cd, fscore=f, same_asset=(p is not None and p.asset_id == obj.asset_id))
        obj_rows.append(row)

    ident = {"session": session.session_id, "scene_id": gt.scene_id, "room_type": session.room_type,
             "link": session.link, "method": method, "noise_kind": noise.kind, "noise_rate": float(noise.rate),
             "noise": noise.label, "pacing": config.pacing}
    updates = _frame(ident, rows)
    if obj_rows:
        objects = _frame(ident, obj_rows, typed={"node_id": "Int64"})  # None for a missed object
    else:  # no ground truth: the columns, no rows
        objects = _empty_objects()
        for k, v in reversed(list(ident.items())):
            objects.insert(0, k, v)
    nodes = node_table(session, pairing)
    if len(nodes):
        for k in ("scene_id", "session"):
            nodes.insert(0, k, ident[k])
    else:  # an oracle session: the empty table with its identity columns, made once
        nodes = _empty_session_nodes(nodes, ident)
    summary = dict(ident)
    summary.update(_session_summary(updates, objects, session, noisy, len(missing_ids), config))
    summary.update(perception_summary(session, nodes, pairing))
    summary.update(accuracy="absent" if session.ground_truth_note else "measured",
                   accuracy_note=session.ground_truth_note, wire_bytes_source=session.wire_bytes_source)
    return UnitResult(updates, objects, summary, trace, nodes)


def _frame(ident: dict, rows: list[dict], typed: dict[str, str] | None = None) -> pd.DataFrame:
    """``rows`` as a DataFrame with the unit's identity columns first (one constructor call:
    inserting columns one by one costs more than the rest of the table); ``typed``: column ->
    pandas dtype made at construction (e.g. ``Int64`` for ids with None), not converted after."""
    n = len(rows)
    if n == 0:  # an empty session (nothing perceived): the identity columns typed as in any other unit
        return pd.DataFrame({k: [v] for k, v in ident.items()}).iloc[0:0].reset_index(drop=True)
    cols = {k: [v] * n for k, v in ident.items()}
    typed = typed or {}
    for k in rows[0]:
        v = [r[k] for r in rows]
        cols[k] = pd.array(v, dtype=typed[k]) if k in typed else v
    return pd.DataFrame(cols)


_EMPTY_SESSION_NODES: list[pd.DataFrame] = []


def _empty_session_nodes(nodes: pd.DataFrame, ident: dict) -> pd.DataFrame:
    """The empty ``nodes`` table with ``session`` and ``scene_id`` in front: no rows, so it does not
    depend on their values (made once per process from the first one; a copy each time)."""
    if not _EMPTY_SESSION_NODES or list(_EMPTY_SESSION_NODES[0].columns[2:]) != list(nodes.columns):
        for k in ("scene_id", "session"):
            nodes.insert(0, k, ident[k])
        _EMPTY_SESSION_NODES[:] = [nodes]
    return _EMPTY_SESSION_NODES[0].copy()


_BOX_KEYS = ("cx", "cy", "cz", "sx", "sy", "sz", "yaw")


def _empty_objects() -> pd.DataFrame:
    """``objects`` of a session without ground truth: the columns, no rows."""
    cols = {"object_id": "int64", "node_id": "Int64", "gt_cls": object, "coarse": object, "gt_asset": object,
            "missing": bool, "perceived": bool, "received": bool, "removed_by_noise": bool,
            **{f"gt_{k}": "float64" for k in _BOX_KEYS}, "pred_cls": object, "pred_asset": object,
            "e_pos_cm": "float64", "e_size_cm": "float64", "e_ang_deg": "float64",
            **{f"pred_{k}": "float64" for k in _BOX_KEYS}, "cd": "float64", "fscore": "float64", "same_asset": bool}
    return pd.DataFrame({c: pd.Series(dtype=t) for c, t in cols.items()})


def _session_summary(updates: pd.DataFrame, objects: pd.DataFrame, session: SessionData, noisy, n_missing,
                     config: EvalConfig) -> dict:
    n = len(updates)
    u = {c: updates[c].to_numpy() for c in ("latency_ns", "queue_ns", "link_ns")} if n else {}  # numpy, not Series
    o = {c: objects[c].to_numpy() for c in ("e_pos_cm", "e_size_cm", "e_ang_deg", "cd", "fscore")} \
        if len(objects) else {c: np.zeros(0) for c in ("e_pos_cm", "e_size_cm", "e_ang_deg", "cd", "fscore")}
    compute = updates["compute_ns"].to_numpy(dtype=np.float64) / 1e9 if n else np.zeros(0)
    fin = updates["finish_ns"].to_numpy(dtype=np.int64) if n else np.zeros(0, dtype=np.int64)
    if config.pacing == "realtime":
        rate = (n - 1) * 1e9 / (fin[-1] - fin[0]) if n > 1 and fin[-1] > fin[0] else math.nan
    else:
        rate = 1.0 / compute.mean() if n and compute.mean() > 0 else math.nan
    send = updates["send_ns"].to_numpy(dtype=np.int64) if n else np.zeros(0, dtype=np.int64)
    arr = updates["arrival_ns"].to_numpy(dtype=np.int64) if n else np.zeros(0, dtype=np.int64)
    robot = session.config.get("robot") if isinstance(session.config.get("robot"), dict) else {}
    t0 = min(int(robot.get("start_time_ns", send.min() if n else 0)), int(send.min())) if n else 0
    span = (arr.max() - t0) / 1e9 if n else math.nan  # robot start to last arrival
    w = updates["wire_bytes"].to_numpy(dtype=np.int64) if n else np.zeros(0, dtype=np.int64)
    known = w >= 0  # -1: the update's link statistics are absent from the log (missing, not zero)
    wire = int(w[known].sum())
    return {
        "n_updates": n, **session.link_summary(n),
        "n_objects_gt": int(len(objects)), "n_missing": int(n_missing),
        "n_lost_link": int((objects["perceived"] & ~objects["received"]).sum()) if len(objects) else 0,
        "n_removed_noise": int(objects["removed_by_noise"].sum()) if len(objects) else 0,
        "noise_items": int(noisy.n_items), "noise_corrupted": int(noisy.n_corrupted),
        **session.problem_summary(),
        "compute_s_mean": _mean(compute), "compute_s_median": _pctl(compute, 50), "compute_s_p95": _pctl(compute, 95),
        "compute_hz": 1.0 / _mean(compute) if n and _mean(compute) > 0 else math.nan,
        "update_rate_hz": rate,
        "latency_ms_p50": _pctl(u["latency_ns"].astype(np.float64) / 1e6, 50) if n else math.nan,
        "latency_ms_p95": _pctl(u["latency_ns"].astype(np.float64) / 1e6, 95) if n else math.nan,
        "latency_ms_mean": _mean(u["latency_ns"].astype(np.float64) / 1e6) if n else math.nan,
        "queue_ms_mean": _mean(u["queue_ns"].astype(np.float64) / 1e6) if n else math.nan,
        "link_ms_p50": _pctl(u["link_ns"].astype(np.float64) / 1e6, 50) if n else math.nan,
        "link_ms_p95": _pctl(u["link_ns"].astype(np.float64) / 1e6, 95) if n else math.nan,
        "bytes_per_update": wire / int(known.sum()) if known.any() else math.nan, "wire_bytes_total": wire,
        "duration_s": span,
        "bandwidth_kbps": wire * 8 / 1e3 / span if n and span > 0 and known.all() else math.nan,
        "e_pos_cm": _mean(o["e_pos_cm"]), "e_size_cm": _mean(o["e_size_cm"]),
        "e_ang_deg": _mean(o["e_ang_deg"]),
        "cd": _mean(o["cd"]), "fscore": _mean(o["fscore"]),
        "retrieval_acc": _mean(objects["same_asset"].astype(float)) if len(objects) else math.nan,
        "n_points": config.n_points, "fscore_threshold": config.fscore_threshold,
        "chamfer_directions": config.chamfer_directions, "seed": config.seed,
    }
