"""A sweep: every (session, method, noise) unit, in parallel, written as it goes, resumable.

On disk (``OUT`` is the results directory)::

    OUT/units/<session>__<method>__<noise>__<pacing>/
        updates.arrow     one row per played update (Arrow IPC file; pandas: pd.read_feather)
        objects.arrow     one row per ground-truth object (final scene)
        nodes.arrow       one row per node the robot emitted (rendered sessions; perception errors)
        session.json      the session row, plus the unit's spec
    OUT/sample_frames/<session>/{colour,depth}.png   a rendered session's sample camera frame
    OUT/updates.parquet, OUT/objects.parquet, OUT/nodes.parquet, OUT/sessions.parquet   all units concatenated
    OUT/summary.json      aggregates per (method, noise, pacing, room type), provenance, failures
    OUT/foxglove/<session>__<method>.mcap   optional Foxglove export (noise-free units)
    OUT/units/<key>/predictions.parquet, OUT/predictions.parquet   with ``write_predictions``
                          (every placement per update; :mod:`teleop_sim.evaluate.predictions`)

A unit is written into a temporary directory and renamed into place when complete, so an
interrupted sweep leaves only finished units under their final names; running the same sweep again
skips them (``session.json`` present, same results version) and computes the rest; a unit of
another results version is recomputed. The concatenated files and the
summary are rebuilt from the unit directories at the end (:func:`collect_results`).

Execution: ``workers=0`` runs units in this process; ``workers>=1`` (default: the CPU count) on
local worker processes (:func:`teleop_sim.evaluate.workers.local_pool`: interrupting the sweep
with SIGINT or SIGTERM ends them, and they end with this process); ``scheduler="tcp://host:8786"``
(or a ``dask.distributed.Client`` passed as ``client``) on a Dask distributed cluster.

Checkpoints: without ``checkpoint_dir`` each log is evaluated with the checkpoint set of its
perception mode; with one, a checkpoint trained for another robot than the log's is refused unless
``allow_perception_mismatch`` (:mod:`teleop_sim.evaluate.checkpoint_sets`); the session row says
what was used (``checkpoint_set``, ``checkpoint_dir``, ``checkpoint_perception``).

Paths: every path a unit opens (log, results directory, asset database, checkpoints: the set
directories of every mode, :func:`teleop_sim.resources.checkpoint_set_dirs`) is made
absolute here, on the client, so a worker whose working directory differs opens the same files;
the worker checks at the start of each unit that it can see them
(:func:`~teleop_sim.evaluate.workers.unit_path_problems`) and otherwise fails the unit with a
message naming itself and the path. An unreachable scheduler raises
:class:`~teleop_sim.evaluate.workers.SchedulerUnreachable` after ``scheduler_timeout_s``.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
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
from teleop_sim.resources import checkpoint_set_dirs

RESULTS_FORMAT = "teleop-inc3d-results"
RESULTS_VERSION = 4  # 2: wire_bytes_total, duration_s; 3: perception pairing, nodes; 4: "inputs" fingerprint, unit tables as .arrow


def default_method_factory(name: str, *, assets: AssetDatabase, checkpoint_dir: str, category: str,
                           perception: str | None = None):
    """Build a generator through :func:`inc3d.methods.make_method`.

    A trained method uses ``{name}-{category}.pt``; when that checkpoint is absent and
    ``{name}-all.pt`` exists, the all-categories model is used instead (the generator's
    ``checkpoint`` attribute, and the unit's ``session.json``, say so). The checkpoint's stored
    method and category must match (:func:`inc3d.train.checkpoint.load_checkpoint`). A name that
    is not built in is a plug-in (``module:factory`` or an ``inc3d.methods`` entry point), built by
    :func:`inc3d.methods.plugins.build_plugin`. ``perception``: the robot the checkpoint must have
    been trained for (None: not checked).
    """
    from inc3d.methods import METHODS, make_method

    if name not in METHODS:
        from inc3d.methods.plugins import build_plugin
        return build_plugin(name, assets=assets, checkpoint_dir=checkpoint_dir, category=category)
    return make_method(name, checkpoint_dir=checkpoint_dir, category=category, assets=assets, perception=perception)


def method_checkpoint(name: str, checkpoint_dir: str, category: str) -> Path | None:
    """The checkpoint file the default factory loads for a method and category (None: untrained method)."""
    from inc3d.methods import METHODS
    from inc3d.methods.incremental3d import resolve_checkpoint

    if name not in METHODS or not METHODS[name].trainable:
        return None
    return resolve_checkpoint(checkpoint_dir, name, category)[0]


@dataclass
class UnitSpec:
    """One unit of work; picklable (sent to worker processes or Dask workers)."""

    source: str | SessionData  # log path, or a ready session (tests)
    method: str
    noise: NoiseConfig
    eval: EvalConfig
    out_dir: str
    assets_dir: str | None = None
    checkpoint_dir: str | None = None  # None: the set of the log's perception mode, from checkpoint_sets
    method_factory: Callable | None = None
    foxglove: bool = False
    foxglove_meshes: bool = False
    write_predictions: bool = False
    checkpoint_sets: dict = field(default_factory=checkpoint_set_dirs)  # set name -> directory (client's)
    allow_perception_mismatch: bool = False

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
            the procedural library of the seed the log names (``assets`` metadata; see
            :func:`resolve_assets`), from the asset cache.
        checkpoint_dir: where ``{method}-{category}.pt`` live; None (default): each log uses the
            checkpoint set of its perception mode (:mod:`teleop_sim.evaluate.checkpoint_sets`).
        workers: 0 = in this process; None = one process per CPU; n = n processes.
        scheduler: Dask scheduler address; overrides ``workers``.
        foxglove: also write a Foxglove MCAP per noise-free (session, method).
        foxglove_meshes: triangle-list models instead of cubes in the Foxglove export.
        method_factory: callable(name, assets=, checkpoint_dir=, category=) -> generator.
        write_predictions: also write each unit's placements as a predictions file
            (``units/<key>/predictions.parquet`` and ``OUT/predictions.parquet``; docs/predictions.md).
        scheduler_timeout_s: seconds to wait for the scheduler's answer before giving up.
        allow_perception_mismatch: evaluate with checkpoints trained for another robot than the
            log's (else such a unit is refused, naming both).
    """

    sources: Sequence[str | os.PathLike | SessionData]
    methods: Sequence[str]
    out_dir: str | os.PathLike
    noises: Sequence[NoiseConfig] = (NoiseConfig(),)
    eval: EvalConfig = field(default_factory=EvalConfig)
    assets_dir: str | os.PathLike | None = None
    checkpoint_dir: str | os.PathLike | None = None
    workers: int | None = None
    scheduler: str | None = None
    foxglove: bool = False
    foxglove_meshes: bool = False
    method_factory: Callable | None = None
    write_predictions: bool = False
    scheduler_timeout_s: float = DEFAULT_SCHEDULER_TIMEOUT_S
    allow_perception_mismatch: bool = False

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
        sets = checkpoint_set_dirs()  # resolved once, here on the client
        ckpt = None if self.checkpoint_dir is None else _absolute(self.checkpoint_dir)
        for src in self.sources:
            src = src if isinstance(src, SessionData) else _absolute(src)
            for m in self.methods:
                for nz in self.noises:
                    out.append(UnitSpec(src, m, nz, self.eval, _absolute(self.out_dir),
                                        None if self.assets_dir is None else _absolute(self.assets_dir),
                                        ckpt, self.method_factory,
                                        self.foxglove and nz.label == "none", self.foxglove_meshes,
                                        self.write_predictions, dict(sets), bool(self.allow_perception_mismatch)))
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
    """What a sweep did: unit keys computed, skipped (already done with the same inputs) and failed
    (key -> error); ``warnings``: damaged logs, assumed asset libraries, and recomputed stale units."""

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
        try:
            st = os.stat(spec.source)
            key = f"{spec.source}:{st.st_mtime_ns}:{st.st_size}"  # a rewritten log is read again
        except OSError:
            key = spec.source  # load_session says what is wrong
        if key not in _SESSIONS:
            _SESSIONS.clear()  # keep one log in memory per worker
            _SESSIONS[key] = load_session(spec.source)
    return _SESSIONS[key], [str(w.message) for w in caught]


class AssetIdentityWarning(UserWarning):
    """A log that does not name its asset library: the evaluator says what it assumes."""


class StaleUnitWarning(UserWarning):
    """A finished unit whose inputs changed since it was computed; it is recomputed."""


_ASSET_WARNING_START = "asset library not named: "


def asset_identity(session_config: dict, log: str = "the log") -> dict | None:
    """The asset identity a log's metadata records (``assets``: ``{"content_hash", "seed", ...}``),
    or None for logs recorded before it existed.

    Raises:
        EvaluationError: the entry is there but not a JSON object with a string ``content_hash``.
    """
    raw = session_config.get("assets")
    if raw is None:
        return None
    if isinstance(raw, str):
        try:
            raw = json.loads(raw)
        except ValueError:
            raw = None
    if not isinstance(raw, dict) or not isinstance(raw.get("content_hash"), str) \
            or not (raw.get("seed") is None or (isinstance(raw.get("seed"), int) and not isinstance(raw.get("seed"), bool))):
        raise EvaluationError(f"{log}: metadata 'assets' must be a JSON object with a string content_hash and an "
                              f"integer or null seed, got {session_config.get('assets')!r}")
    return raw


def _load_dir(where: str) -> AssetDatabase:
    """A database directory, loaded once per process (again when its index.json changes)."""
    index = Path(where, "index.json")
    st = index.stat()
    key = f"dir:{Path(where).resolve()}:{st.st_mtime_ns}:{st.st_size}"
    if key not in _ASSETS:
        db = AssetDatabase.load(where)
        for rec in db.records:  # preload: mesh file reads must not count as compute time
            db.mesh(rec.asset_id)
        _ASSETS[key] = db
    return _ASSETS[key]


def resolve_assets(assets_dir: str | None, session_config: dict, log: str = "the log") -> AssetDatabase:
    """The asset database of a unit; loaded or built once per process (and per machine: the cache).

    - ``assets_dir`` (``--assets DIR``), else the log's ``assets_dir`` config entry: that directory.
    - Else the procedural library of the seed (and ``per_class``) the log's ``assets`` metadata
      names, from :func:`teleop_sim.world.asset_cache.cached_asset_database`. A log recorded with
      the user's own database (seed null) needs ``--assets DIR``.
    - A log without ``assets`` metadata (recorded before logs carried it): the procedural library
      of its ``asset_seed`` config entry, else seed 0, the only library those versions recorded
      with by default, with an :class:`AssetIdentityWarning` saying so.

    A log that names its library is only evaluated with a database of the same content hash
    (:meth:`inc3d.assets.AssetDatabase.content_hash`): anything else is refused with an
    :class:`EvaluationError` naming both hashes and where the database came from.
    """
    ident = asset_identity(session_config, log)
    where = assets_dir or session_config.get("assets_dir")
    if where and Path(where, "index.json").is_file():
        db, what = _load_dir(str(where)), f"the asset database at {where}"
    elif assets_dir:
        raise EvaluationError(f"no asset database at {assets_dir} (expected {Path(assets_dir, 'index.json')})")
    else:
        from teleop_sim.world.asset_cache import cache_dir, cached_asset_database
        if ident is None:
            seed, per_class = int(session_config.get("asset_seed", 0)), None
            warnings.warn(AssetIdentityWarning(
                f"{_ASSET_WARNING_START}logs recorded before logs carried their asset identity are evaluated with "
                f"the procedural library of seed {seed} (assumed); pass --assets DIR for a log recorded with "
                f"another"), stacklevel=2)  # one message for all such logs (the sweep keeps one copy)
        elif ident.get("seed") is None:
            raise EvaluationError(f"{log} was recorded with the user's own asset database (content hash "
                                  f"{ident['content_hash']}), not the procedural library: pass it with --assets DIR")
        else:
            seed, per_class = int(ident["seed"]), ident.get("per_class")
        db, _ = cached_asset_database(seed, per_class)
        what = f"the procedural library of seed {seed} (asset cache under {cache_dir()})"
    if ident is not None and db.content_hash() != ident["content_hash"]:
        raise EvaluationError(f"{log} was recorded with the asset library of content hash {ident['content_hash']}, "
                              f"but {what} has content hash {db.content_hash()}: evaluate with the database "
                              f"the session was recorded with (--assets DIR)")
    return db


def _write_json(path: Path, obj, indent: int | None = 1) -> None:
    tmp = path.with_name(path.name + f".tmp-{uuid.uuid4().hex}")
    tmp.write_text(json.dumps(obj, indent=indent, sort_keys=True, default=_json_default))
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


_DIGESTS: dict[tuple, str] = {}


def file_digest(path: str | os.PathLike) -> str:
    """SHA-256 hex of a file's bytes; computed once per process per (path, mtime, size)."""
    p = Path(path)
    st = p.stat()
    key = (str(p.resolve()), st.st_mtime_ns, st.st_size)
    if key not in _DIGESTS:
        h = hashlib.sha256()
        with open(p, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        _DIGESTS[key] = h.hexdigest()
    return _DIGESTS[key]


def unit_inputs(spec: UnitSpec, session: SessionData, assets: AssetDatabase, checkpoint: Path | None) -> dict:
    """The fingerprint of every input of a unit (stored as ``inputs`` in its ``session.json``).

    ``log``: the log file's name and SHA-256 (a ready :class:`SessionData` has no file: its id only);
    ``assets``: the content hash of the database used; ``checkpoint``: the file's name, SHA-256 and
    the category it was loaded as (``fallback`` when ``{method}-all.pt`` stood in), None for an
    untrained method or a custom factory; ``method``, ``noise``, ``eval``: the unit's settings.
    """
    if isinstance(spec.source, SessionData):
        log = {"session_id": spec.source.session_id, "sha256": None}
    else:
        log = {"name": Path(spec.source).name, "sha256": file_digest(spec.source)}
    ckpt = None
    if checkpoint is not None:
        loaded_as = checkpoint.stem[len(spec.method) + 1:]
        ckpt = {"name": checkpoint.name, "sha256": file_digest(checkpoint) if checkpoint.is_file() else "missing",
                "category": loaded_as, "fallback": loaded_as != session.room_type}
    inputs = {"log": log, "assets": assets.content_hash(), "checkpoint": ckpt, "method": spec.method,
              "noise": asdict(spec.noise), "eval": asdict(spec.eval)}
    if getattr(spec, "write_predictions", False):  # a unit computed without its predictions file is redone
        inputs["predictions"] = True
    return json.loads(json.dumps(inputs, sort_keys=True, default=_json_default))  # as stored


def _read_info(unit_dir: Path) -> dict | None:
    """A finished unit's ``session.json`` of this results version, else None."""
    try:
        info = json.loads((Path(unit_dir) / "session.json").read_text())
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) and info.get("version") == RESULTS_VERSION else None


def changed_inputs(unit_dir: Path, inputs: dict) -> list[str] | None:
    """Which inputs of a finished unit differ from ``inputs`` (empty: none); None when not finished."""
    info = _read_info(unit_dir)
    if info is None:
        return None
    stored = info.get("inputs") if isinstance(info.get("inputs"), dict) else {}
    return [k for k in inputs if stored.get(k) != inputs[k]]


def unit_done(unit_dir: Path, inputs: dict | None = None) -> bool:
    """A unit is done when its ``session.json`` exists with this build's results version and, when
    ``inputs`` is given (:func:`unit_inputs`), was computed from exactly those inputs."""
    changed = changed_inputs(unit_dir, inputs or {})
    return changed is not None and not changed


def unit_checkpoints(spec: UnitSpec, session: SessionData):
    """The :class:`~teleop_sim.evaluate.checkpoint_sets.CheckpointChoice` of a unit: ``spec.checkpoint_dir``,
    else the set of the session's perception mode (directories as the client resolved them)."""
    from teleop_sim.evaluate.checkpoint_sets import choose_checkpoints

    return choose_checkpoints(session.perception_mode, spec.checkpoint_dir, spec.checkpoint_sets or None)


def _unit_context(spec: UnitSpec):
    """(session, warnings, assets, inputs, checkpoint choice, checkpoint file or None) of a unit;
    raises EvaluationError when unusable."""
    session, warns = _session_for(spec)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assets = resolve_assets(spec.assets_dir, session.config, log=f"log {session.source or spec.session_id}")
    warns = warns + [str(w.message) for w in caught]
    choice = unit_checkpoints(spec, session)
    checkpoint = None if spec.method_factory is not None else \
        method_checkpoint(spec.method, choice.directory, session.room_type)
    return session, warns, assets, unit_inputs(spec, session, assets, checkpoint), choice, checkpoint


def unit_is_current(spec: UnitSpec) -> bool:
    """Whether a unit is finished and was computed from exactly its present inputs."""
    if _read_info(spec.unit_dir()) is None:
        return False
    try:
        inputs = _unit_context(spec)[3]
    except Exception:  # noqa: BLE001 - an unusable log, database or path: run_unit reports it
        return False
    return unit_done(spec.unit_dir(), inputs)


def run_unit(spec: UnitSpec) -> dict:
    """Evaluate one unit and write it atomically; skip it when done with the same inputs.

    A finished unit whose inputs changed since it was computed (log, assets, checkpoint, method,
    noise or evaluation settings: :func:`unit_inputs`) is recomputed, and a warning names what changed.

    Returns:
        ``{"key", "status": "computed" | "skipped" | "failed", "error", "warnings", "notes"}``
        (``warnings``: damaged log, assumed asset library; ``notes``: why a unit was recomputed).
    """
    final = spec.unit_dir()
    try:
        loads = _loads_checkpoints(spec)
        problems = unit_path_problems(None if isinstance(spec.source, SessionData) else spec.source,
                                      spec.out_dir, spec.assets_dir,
                                      spec.checkpoint_dir if loads and spec.checkpoint_dir is not None else None)
        if problems:
            raise EvaluationError("; ".join(problems))
        session, warns, assets, inputs, choice, checkpoint = _unit_context(spec)
        used = _check_checkpoints(spec, session, choice, checkpoint) if loads else {}
        changed = changed_inputs(final, inputs)
        if changed == []:
            return {"key": spec.key, "status": "skipped", "error": None, "warnings": []}
        notes = [f"unit {spec.key} recomputed: its {', '.join(changed)} changed since it was computed"] if changed else []
        try:
            if spec.method_factory is not None:
                generator = spec.method_factory(spec.method, assets=assets, checkpoint_dir=choice.directory,
                                                category=session.room_type)
            else:
                generator = default_method_factory(
                    spec.method, assets=assets, checkpoint_dir=choice.directory, category=session.room_type,
                    perception=None if spec.allow_perception_mismatch or not loads else session.perception_mode)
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
            meta = unit_metadata(spec.session_id, spec.method, spec.noise, spec.eval)
            meta["checkpoints"] = used or dict(NO_CHECKPOINTS)  # teleop-sim score writes the same columns
            predictions = (predictions_table(generator.calls, result.updates, spec.session_id, spec.method,
                                             spec.noise.label, spec.eval.pacing), [meta])
    except EvaluationError as e:
        return {"key": spec.key, "status": "failed", "error": str(e), "warnings": []}
    result.summary.update(used or NO_CHECKPOINTS)
    return write_unit(spec, session, result, assets, warns, predictions=predictions, inputs=inputs, notes=notes)


#: The session-row checkpoint columns of a unit that loaded no checkpoint (an untrained method).
NO_CHECKPOINTS = {"checkpoint_set": None, "checkpoint_dir": None, "checkpoint_perception": None}


def _check_checkpoints(spec: UnitSpec, session: SessionData, choice, checkpoint: Path | None) -> dict:
    """The session-row columns saying which checkpoints a trained unit uses; raises
    EvaluationError when the chosen set is not installed or (without
    ``allow_perception_mismatch``) the checkpoint was trained for another robot than the log's."""
    from teleop_sim.evaluate.checkpoint_sets import checkpoint_trained_for, missing_set, perception_mismatch
    from teleop_sim.evaluate.workers import worker_name

    log = session.source or spec.session_id
    why = missing_set(choice, log)
    if why:
        raise EvaluationError(f"{why} (on {worker_name()})")
    if checkpoint is None or not checkpoint.is_file():  # the factory says what is missing
        return {"checkpoint_set": choice.label, "checkpoint_dir": choice.directory, "checkpoint_perception": None}
    if not spec.allow_perception_mismatch:
        why = perception_mismatch(checkpoint, choice, log)
        if why:
            raise EvaluationError(why)
    return {"checkpoint_set": choice.label, "checkpoint_dir": choice.directory,
            "checkpoint_perception": checkpoint_trained_for(checkpoint)}


def _loads_checkpoints(spec: UnitSpec) -> bool:
    """Whether the unit's method reads checkpoints (a built-in trained method through the default
    factory; a custom factory or a plug-in decides for itself)."""
    if spec.method_factory is not None:
        return False
    from inc3d.methods import METHODS
    return spec.method in METHODS and bool(METHODS[spec.method].trainable)


def write_unit(spec: UnitSpec, session: SessionData, result: UnitResult, assets: AssetDatabase,
               warns: list[str], extra_info: dict | None = None, predictions=None, inputs: dict | None = None,
               notes: Sequence[str] = ()) -> dict:
    """Write one evaluated unit atomically into ``spec.unit_dir()`` (also used by ``teleop-sim score``).

    Args:
        extra_info: more keys for ``session.json`` (``score`` names its predictions file).
        predictions: ``(table, unit metadata)`` written as ``predictions.parquet``, or None.
        inputs: the unit's input fingerprint (:func:`unit_inputs`), stored for resumed sweeps.
        notes: why the unit was recomputed (returned with the status).
    """
    final = spec.unit_dir()
    tmp = final.parent / f".tmp-{spec.key}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir(parents=True)
    if predictions is not None:
        from teleop_sim.evaluate.predictions import write_predictions
        write_predictions(predictions[0], tmp / "predictions.parquet", predictions[1])
    for name in UNIT_TABLES:
        if name == "nodes" and not len(result.nodes):
            continue  # an oracle session emits no nodes: no file (readers treat a missing one as empty)
        _write_unit_table(getattr(result, name), tmp / f"{name}.arrow")
    _write_sample_frame(Path(spec.out_dir), session)
    info = {"format": RESULTS_FORMAT, "version": RESULTS_VERSION, "key": spec.key,
            "source": session.source or spec.session_id, "session_config": session.config,
            "streams": {k: {**v, "latencies_ns": list(v.get("latencies_ns", []))} for k, v in session.streams.items()},
            "noise": asdict(spec.noise), "eval": asdict(spec.eval), "summary": _clean(result.summary),
            **({"inputs": inputs} if inputs is not None else {}), **(extra_info or {})}
    _write_json(tmp / "session.json", info, indent=None)  # compact: the C encoder (indent forces the Python one)
    if spec.foxglove:
        from teleop_sim.evaluate.foxglove import export_session
        fox = Path(spec.out_dir) / "foxglove"
        fox.mkdir(parents=True, exist_ok=True)
        export_session(fox / f"{spec.session_id}__{spec.method}.mcap", session, {spec.method: result.trace},
                       assets, meshes=spec.foxglove_meshes)
    if final.exists():  # stale (other inputs or results version): replaced only now that the new one is complete
        old = final.parent / f".tmp-{spec.key}-old-{uuid.uuid4().hex[:8]}"
        try:
            os.rename(final, old)
            shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass
    try:
        os.rename(tmp, final)
    except OSError:  # another worker finished the same unit first
        shutil.rmtree(tmp, ignore_errors=True)
    return {"key": spec.key, "status": "computed", "error": None, "warnings": warns, "notes": list(notes)}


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
    current = [unit_is_current(u) for u in units]  # finished with the same inputs: skipped
    todo = [u for u, c in zip(units, current) if not c]
    statuses = [{"key": u.key, "status": "skipped", "error": None, "warnings": []}
                for u, c in zip(units, current) if c]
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
                category = AssetIdentityWarning if w.startswith(_ASSET_WARNING_START) else RecoveredLogWarning
                warnings.warn(category(w), stacklevel=2)
    notes = [n for st in statuses for n in st.get("notes", [])]
    for n in notes:
        warnings.warn(StaleUnitWarning(n), stacklevel=2)
    failed = {s["key"]: s["error"] for s in statuses if s["status"] == "failed"}
    collect_results(out, failed=failed, warnings_seen=warns)
    return SweepResult(out, [s["key"] for s in statuses if s["status"] == "computed"],
                       [s["key"] for s in statuses if s["status"] == "skipped"], failed, warns + notes)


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


#: Per-unit tables, each an Arrow IPC file ``<name>.arrow`` (uncompressed; pandas metadata kept).
UNIT_TABLES = ("updates", "objects", "nodes")


_TABLE_SCHEMAS: dict[tuple, object] = {}


def unit_arrow_table(df: pd.DataFrame):
    """``pa.Table.from_pandas(df, preserve_index=False)``, the same table (schema, pandas metadata,
    values) at about half the cost: each column is converted on its own (numpy columns through
    their array, extension ones such as ``str`` and ``Int64`` through theirs, NaN as null as
    ``from_pandas`` does), and the schema with its pandas metadata is made once per layout
    (column names, pandas dtypes and Arrow types) and reused."""
    import pyarrow as pa

    arrays, dtypes = [], []
    for _, s in df.items():
        dt = s.dtype
        dtypes.append(str(dt))
        if isinstance(dt, np.dtype) and dt.kind in "fiub":
            arrays.append(pa.array(s.to_numpy(), from_pandas=True))
        else:
            arrays.append(pa.array(s.array, from_pandas=True))
    key = (tuple(df.columns), tuple(dtypes), tuple(a.type for a in arrays))
    schema = _TABLE_SCHEMAS.get(key)
    if schema is None:
        table = pa.Table.from_pandas(df, preserve_index=False)
        if len(_TABLE_SCHEMAS) < 256 and [f.type for f in table.schema] == list(key[2]):  # else never reused
            _TABLE_SCHEMAS[key] = table.schema
        return table
    return pa.Table.from_arrays(arrays, schema=schema)


def _write_unit_table(df: pd.DataFrame, path: Path) -> None:
    """One unit table as an Arrow IPC file: ~10x cheaper to write and read than a small Parquet file."""
    import pyarrow.feather as feather

    feather.write_feather(unit_arrow_table(df), path, compression="uncompressed")


def _unit_tables(units: list[dict]) -> dict:
    """``updates``, ``objects`` and ``nodes`` of finished units as concatenated Arrow tables.

    Read with pyarrow and concatenated without a pandas round trip per unit (columns unified by
    name, in order of first appearance, as ``pd.concat`` does; a column missing from a unit is null).
    """
    import pyarrow as pa
    import pyarrow.feather as feather

    def concat(parts):
        # the first unit's pandas metadata (index=False: no index; nullable dtypes such as Int64) is kept
        return pa.concat_tables(parts, promote_options="default") if parts else None

    def read(path):
        return feather.read_table(path, memory_map=False, use_threads=False)

    out = {name: concat([read(Path(u["dir"]) / f"{name}.arrow") for u in units])
           for name in ("updates", "objects")}
    # nodes are per session (method-independent): one copy per session
    seen, node_parts = set(), []
    for u in units:
        sid = u["summary"].get("session")
        p = Path(u["dir"]) / "nodes.arrow"
        if sid not in seen and p.is_file():
            t = read(p)
            if t.num_rows:
                seen.add(sid)
                node_parts.append(t)
    out["nodes"] = concat(node_parts)
    return out


def _empty_nodes() -> pd.DataFrame:
    return pd.DataFrame(columns=["session", "scene_id", *NODE_COLUMNS])


def read_results(out_dir: str | os.PathLike) -> dict[str, pd.DataFrame]:
    """``sessions``, ``updates``, ``objects`` and ``nodes`` tables of all finished units of a results dir."""
    units = load_units(out_dir)
    if not units:
        raise EvaluationError(f"no finished evaluation units under {Path(out_dir) / 'units'}")
    tables = _unit_tables(units)
    return {"sessions": pd.DataFrame([u["summary"] for u in units]),
            "updates": tables["updates"].to_pandas(), "objects": tables["objects"].to_pandas(),
            "nodes": tables["nodes"].to_pandas() if tables["nodes"] is not None else _empty_nodes()}


AGG_COLUMNS = ("compute_s_mean", "compute_s_median", "compute_s_p95", "compute_hz", "update_rate_hz",
               "latency_ms_p50", "latency_ms_p95", "e_pos_cm", "e_size_cm", "e_ang_deg", "cd", "fscore",
               "retrieval_acc", "n_missing", "bytes_per_update", "n_false_nodes", "n_missed_perception",
               "perc_misclass_rate", "perc_drift_final_m", "perc_drift_per_m")


def collect_results(out_dir: str | os.PathLike, failed: dict | None = None,
                    warnings_seen: Sequence[str] = ()) -> dict:
    """Rebuild ``updates/objects/sessions.parquet`` and ``summary.json`` from the unit dirs."""
    import pyarrow.parquet as pq

    out = Path(out_dir)
    units = load_units(out)
    tables = None
    groups = []
    if units:
        tables = {"sessions": pd.DataFrame([u["summary"] for u in units]), **_unit_tables(units)}
        for name, t in tables.items():
            tmp = out / f".{name}.parquet.tmp-{uuid.uuid4().hex[:8]}"
            if name == "sessions":
                t.to_parquet(tmp, index=False)
            elif t is None:
                _empty_nodes().to_parquet(tmp, index=False)
            else:
                pq.write_table(t, tmp)
            os.replace(tmp, out / f"{name}.parquet")
        s = tables["sessions"]
        keys = ["method", "noise", "pacing", "room_type"] + [k for k in ("perception", "checkpoint_set") if k in s]
        for k, g in s.groupby(keys, dropna=False):
            row = {c: (None if isinstance(v, float) and not math.isfinite(v) else v) for c, v in zip(keys, k)}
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
    if tables is not None:
        from teleop_sim.evaluate.checkpoint_sets import checkpoint_set_rows
        summary["checkpoint_sets"] = checkpoint_set_rows(tables["sessions"])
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
