"""Predictions files: what a method placed for every update, written by ``teleop-sim evaluate
--write-predictions`` and scored by ``teleop-sim score`` (docs/predictions.md).

A predictions file is one Parquet table, format version :data:`PREDICTIONS_VERSION`, one row per
(session, method, noise, pacing, update, placed object); an update that placed nothing has one
row with a null ``object_id``. Columns (``*`` required):

======================  ===========  ===============================================================
``format_version`` *    int64        :data:`PREDICTIONS_VERSION` on every row
``session`` *           string       the log's file stem (``teleop-sim evaluate``'s session id)
``method`` *            string       the method's name, as it appears in the results
``sequence`` *          int64        the update's robot send counter (``/robot/updates`` ``sequence``)
``ready_ns`` *          int64        when the placed meshes were ready, nanoseconds, log clock
``object_id`` *         int64, null  the object (node) id from the update; null: nothing placed
``cls`` *               string       fine SG-FRONT class
``cx cy cz`` *          float64      box centre, metres, REP-103 world frame (z up, floor z = 0)
``sx sy sz`` *          float64      full box size along the object's own x/y/z, metres, > 0
``yaw`` *               float64      radians about +z
``asset_id``            string, null an asset of the evaluator's database; null: see ``mesh_path``
``mesh_path``           string, null a mesh file (relative to the predictions file) in the object's
                                     frame, fitted to the unit box and placed on the box
``transform``           16 float64   row-major 4x4 from the asset's unit-box mesh to the world,
                                     null: the box's own (``Box.transform()``)
``noise``               string       noise label of the unit (default ``none``)
``pacing``              string       ``realtime`` (default) or ``afap``
``step``                int64        the update's step (informational)
======================  ===========  ===============================================================

The file's key-value metadata ``teleop-inc3d.predictions`` (JSON) carries, when ``evaluate``
wrote it, each unit's noise and playback settings, so that ``score`` reproduces them exactly.

Timing: ``score`` recovers each update's compute time from ``ready_ns`` on the evaluator's
virtual clock (``realtime``: ``compute = ready - max(arrival, previous ready)``; ``afap``:
``compute = ready - previous ready``, the first from its arrival), so a method run elsewhere is
timed by its own clock, in the log's time base.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from inc3d.graph import Box, PlacedObject
from inc3d.noise import NO_NOISE, NoiseConfig
from inc3d.vocab import FINE_TO_COARSE
from teleop_sim.evaluate.playback import PACINGS, EvalConfig
from teleop_sim.evaluate.session import EvaluationError, SessionData

PREDICTIONS_FORMAT = "teleop-inc3d-predictions"
PREDICTIONS_VERSION = 1
SUPPORTED_VERSIONS = (1,)
METADATA_KEY = b"teleop-inc3d.predictions"
BOX_COLUMNS = ("cx", "cy", "cz", "sx", "sy", "sz", "yaw")
REQUIRED_COLUMNS = ("format_version", "session", "method", "sequence", "ready_ns", "object_id", "cls",
                    *BOX_COLUMNS)
OPTIONAL_COLUMNS = ("asset_id", "mesh_path", "transform", "noise", "pacing", "step")
UNIT_KEYS = ("session", "method", "noise", "pacing")


class PredictionsError(EvaluationError):
    """A predictions file that cannot be scored; the message names the file and what arrived."""


# -- writing (teleop-sim evaluate --write-predictions) --------------------------------------------
class PredictionRecorder:
    """Wraps a generator and keeps what each ``apply`` returned (cleared by ``reset``).

    The wrapper adds one list append per update to the timed call (well under a microsecond).
    """

    def __init__(self, generator):
        self.generator = generator
        self.name = getattr(generator, "name", "generator")
        self.calls: list[list[PlacedObject]] = []

    def reset(self, scene_id=None):
        self.calls = []
        return self.generator.reset(scene_id)

    def apply(self, update):
        placed = list(self.generator.apply(update))
        self.calls.append(placed)
        return placed

    def scene(self):
        return self.generator.scene()


def predictions_table(calls: Sequence[Sequence[PlacedObject]], updates: pd.DataFrame, session: str, method: str,
                      noise: str, pacing: str) -> pd.DataFrame:
    """The predictions rows of one unit from the recorded ``apply`` results and its updates table.

    ``apply`` is called for the updates with new objects or relations, in row order; the others
    (and updates that placed nothing) get one row with a null ``object_id``.
    """
    called = ((updates["n_new"] > 0) | (updates["n_relations"] > 0)).to_numpy() if len(updates) else []
    if int(np.sum(called)) != len(calls):
        raise EvaluationError(f"session {session}, method {method!r}: {len(calls)} apply calls recorded for "
                              f"{int(np.sum(called))} updates with content; cannot write predictions")
    rows, k = [], 0
    for (_, u), c in zip(updates.iterrows(), called):
        placed = calls[k] if c else []
        k += int(c)
        base = {"format_version": PREDICTIONS_VERSION, "session": session, "method": method, "noise": noise,
                "pacing": pacing, "sequence": int(u["sequence"]), "step": int(u["step"]),
                "ready_ns": int(u["finish_ns"])}
        if not placed:
            rows.append({**base, "object_id": None, "cls": None, **{b: math.nan for b in BOX_COLUMNS},
                         "asset_id": None, "mesh_path": None, "transform": None})
        for p in placed:
            t = np.asarray(p.transform, dtype=np.float64)
            rows.append({**base, "object_id": int(p.id), "cls": p.cls,
                         **dict(zip(BOX_COLUMNS, (float(v) for v in p.box.as_array()))),
                         "asset_id": p.asset_id, "mesh_path": None,
                         "transform": None if np.array_equal(t, p.box.transform()) else t.reshape(16).tolist()})
    df = pd.DataFrame(rows, columns=[*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS])
    return _typed(df)


def _typed(df: pd.DataFrame) -> pd.DataFrame:
    df = df.copy()
    for c in ("format_version", "sequence", "ready_ns", "step"):
        if c in df:
            df[c] = df[c].astype("int64")
    df["object_id"] = df["object_id"].astype("Int64")
    for c in BOX_COLUMNS:
        df[c] = df[c].astype("float64")
    for c in ("session", "method", "cls", "asset_id", "mesh_path", "noise", "pacing"):
        if c in df:
            df[c] = df[c].astype(object)
    return df


def write_predictions(df: pd.DataFrame, path: str | os.PathLike, units: Sequence[dict] = ()) -> Path:
    """Write a predictions table (atomically) with its unit settings in the file metadata.

    Args:
        df: rows as made by :func:`predictions_table` (any number of units).
        path: output ``.parquet`` path.
        units: per unit ``{"session", "method", "noise", "pacing", "noise_config": dict, "eval": dict}``.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    table = pa.Table.from_pandas(_typed(df), preserve_index=False)
    if "transform" in df and df["transform"].isna().all():
        table = table.set_column(table.schema.get_field_index("transform"), "transform",
                                 pa.array([None] * len(df), type=pa.list_(pa.float64())))
    meta = {"format": PREDICTIONS_FORMAT, "version": PREDICTIONS_VERSION, "units": list(units)}
    table = table.replace_schema_metadata({**(table.schema.metadata or {}), METADATA_KEY: json.dumps(meta).encode()})
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
    return path


