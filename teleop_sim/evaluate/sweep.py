"""A sweep: every (session, method, noise) unit, in parallel, written as it goes, resumable.

On disk (``OUT`` is the results directory)::

    OUT/units/<session>__<method>__<noise>__<pacing>/
        updates.parquet   one row per played update
        objects.parquet   one row per ground-truth object (final scene)
        nodes.parquet     one row per node the robot emitted (rendered sessions; perception errors)
        session.json      the session row, plus the unit's spec
    OUT/sample_frames/<session>/{colour,depth}.png   a rendered session's sample camera frame
    OUT/updates.parquet, OUT/objects.parquet, OUT/nodes.parquet, OUT/sessions.parquet   all units concatenated
    OUT/summary.json      aggregates per (method, noise, pacing, room type), provenance, failures
    OUT/foxglove/<session>__<method>.mcap   optional Foxglove export (noise-free units)

A unit is written into a temporary directory and renamed into place when complete, so an
interrupted sweep leaves only finished units under their final names; running the same sweep again
skips them (``session.json`` present, same results version) and computes the rest; a unit of
another results version is recomputed. The concatenated files and the
summary are rebuilt from the unit directories at the end (:func:`collect_results`).

Execution: ``workers=0`` runs units in this process; ``workers>=1`` (default: the CPU count) on
local worker processes (:func:`teleop_sim.evaluate.workers.local_pool`: interrupting the sweep
with SIGINT or SIGTERM ends them, and they end with this process); ``scheduler="tcp://host:8786"``
(or a ``dask.distributed.Client`` passed as ``client``) on a Dask distributed cluster.

Paths: every path a unit opens (log, results directory, asset database, checkpoints) is made
absolute here, on the client, so a worker whose working directory differs opens the same files;
the worker checks at the start of each unit that it can see them
(:func:`~teleop_sim.evaluate.workers.unit_path_problems`) and otherwise fails the unit with a
message naming itself and the path. An unreachable scheduler raises
:class:`~teleop_sim.evaluate.workers.SchedulerUnreachable` after ``scheduler_timeout_s``.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import math
import os
import re
import shutil
import uuid
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from inc3d.assets import AssetDatabase
from inc3d.noise import NoiseConfig
from teleop_sim.evaluate.perception import NODE_COLUMNS
from teleop_sim.evaluate.playback import EvalConfig, UnitResult, evaluate_session
from teleop_sim.evaluate.provenance import git_commit, machine_info
from teleop_sim.evaluate.session import EvaluationError, RecoveredLogWarning, SessionData, load_session
from teleop_sim.evaluate.workers import (DEFAULT_SCHEDULER_TIMEOUT_S, connect_dask, local_pool,
                                         unit_path_problems)
from teleop_sim.resources import checkpoint_dir as packaged_checkpoint_dir

RESULTS_FORMAT = "teleop-inc3d-results"
RESULTS_VERSION = 3  # 2: session rows carry wire_bytes_total and duration_s; 3: perception pairing, nodes.parquet


def default_method_factory(name: str, *, assets: AssetDatabase, checkpoint_dir: str, category: str):
    """Build a generator through :func:`inc3d.methods.make_method`.

    A trained method uses ``{name}-{category}.pt``; when that checkpoint is absent and
    ``{name}-all.pt`` exists, the all-categories model is used instead. A name that is not
    built in is a plug-in (``module:factory`` or an ``inc3d.methods`` entry point), built by
    :func:`inc3d.methods.plugins.build_plugin`.
    """
    from inc3d.methods import METHODS, checkpoint_path, make_method

    if name not in METHODS:
        from inc3d.methods.plugins import build_plugin
        return build_plugin(name, assets=assets, checkpoint_dir=checkpoint_dir, category=category)
    if METHODS[name].trainable and category != "all" \
            and not checkpoint_path(checkpoint_dir, name, category).is_file() \
            and checkpoint_path(checkpoint_dir, name, "all").is_file():
        category = "all"  # one model for all categories when no per-category checkpoint exists
    return make_method(name, checkpoint_dir=checkpoint_dir, category=category, assets=assets)


@dataclass
class UnitSpec:
    """One unit of work; picklable (sent to worker processes or Dask workers)."""

    source: str | SessionData  # log path, or a ready session (tests)
    method: str
    noise: NoiseConfig
    eval: EvalConfig
    out_dir: str
    assets_dir: str | None = None
    checkpoint_dir: str = field(default_factory=lambda: str(packaged_checkpoint_dir()))
    method_factory: Callable | None = None
    foxglove: bool = False
    foxglove_meshes: bool = False
    write_predictions: bool = False

    @property
    def session_id(self) -> str:
        return self.source.session_id if isinstance(self.source, SessionData) else Path(self.source).stem

    @property
    def key(self) -> str:
        raw = f"{self.session_id}__{self.method}__{self.noise.label}__{self.eval.pacing}"
        return re.sub(r"[^A-Za-z0-9_.\-]", "_", raw)

    def unit_dir(self) -> Path:
        return Path(self.out_dir) / "units" / self.key


@dataclass
class SweepConfig:
    """A whole sweep.

    Attributes:
        sources: log paths (or ready :class:`SessionData`).
        methods: method names (``inc3d.methods.METHODS``).
        out_dir: results directory.
        noises: noise settings; each unit gets one.
        eval: playback settings.
        assets_dir: asset database directory; default: the log's ``assets_dir`` config entry, else
            the procedural library rebuilt from the log's ``asset_seed`` (default 0).
        checkpoint_dir: where ``{method}-{category}.pt`` live (default: the packaged set,
            :func:`teleop_sim.resources.checkpoint_dir`).
        workers: 0 = in this process; None = one process per CPU; n = n processes.
        scheduler: Dask scheduler address; overrides ``workers``.
        scheduler_timeout_s: seconds to wait for the scheduler's answer before giving up.
        foxglove: also write a Foxglove MCAP per noise-free (session, method).
        foxglove_meshes: triangle-list models instead of cubes in the Foxglove export.
        method_factory: callable(name, assets=, checkpoint_dir=, category=) -> generator.
        write_predictions: also write each unit's placements as a predictions file
            (``units/<key>/predictions.parquet`` and ``OUT/predictions.parquet``; docs/predictions.md).
    """

    sources: Sequence[str | os.PathLike | SessionData]
    methods: Sequence[str]
    out_dir: str | os.PathLike
    noises: Sequence[NoiseConfig] = (NoiseConfig(),)
    eval: EvalConfig = field(default_factory=EvalConfig)
    assets_dir: str | os.PathLike | None = None
    checkpoint_dir: str | os.PathLike = field(default_factory=lambda: str(packaged_checkpoint_dir()))
    workers: int | None = None
    scheduler: str | None = None
    scheduler_timeout_s: float = DEFAULT_SCHEDULER_TIMEOUT_S
    foxglove: bool = False
    foxglove_meshes: bool = False
    method_factory: Callable | None = None
    write_predictions: bool = False

    def __post_init__(self):
        if not self.sources:
            raise ValueError("a sweep needs at least one log, got none")
        if not self.methods:
            raise ValueError("a sweep needs at least one method, got none")
        if self.workers is not None and int(self.workers) < 0:
            raise ValueError(f"workers must be >= 0, got {self.workers}")
        if isinstance(self.scheduler_timeout_s, bool) or not isinstance(self.scheduler_timeout_s, (int, float)) \
                or not 0 < self.scheduler_timeout_s <= 3600:
            raise ValueError(f"scheduler_timeout_s must be a number of seconds in (0, 3600], "
                             f"got {self.scheduler_timeout_s!r}")
        self.noises = [n if isinstance(n, NoiseConfig) else NoiseConfig(*n) for n in self.noises]

    def units(self) -> list[UnitSpec]:
        out = []
        for src in self.sources:
            src = src if isinstance(src, SessionData) else _absolute(src)
            for m in self.methods:
                for nz in self.noises:
                    out.append(UnitSpec(src, m, nz, self.eval, _absolute(self.out_dir),
                                        None if self.assets_dir is None else _absolute(self.assets_dir),
                                        _absolute(self.checkpoint_dir), self.method_factory,
                                        self.foxglove and nz.label == "none", self.foxglove_meshes,
                                        self.write_predictions))
        keys = [u.key for u in out]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise ValueError(f"two units would write the same results (same log name, method, noise): {dup}")
        return out


def _absolute(path: str | os.PathLike) -> str:
    """``path`` made absolute against this process's working directory (on the client, so that a
    worker started elsewhere opens the same file); ``~`` expanded, symlinks kept."""
    return os.path.abspath(os.path.expanduser(os.fspath(path)))


@dataclass
class SweepResult:
    """What a sweep did: unit keys computed, skipped (already done) and failed (key -> error)."""

    out_dir: Path
    computed: list[str]
    skipped: list[str]
    failed: dict[str, str]
    warnings: list[str]


# -- one unit (runs in a worker) -----------------------------------------------------------------
_SESSIONS: dict[str, SessionData] = {}
_ASSETS: dict[str, AssetDatabase] = {}


def _session_for(spec: UnitSpec) -> tuple[SessionData, list[str]]:
    if isinstance(spec.source, SessionData):
        return spec.source, []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if spec.source not in _SESSIONS:
            _SESSIONS.clear()  # keep one log in memory per worker
            _SESSIONS[spec.source] = load_session(spec.source)
    return _SESSIONS[spec.source], [str(w.message) for w in caught]


def resolve_assets(assets_dir: str | None, session_config: dict) -> AssetDatabase:
    """The asset database for a unit (see :class:`SweepConfig`); cached per process."""
    where = assets_dir or session_config.get("assets_dir")
    if where and Path(where, "index.json").is_file():
        key = str(Path(where).resolve())
        if key not in _ASSETS:
            db = AssetDatabase.load(where)
            for rec in db.records:  # preload: mesh file reads must not count as compute time
                db.mesh(rec.asset_id)
            _ASSETS[key] = db
        return _ASSETS[key]
    if assets_dir:
        raise EvaluationError(f"no asset database at {assets_dir} (expected {Path(assets_dir, 'index.json')})")
    seed = int(session_config.get("asset_seed", 0))
    key = f"procedural:{seed}"
    if key not in _ASSETS:
        from teleop_sim.world.asset_library import build_asset_database
        _ASSETS[key] = build_asset_database(seed=seed)
    return _ASSETS[key]


def _write_json(path: Path, obj) -> None:
    tmp = path.with_name(path.name + f".tmp-{uuid.uuid4().hex}")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True, default=_json_default))
    os.replace(tmp, path)


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return None if not math.isfinite(o) else float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _clean(d: dict) -> dict:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def unit_done(unit_dir: Path) -> bool:
    """A unit is done when its ``session.json`` exists and has this build's results version."""
    try:
        return json.loads((Path(unit_dir) / "session.json").read_text()).get("version") == RESULTS_VERSION
    except (OSError, ValueError):
        return False


