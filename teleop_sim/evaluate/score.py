"""``teleop-sim score``: score predictions files against their logs; the same results files as
``teleop-sim evaluate`` (argv parsed only in :func:`main`).

Each (session, method, noise, pacing) group of the predictions becomes one evaluation unit: its
placements are replayed through the evaluator (:func:`teleop_sim.evaluate.playback.evaluate_session`)
with the compute times recovered from ``ready_ns``, and written by the sweep's own unit writer,
so the tables are those of ``evaluate``. Every file and group is checked before anything is
written; a bad file stops the command naming what arrived.
"""

from __future__ import annotations

import os
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from teleop_sim.evaluate.session import EvaluationError, RecoveredLogWarning, load_session


@dataclass
class ScoreConfig:
    """A scoring job.

    Attributes:
        predictions: predictions files (docs/predictions.md).
        logs: the session logs they were made from (files or directories of ``*.mcap``); a
            session is matched by the log's file stem.
        out_dir: results directory (same layout as ``teleop-sim evaluate``; resumable).
        assets_dir: asset database directory (default: as ``evaluate``, from the log).
        overrides: playback settings that replace the file's (``n_points``, ``seed``,
            ``fscore_threshold``, ``chamfer_directions``); None keeps the file's or the default.
    """

    predictions: Sequence[str | os.PathLike]
    logs: Sequence[str | os.PathLike]
    out_dir: str | os.PathLike
    assets_dir: str | os.PathLike | None = None
    overrides: dict | None = None

    def __post_init__(self):
        if not self.predictions:
            raise ValueError("score needs at least one predictions file, got none")
        if not self.logs:
            raise ValueError("score needs the logs the predictions were made from (--logs), got none")


def score(config: ScoreConfig) -> dict:
    """Score every unit of the predictions; returns ``{"computed", "skipped", "failed"}`` unit keys.

    Raises:
        PredictionsError: a bad predictions file, a session without a log, a group that does
            not fit its log (nothing is written then).
        EvaluationError: an unusable log.
    """
    import pandas as pd  # here, not at the top: the command line's parser imports this module

    from teleop_sim.evaluate.command import expand_logs
    from teleop_sim.evaluate.playback import evaluate_session
    from teleop_sim.evaluate.predictions import (UNIT_KEYS, PredictionsError, prepare_replay, read_predictions,
                                                 unit_settings)
    from teleop_sim.evaluate.sweep import UnitSpec, changed_inputs, collect_results, resolve_assets, write_unit

    logs = {Path(p).stem: p for p in expand_logs(config.logs)}
    frames, metas = [], []
    for p in config.predictions:
        df, meta = read_predictions(p)
        df["_base"] = str(Path(p).resolve().parent)
        df["_file"] = str(p)
        frames.append(df)
        metas += meta
    rows = pd.concat(frames, ignore_index=True)
    unknown = sorted(set(rows["session"]) - set(logs))
    if unknown:
        where = rows.loc[rows["session"] == unknown[0], "_file"].iloc[0]
        raise PredictionsError(f"predictions file {where}: session(s) {unknown[:5]} have no log among --logs "
                               f"(sessions there: {sorted(logs)[:10]}); a session is a log's file stem")
    dup = rows.groupby(list(UNIT_KEYS))["_file"].nunique()
    if (dup > 1).any():
        k = dup[dup > 1].index[0]
        raise PredictionsError(f"unit {dict(zip(UNIT_KEYS, k))} appears in more than one predictions file")
    overrides = {k: v for k, v in (config.overrides or {}).items() if v is not None}
    out = Path(config.out_dir)
    (out / "units").mkdir(parents=True, exist_ok=True)
    jobs, seen_warnings, loaded = [], [], {}
    for key, g in rows.groupby(list(UNIT_KEYS), sort=True):
        session_id, method, noise_label, pacing = key
        if session_id not in loaded:  # each log read once, however many units it has
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                loaded[session_id] = load_session(logs[session_id])
            seen_warnings += [str(w.message) for w in caught if issubclass(w.category, RecoveredLogWarning)]
        session = loaded[session_id]
        nz, ev = unit_settings(metas, session_id, method, noise_label, pacing, overrides)
        spec = UnitSpec(str(logs[session_id]), method, nz, ev, str(out), None if config.assets_dir is None
                        else str(config.assets_dir))
        assets = resolve_assets(spec.assets_dir, session.config)
        source, base = str(g["_file"].iloc[0]), Path(g["_base"].iloc[0])
        g = g.drop(columns=["_base", "_file"]).reset_index(drop=True)
        g.attrs["source"] = source
        jobs.append((spec, session, source, prepare_replay(g, session, assets, base)))
    computed, skipped, failed = [], [], {}
    for spec, session, source, (generator, clock, assets) in jobs:
        inputs = score_inputs(spec, source, assets)
        if changed_inputs(spec.unit_dir(), inputs) == []:  # same log, predictions file, assets, settings
            skipped.append(spec.key)
            continue
        try:
            result = evaluate_session(session, generator, spec.method, assets, spec.noise, spec.eval, clock=clock)
            clock.check()
        except EvaluationError as e:
            failed[spec.key] = str(e)
            continue
        result.summary.update(_checkpoint_columns(metas, spec))
        write_unit(spec, session, result, assets, [], extra_info={"predictions": source}, inputs=inputs)
        computed.append(spec.key)
    collect_results(out, failed=failed, warnings_seen=list(dict.fromkeys(seen_warnings)))
    return {"computed": computed, "skipped": skipped, "failed": failed}