def unit_metadata(session: str, method: str, noise: NoiseConfig, eval_config: EvalConfig) -> dict:
    return {"session": session, "method": method, "noise": noise.label, "pacing": eval_config.pacing,
            "noise_config": asdict(noise), "eval": asdict(eval_config)}


# -- reading (teleop-sim score) -------------------------------------------------------------------
def read_predictions(path: str | os.PathLike) -> tuple[pd.DataFrame, list[dict]]:
    """Read and check one predictions file.

    Returns:
        (rows with every optional column filled with its default, per-unit metadata list).

    Raises:
        PredictionsError: not Parquet, another format version, missing columns, bad values
            (names the file, the column and what arrived).
    """
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise PredictionsError(f"predictions file {path} does not exist")
    try:
        table = pq.read_table(path)
    except Exception as e:  # noqa: BLE001 - anything pyarrow refuses is not a predictions file
        raise PredictionsError(f"predictions file {path}: not a readable Parquet file ({type(e).__name__}: {e})") from e
    meta_raw = (table.schema.metadata or {}).get(METADATA_KEY)
    units: list[dict] = []
    if meta_raw is not None:
        try:
            meta = json.loads(meta_raw)
            units = list(meta.get("units", []))
        except (ValueError, AttributeError, TypeError):
            raise PredictionsError(f"predictions file {path}: metadata {METADATA_KEY.decode()!r} is not JSON "
                                   f"with a 'units' list, got {meta_raw[:80]!r}") from None
    df = table.to_pandas()
    missing = [c for c in REQUIRED_COLUMNS if c not in df.columns]
    if missing:
        raise PredictionsError(f"predictions file {path}: missing columns {missing} (it has {list(df.columns)}); "
                               f"see docs/predictions.md")
    versions = sorted(set(pd.to_numeric(df["format_version"], errors="coerce").dropna().astype(int)))
    bad_version = [v for v in versions if v not in SUPPORTED_VERSIONS]
    if bad_version or df["format_version"].isna().any():
        raise PredictionsError(f"predictions file {path}: format_version {bad_version or 'null'}; this build reads "
                               f"version(s) {list(SUPPORTED_VERSIONS)}")
    defaults = {"asset_id": None, "mesh_path": None, "transform": None, "noise": NO_NOISE, "pacing": "realtime",
                "step": -1}
    for c, v in defaults.items():
        if c not in df.columns:
            df[c] = v
    _check_values(df, path)
    return df, units