def run_unit(spec: UnitSpec) -> dict:
    """Evaluate one unit and write it atomically; skip it when already done.

    Returns:
        ``{"key", "status": "computed" | "skipped" | "failed", "error", "warnings"}``.
    """
    final = spec.unit_dir()
    if unit_done(final):
        return {"key": spec.key, "status": "skipped", "error": None, "warnings": []}
    if final.exists():  # written by another results version: recompute
        shutil.rmtree(final, ignore_errors=True)
    try:
        problems = unit_path_problems(None if isinstance(spec.source, SessionData) else spec.source,
                                      spec.out_dir, spec.assets_dir,
                                      spec.checkpoint_dir if _loads_checkpoints(spec) else None)
        if problems:
            raise EvaluationError("; ".join(problems))
        session, warns = _session_for(spec)
        assets = resolve_assets(spec.assets_dir, session.config)
        factory = spec.method_factory or default_method_factory
        try:
            generator = factory(spec.method, assets=assets, checkpoint_dir=spec.checkpoint_dir,
                                category=session.room_type)
        except (EvaluationError, KeyboardInterrupt):
            raise
        except Exception as e:  # noqa: BLE001 - a missing or bad checkpoint fails this unit only
            raise EvaluationError(f"cannot build method {spec.method!r} for {session.room_type}: "
                                  f"{type(e).__name__}: {e}") from e
        if spec.write_predictions:
            from teleop_sim.evaluate.predictions import PredictionRecorder
            generator = PredictionRecorder(generator)
        ev = spec.eval
        if spec.foxglove and not ev.keep_trace:
            ev = EvalConfig(**{**asdict(ev), "keep_trace": True})
        try:
            result: UnitResult = evaluate_session(session, generator, spec.method, assets, spec.noise, ev)
        except (EvaluationError, KeyboardInterrupt):
            raise
        except Exception as e:  # noqa: BLE001 - a method failing on one log fails that unit, not the sweep
            raise EvaluationError(f"method {spec.method!r} failed on {spec.session_id}: "
                                  f"{type(e).__name__}: {e}") from e
        predictions = None
        if spec.write_predictions:
            from teleop_sim.evaluate.predictions import predictions_table, unit_metadata
            predictions = (predictions_table(generator.calls, result.updates, spec.session_id, spec.method,
                                             spec.noise.label, spec.eval.pacing),
                           [unit_metadata(spec.session_id, spec.method, spec.noise, spec.eval)])
    except EvaluationError as e:
        return {"key": spec.key, "status": "failed", "error": str(e), "warnings": []}
    return write_unit(spec, session, result, assets, warns, predictions=predictions)