def _checkpoint_columns(metas, spec) -> dict:
    """The checkpoint columns of a scored unit's session row, as ``evaluate --write-predictions``
    recorded them in the file's unit metadata (``checkpoints``); none recorded: null."""
    from teleop_sim.evaluate.sweep import NO_CHECKPOINTS

    key = (spec.session_id, spec.method, spec.noise.label, spec.eval.pacing)
    meta = next((u for u in metas if (u.get("session"), u.get("method"), u.get("noise"), u.get("pacing")) == key), None)
    got = (meta or {}).get("checkpoints")
    return {k: got.get(k) for k in NO_CHECKPOINTS} if isinstance(got, dict) else dict(NO_CHECKPOINTS)


def score_inputs(spec, source: str, assets) -> dict:
    """The fingerprint of a scored unit (``inputs`` in its ``session.json``): the log and the
    predictions file (name and SHA-256), the asset database's content hash, the method name, the
    noise and the playback settings. A resumed ``score`` recomputes a unit when any differs."""
    import json
    from dataclasses import asdict

    from teleop_sim.evaluate.sweep import file_digest

    inputs = {"log": {"name": Path(spec.source).name, "sha256": file_digest(spec.source)},
              "predictions": {"name": Path(source).name, "sha256": file_digest(source)},
              "assets": assets.content_hash(), "method": spec.method, "noise": asdict(spec.noise),
              "eval": asdict(spec.eval)}
    return json.loads(json.dumps(inputs, sort_keys=True))  # as stored


def register(subparsers) -> None:
    p = subparsers.add_parser("score", help="score predictions files against their logs (same results as evaluate)",
                              description=__doc__.splitlines()[0])
    p.add_argument("predictions", nargs="+", help="predictions .parquet files (docs/predictions.md)")
    p.add_argument("--logs", nargs="+", required=True, help="the session logs (files or directories of .mcap)")
    p.add_argument("--out", required=True, help="results directory (resumable)")
    p.add_argument("--assets", default=None, help="asset database dir (default: from the log config)")
    p.add_argument("--points", type=int, default=None,
                   help="surface points per object (default: the file's setting, else 1000)")
    p.add_argument("--seed", type=int, default=None, help="surface-sampling seed (default: the file's, else 0)")
    p.set_defaults(func=main)


def main(args) -> int:
    try:
        config = ScoreConfig(args.predictions, args.logs, args.out, args.assets,
                             {"n_points": args.points, "seed": args.seed})
        res = score(config)
    except (EvaluationError, ValueError) as e:
        print(f"teleop-sim score: error: {e}", file=sys.stderr)
        return 2
    print(f"{len(res['computed'])} units scored, {len(res['skipped'])} already done, {len(res['failed'])} failed "
          f"-> {args.out}")
    for key, err in res["failed"].items():
        print(f"  failed {key}: {err}", file=sys.stderr)
    return 1 if res["failed"] else 0