def _where(df: pd.DataFrame, mask) -> str:
    r = df[mask].iloc[0]
    return f"session {r['session']!r}, sequence {r['sequence']}, object {r['object_id']}"


def _check_values(df: pd.DataFrame, path: Path) -> None:
    """Types and values that no method could produce: each error names the first bad row."""
    for c in ("sequence", "ready_ns"):
        v = pd.to_numeric(df[c], errors="coerce")
        if v.isna().any() or (v < 0).any() or (v != np.floor(v)).any():
            raise PredictionsError(f"predictions file {path}: column {c!r} must hold integers >= 0, got "
                                   f"{df[c][v.isna() | (v < 0) | (v != np.floor(v))].iloc[0]!r} "
                                   f"({int((v.isna() | (v < 0)).sum())} bad rows)")
        df[c] = v.astype("int64")
    for c in ("session", "method", "noise", "pacing"):
        bad = ~df[c].map(lambda s: isinstance(s, str) and s != "")
        if bad.any():
            raise PredictionsError(f"predictions file {path}: column {c!r} must be a non-empty string, got "
                                   f"{df.loc[bad, c].iloc[0]!r} ({int(bad.sum())} rows)")
    bad = ~df["pacing"].isin(PACINGS)
    if bad.any():
        raise PredictionsError(f"predictions file {path}: pacing must be one of {list(PACINGS)}, got "
                               f"{df.loc[bad, 'pacing'].iloc[0]!r}")
    placed = df["object_id"].notna()
    df["object_id"] = df["object_id"].astype("Int64")
    p = df[placed]
    bad_cls = ~p["cls"].isin(list(FINE_TO_COARSE))
    if bad_cls.any():
        raise PredictionsError(f"predictions file {path}: unknown class {p.loc[bad_cls, 'cls'].iloc[0]!r} at "
                               f"{_where(p, bad_cls)}; expected a fine SG-FRONT class (inc3d.vocab.FINE_CLASSES)")
    box = p[list(BOX_COLUMNS)].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=np.float64)
    nonfinite = ~np.isfinite(box).all(axis=1)
    if nonfinite.any():
        raise PredictionsError(f"predictions file {path}: {int(nonfinite.sum())} placed rows have a missing or "
                               f"non-finite box value, e.g. {_where(p, nonfinite)}: {box[nonfinite][0].tolist()}")
    nonpos = (box[:, 3:6] <= 0).any(axis=1)
    if nonpos.any():
        raise PredictionsError(f"predictions file {path}: {int(nonpos.sum())} placed rows have a size <= 0 m, "
                               f"e.g. {_where(p, nonpos)}: size {box[nonpos][0, 3:6].tolist()}")
    both = p["asset_id"].notna() & p["mesh_path"].notna()
    if both.any():
        raise PredictionsError(f"predictions file {path}: a row gives both asset_id and mesh_path at {_where(p, both)}; "
                               "give one")
    for i, t in p["transform"].items():
        if t is not None and not (isinstance(t, float) and math.isnan(t)):
            a = np.asarray(t, dtype=np.float64)
            if a.shape != (16,) or not np.isfinite(a).all():
                raise PredictionsError(f"predictions file {path}: transform must be 16 finite numbers (row-major "
                                       f"4x4) or null, got {a.shape} values at {_where(p, p.index == i)}")
    dup = df[placed].duplicated(subset=[*UNIT_KEYS, "sequence", "object_id"])
    if dup.any():
        raise PredictionsError(f"predictions file {path}: object placed twice by one update at "
                               f"{_where(df[placed], dup)}")
    df.attrs["source"] = str(path)