def _loads_checkpoints(spec: UnitSpec) -> bool:
    """Whether the unit's method reads ``spec.checkpoint_dir`` (a built-in trained method through the
    default factory; a custom factory or a plug-in decides for itself)."""
    if spec.method_factory is not None:
        return False
    from inc3d.methods import METHODS
    return spec.method in METHODS and bool(METHODS[spec.method].trainable)


def write_unit(spec: UnitSpec, session: SessionData, result: UnitResult, assets: AssetDatabase,
               warns: list[str], extra_info: dict | None = None, predictions=None) -> dict:
    """Write one evaluated unit atomically into ``spec.unit_dir()`` (also used by ``teleop-sim score``).

    Args:
        extra_info: more keys for ``session.json`` (``score`` names its predictions file).
        predictions: ``(table, unit metadata)`` written as ``predictions.parquet``, or None.
    """
    final = spec.unit_dir()
    tmp = final.parent / f".tmp-{spec.key}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    if predictions is not None:
        from teleop_sim.evaluate.predictions import write_predictions
        write_predictions(predictions[0], tmp / "predictions.parquet", predictions[1])
    result.updates.to_parquet(tmp / "updates.parquet", index=False)
    result.objects.to_parquet(tmp / "objects.parquet", index=False)
    result.nodes.to_parquet(tmp / "nodes.parquet", index=False)
    _write_sample_frame(Path(spec.out_dir), session)
    info = {"format": RESULTS_FORMAT, "version": RESULTS_VERSION, "key": spec.key,
            "source": session.source or spec.session_id, "session_config": session.config,
            "streams": {k: {**v, "latencies_ns": list(v.get("latencies_ns", []))} for k, v in session.streams.items()},
            "noise": asdict(spec.noise), "eval": asdict(spec.eval), "summary": _clean(result.summary),
            **(extra_info or {})}
    _write_json(tmp / "session.json", info)
    if spec.foxglove:
        from teleop_sim.evaluate.foxglove import export_session
        fox = Path(spec.out_dir) / "foxglove"
        fox.mkdir(parents=True, exist_ok=True)
        export_session(fox / f"{spec.session_id}__{spec.method}.mcap", session, {spec.method: result.trace},
                       assets, meshes=spec.foxglove_meshes)
    try:
        os.rename(tmp, final)
    except OSError:  # another worker finished the same unit first
        shutil.rmtree(tmp, ignore_errors=True)
    return {"key": spec.key, "status": "computed", "error": None, "warnings": warns}


def _write_sample_frame(out_dir: Path, session: SessionData) -> None:
    """``OUT/sample_frames/<session>/{colour,depth,instance}.png`` from the log's attachments (once)."""
    from teleop_sim.log import topics

    att = (session.perception or {}).get("attachments") or {}
    names = {topics.SAMPLE_COLOUR_ATTACHMENT: "colour.png", topics.SAMPLE_DEPTH_ATTACHMENT: "depth.png",
             topics.SAMPLE_INSTANCE_ATTACHMENT: "instance.png"}
    if not any(n in att for n in names):
        return
    d = out_dir / "sample_frames" / re.sub(r"[^A-Za-z0-9_.\-]", "_", session.session_id)
    d.mkdir(parents=True, exist_ok=True)
    for name, fn in names.items():
        if name in att and not (d / fn).is_file():
            tmp = d / f".{fn}.tmp-{uuid.uuid4().hex[:8]}"
            tmp.write_bytes(att[name][1])
            os.replace(tmp, d / fn)


# -- the sweep -----------------------------------------------------------------------------------
def run_sweep(config: SweepConfig, client=None, progress: Callable[[dict], None] | None = None) -> SweepResult:
    """Run every unit of ``config`` not already in ``config.out_dir``; then rebuild the summaries.

    Args:
        config: the sweep.
        client: a ready ``dask.distributed.Client`` (else one is made from ``config.scheduler``).
        progress: called with each unit's status dict as it completes.
    """
    out = Path(config.out_dir)
    (out / "units").mkdir(parents=True, exist_ok=True)
    for stale in (out / "units").glob(".tmp-*"):  # left by an interrupted run
        shutil.rmtree(stale, ignore_errors=True)
    units = config.units()
    todo = [u for u in units if not unit_done(u.unit_dir())]
    todo_keys = {u.key for u in todo}
    statuses = [{"key": u.key, "status": "skipped", "error": None, "warnings": []}
                for u in units if u.key not in todo_keys]
    def done(st):
        statuses.append(st)
        if progress:
            progress(st)

    if todo:
        if client is not None or config.scheduler:
            _run_dask(todo, client, config.scheduler, done, config.scheduler_timeout_s)
        elif config.workers == 0 or len(todo) == 1:
            for u in todo:
                done(run_unit(u))
        else:
            n = min(config.workers or os.cpu_count() or 1, len(todo))
            with local_pool(n) as pool:  # interrupted: no worker outlives the sweep
                futures = [pool.submit(run_unit, u) for u in todo]
                for f in cf.as_completed(futures):
                    done(f.result())
    seen, warns = set(), []
    for st in statuses:
        for w in st["warnings"]:
            if w not in seen:
                seen.add(w)
                warns.append(w)
                warnings.warn(RecoveredLogWarning(w), stacklevel=2)
    failed = {s["key"]: s["error"] for s in statuses if s["status"] == "failed"}
    collect_results(out, failed=failed, warnings_seen=warns)
    return SweepResult(out, [s["key"] for s in statuses if s["status"] == "computed"],
                       [s["key"] for s in statuses if s["status"] == "skipped"], failed, warns)