class ReplayedMethod:
    """A generator that returns the placements of a predictions file, update by update.

    Made per (session, method, noise, pacing) group by :func:`prepare_replay`; keyed by the
    update's ``step`` (unique within a session's arrivals, checked there).
    """

    def __init__(self, name: str, by_step: dict[int, list[PlacedObject]]):
        self.name = name
        self.by_step = by_step
        self.reset()

    def reset(self, scene_id=None):
        self._placed: dict[int, PlacedObject] = {}

    def apply(self, update):
        placed = list(self.by_step.get(int(update.step), []))
        for p in placed:
            self._placed[p.id] = p
        return placed

    def scene(self):
        return dict(self._placed)


class ScriptedClock:
    """The integer-nanosecond clock that replays compute times: the evaluator reads it twice per
    update (before ``apply``, after placing the meshes); the pair differs by that update's compute."""

    def __init__(self, compute_ns: Sequence[int]):
        self.compute_ns = [int(c) for c in compute_ns]
        self.calls = 0
        self.now = 0

    def __call__(self) -> int:
        i, second = divmod(self.calls, 2)
        self.calls += 1
        if second:
            if i >= len(self.compute_ns):
                raise EvaluationError(f"replay clock read for update {i} of {len(self.compute_ns)}")
            self.now += self.compute_ns[i]
        return self.now

    def check(self) -> None:
        if self.calls != 2 * len(self.compute_ns):
            raise EvaluationError(f"the playback read the replay clock {self.calls} times for "
                                  f"{len(self.compute_ns)} updates (expected two reads per update)")


def compute_times(ready_ns: Sequence[int], arrival_ns: Sequence[int], pacing: str) -> list[int]:
    """Per update (arrival order), the compute time that makes the evaluator finish at ``ready_ns``.

    Raises:
        ValueError: a ready time before the update could start (its arrival, or in realtime the
            previous update's ready time), naming the update index.
    """
    out, prev = [], None
    for i, (ready, arr) in enumerate(zip(ready_ns, arrival_ns)):
        if pacing == "realtime":
            start = arr if prev is None else max(arr, prev)
        else:
            start = arr if prev is None else prev
        if ready < start:
            why = ("its arrival" if start == arr else "the previous update's ready time")
            raise ValueError(f"update {i} is ready at {ready} ns, before {why} {start} ns "
                             f"(a generator handles one update at a time, after it arrives)")
        out.append(int(ready - start))
        prev = ready
    return out