def _run_dask(todo, client, scheduler, done, timeout_s: float = DEFAULT_SCHEDULER_TIMEOUT_S):
    from dask.distributed import as_completed
    own = client is None
    client = client or connect_dask(scheduler, timeout_s)
    try:
        futures = {client.submit(run_unit, u, pure=False): u for u in todo}
        for f in as_completed(list(futures)):
            try:
                done(f.result())
            except Exception as e:  # noqa: BLE001 - a lost worker (KilledWorker, ...) fails its unit only
                done({"key": futures[f].key, "status": "failed", "warnings": [],
                      "error": f"Dask task failed: {type(e).__name__}: {' '.join(str(e).split())}"})
    finally:
        if own:
            client.close()


# -- collecting ----------------------------------------------------------------------------------
def load_units(out_dir: str | os.PathLike) -> list[dict]:
    """The ``session.json`` of every finished unit of this results version (sorted by key)."""
    units, stale = [], []
    for p in sorted(Path(out_dir, "units").glob("*/session.json")):
        d = json.loads(p.read_text())
        if d.get("format") != RESULTS_FORMAT:
            raise EvaluationError(f"{p}: expected format {RESULTS_FORMAT!r}, got {d.get('format')!r}")
        if d.get("version") != RESULTS_VERSION:
            stale.append(p.parent.name)
            continue
        d["dir"] = str(p.parent)
        units.append(d)
    if stale:
        warnings.warn(f"{len(stale)} units under {Path(out_dir) / 'units'} have another results version than "
                      f"{RESULTS_VERSION} and are ignored (rerun the sweep to recompute them), e.g. {stale[0]}",
                      stacklevel=2)
    return units