def prepare_replay(rows: pd.DataFrame, session: SessionData, assets, base_dir: Path):
    """Check one group's rows against its session and build (generator, clock, asset database).

    Raises:
        PredictionsError: updates missing or unknown, repeated steps, ready times impossible,
            an unknown asset id or an unreadable mesh.
    """
    src = rows.attrs.get("source", "predictions")
    method = str(rows["method"].iloc[0])
    what = f"predictions file {src}: session {session.session_id!r}, method {method!r}"
    arrivals = session.arrivals
    seqs = [a.sequence for a in arrivals]
    given = set(int(s) for s in rows["sequence"])
    unknown = sorted(given - set(seqs))
    if unknown:
        raise PredictionsError(f"{what}: sequences {unknown[:10]} are not updates the log received "
                               f"(it has {len(seqs)}: {seqs[:10]}{'...' if len(seqs) > 10 else ''})")
    absent = [s for s in seqs if s not in given]
    if absent:
        raise PredictionsError(f"{what}: no row for the received updates with sequence {absent[:10]} "
                               f"({len(absent)} of {len(seqs)}); every update needs a row (object_id null when "
                               "it placed nothing)")
    steps = [int(a.update.step) for a in arrivals]
    if len(set(steps)) != len(steps):
        raise PredictionsError(f"{what}: the log repeats update steps; its updates cannot be matched")
    ready = rows.groupby("sequence")["ready_ns"].agg(["min", "max"])
    uneven = ready[ready["min"] != ready["max"]]
    if len(uneven):
        raise PredictionsError(f"{what}: rows of update sequence {int(uneven.index[0])} give different ready_ns "
                               f"({int(uneven['min'].iloc[0])}, {int(uneven['max'].iloc[0])})")
    pacing = str(rows["pacing"].iloc[0])
    try:
        compute = compute_times([int(ready.loc[s, "min"]) for s in seqs], [a.arrival_time_ns for a in arrivals], pacing)
    except ValueError as e:
        raise PredictionsError(f"{what}: {e}") from None
    # an update the evaluator does not hand over (no objects, no relations) must place nothing
    seq_step = {a.sequence: int(a.update.step) for a in arrivals}
    placed_rows = rows[rows["object_id"].notna()]
    meshes: dict[str, Path] = {}
    by_step: dict[int, list[PlacedObject]] = {}
    for r in placed_rows.itertuples(index=False):
        box = Box([r.cx, r.cy, r.cz], [r.sx, r.sy, r.sz], r.yaw)
        asset = None if _null(r.asset_id) else str(r.asset_id)
        if not _null(r.mesh_path):
            mp = Path(str(r.mesh_path))
            mp = mp if mp.is_absolute() else base_dir / mp
            asset = f"mesh:{r.mesh_path}"
            meshes[asset] = (mp, str(r.cls))
        elif asset is not None and asset not in assets:
            raise PredictionsError(f"{what}: asset {asset!r} (sequence {r.sequence}, object {r.object_id}) is not in "
                                   f"the asset database ({len(assets)} assets); give --assets or a mesh_path")
        transform = None if _null(r.transform) else np.asarray(r.transform, dtype=np.float64).reshape(4, 4)
        by_step.setdefault(seq_step[int(r.sequence)], []).append(
            PlacedObject(int(r.object_id), str(r.cls), box, asset, transform))
    content = {int(a.update.step) for a in arrivals if a.update.new_objects or a.update.new_relations}
    idle = sorted(set(by_step) - content)
    if idle and str(rows["noise"].iloc[0]) == NO_NOISE:
        raise PredictionsError(f"{what}: objects placed for updates with steps {idle[:10]} that carry no object and "
                               "no relation (the evaluator never hands those to a method)")
    if meshes:
        assets = _with_meshes(assets, meshes, what)
    return ReplayedMethod(method, by_step), ScriptedClock(compute), assets


def _null(v) -> bool:
    if v is None:
        return True
    if isinstance(v, float) and math.isnan(v):
        return True
    return v is pd.NA


def _with_meshes(assets, meshes: dict[str, tuple[Path, str]], what: str):
    """A copy of ``assets`` with the predicted mesh files added (unit-box normalised)."""
    import trimesh

    from inc3d.assets import AssetDatabase, AssetRecord, normalise_to_unit_box

    recs, loaded = list(assets.records), {r.asset_id: assets.mesh(r.asset_id) for r in assets.records}
    for aid, (path, cls) in sorted(meshes.items()):
        try:
            mesh = trimesh.load(path, force="mesh")
            if len(mesh.faces) == 0:
                raise ValueError("no faces")
        except Exception as e:  # noqa: BLE001 - a mesh file we cannot use is named
            raise PredictionsError(f"{what}: cannot read mesh {path} ({type(e).__name__}: {e})") from None
        unit, ext = normalise_to_unit_box(mesh)
        recs.append(AssetRecord(aid, cls, 0, 0, ext, np.zeros(assets.feature_dim, dtype=np.float32)))
        loaded[aid] = unit
    return AssetDatabase(recs, loaded)


def unit_settings(units_meta: Sequence[dict], session: str, method: str, noise: str, pacing: str,
                  overrides: dict) -> tuple[NoiseConfig, EvalConfig]:
    """The noise and playback settings of a unit: from the file's metadata when ``evaluate`` wrote
    it, else from the noise label (seed 0) and the defaults; ``overrides`` (command-line values
    that are not None) win."""
    meta = next((u for u in units_meta if (u.get("session"), u.get("method"), u.get("noise"), u.get("pacing"))
                 == (session, method, noise, pacing)), None)
    try:
        if meta is not None:
            nz = NoiseConfig(**meta["noise_config"])
            ev = dict(meta["eval"])
        else:
            if noise == NO_NOISE:
                nz = NoiseConfig()
            else:
                kind, _, rate = noise.rpartition("-")
                nz = NoiseConfig(kind, float(rate), 0)
            ev = {}
        ev.update({k: v for k, v in overrides.items() if v is not None})
        ev["pacing"] = pacing
        ev["keep_trace"] = False
        return nz, EvalConfig(**ev)
    except (ValueError, TypeError, KeyError) as e:
        raise PredictionsError(f"unit (session {session!r}, method {method!r}, noise {noise!r}): bad noise or "
                               f"playback settings ({type(e).__name__}: {e})") from None