def read_results(out_dir: str | os.PathLike) -> dict[str, pd.DataFrame]:
    """``sessions``, ``updates`` and ``objects`` tables of all finished units of a results dir."""
    units = load_units(out_dir)
    if not units:
        raise EvaluationError(f"no finished evaluation units under {Path(out_dir) / 'units'}")
    sessions = pd.DataFrame([u["summary"] for u in units])
    updates = pd.concat([pd.read_parquet(Path(u["dir"]) / "updates.parquet") for u in units], ignore_index=True)
    objects = pd.concat([pd.read_parquet(Path(u["dir"]) / "objects.parquet") for u in units], ignore_index=True)
    # nodes are per session (method-independent): one copy per session
    seen, node_parts = set(), []
    for u in units:
        sid = u["summary"].get("session")
        p = Path(u["dir"]) / "nodes.parquet"
        if sid not in seen and p.is_file():
            df = pd.read_parquet(p)
            if len(df):
                seen.add(sid)
                node_parts.append(df)
    nodes = pd.concat(node_parts, ignore_index=True) if node_parts else pd.DataFrame(
        columns=["session", "scene_id", *NODE_COLUMNS])
    return {"sessions": sessions, "updates": updates, "objects": objects, "nodes": nodes}


AGG_COLUMNS = ("compute_s_mean", "compute_s_median", "compute_s_p95", "compute_hz", "update_rate_hz",
               "latency_ms_p50", "latency_ms_p95", "e_pos_cm", "e_size_cm", "e_ang_deg", "cd", "fscore",
               "retrieval_acc", "n_missing", "bytes_per_update", "n_false_nodes", "n_missed_perception",
               "perc_misclass_rate", "perc_drift_final_m", "perc_drift_per_m")


def collect_results(out_dir: str | os.PathLike, failed: dict | None = None,
                    warnings_seen: Sequence[str] = ()) -> dict:
    """Rebuild ``updates/objects/sessions.parquet`` and ``summary.json`` from the unit dirs."""
    out = Path(out_dir)
    try:
        tables = read_results(out)
    except EvaluationError:
        tables = None
    groups = []
    if tables is not None:
        for name, df in tables.items():
            tmp = out / f".{name}.parquet.tmp-{uuid.uuid4().hex[:8]}"
            df.to_parquet(tmp, index=False)
            os.replace(tmp, out / f"{name}.parquet")
        s = tables["sessions"]
        keys = ["method", "noise", "pacing", "room_type"]
        for k, g in s.groupby(keys, dropna=False):
            row = dict(zip(keys, k))
            row["sessions"] = int(len(g))
            for c in AGG_COLUMNS:
                if c in g:
                    v = pd.to_numeric(g[c], errors="coerce").mean()
                    row[c] = None if not np.isfinite(v) else float(v)
            groups.append(row)
    prev = {}
    if (out / "summary.json").is_file():
        try:
            prev = json.loads((out / "summary.json").read_text())
        except ValueError:
            prev = {}
    _collect_predictions(out)
    summary = {"format": RESULTS_FORMAT, "version": RESULTS_VERSION,
               "units": 0 if tables is None else int(len(tables["sessions"])),
               "groups": groups, "failed": {**prev.get("failed", {}), **(failed or {})},
               "warnings": list(dict.fromkeys([*prev.get("warnings", []), *warnings_seen])),
               "machine": machine_info(), "git_commit": git_commit()}
    if tables is not None and "accuracy" in tables["sessions"]:
        none = tables["sessions"][tables["sessions"]["accuracy"] == "absent"]
        if len(none):  # logs without ground truth: say which and why (docs/robot_logs.md)
            summary["accuracy_absent"] = {"sessions": sorted(set(none["session"])),
                                          "why": str(none["accuracy_note"].iloc[0])}
    for k in list(summary["failed"]):
        if (out / "units" / k / "session.json").is_file():
            del summary["failed"][k]
    _write_json(out / "summary.json", summary)
    return summary


def _collect_predictions(out: Path) -> None:
    """``OUT/predictions.parquet``: the predictions of every finished unit that wrote some."""
    files = sorted(Path(out, "units").glob("*/predictions.parquet"))
    if not files:
        return
    from teleop_sim.evaluate.predictions import read_predictions, write_predictions
    tables, units = [], []
    for f in files:
        df, meta = read_predictions(f)
        tables.append(df)
        units += meta
    write_predictions(pd.concat(tables, ignore_index=True), out / "predictions.parquet", units)
