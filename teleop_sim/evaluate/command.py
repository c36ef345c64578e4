"""``teleop-sim evaluate``: play logs through methods and write results (argv parsed only here)."""

from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from teleop_sim.evaluate.session import EvaluationError
from teleop_sim.evaluate.workers import DEFAULT_SCHEDULER_TIMEOUT_S
from teleop_sim.resources import CHECKPOINT_SETS

if TYPE_CHECKING:  # playback and sweep load pandas, trimesh and torch: imported where used
    from teleop_sim.evaluate.sweep import SweepConfig

DEFAULT_METHODS = ("passthrough", "incremental3d", "incremental3d_nocurriculum", "baseline1", "baseline2")


def expand_logs(paths) -> list[str]:
    """Log files from paths: a directory contributes its ``*.mcap`` files (sorted)."""
    out = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(p.glob("*.mcap"))
            if not found:
                raise EvaluationError(f"directory {p} holds no .mcap log")
            out += [str(f) for f in found]
        else:
            out.append(str(p))
    return out


def register(subparsers) -> None:
    p = subparsers.add_parser("evaluate", help="play logs through methods; write per-update/session results",
                              description=__doc__.splitlines()[0])
    p.add_argument("logs", nargs="+", help="MCAP session logs, or directories of them")
    p.add_argument("--methods", default=",".join(DEFAULT_METHODS),
                   help="comma-separated method names: built-in, installed plug-in (entry point group "
                        "inc3d.methods) or module:factory")
    p.add_argument("--out", required=True, help="results directory (resumable)")
    p.add_argument("--noise", action="append", default=None,
                   help="'none' or KIND:RATE (repeatable), e.g. missing_node:0.1")
    p.add_argument("--noise-sweep", action="store_true",
                   help="add every noise kind at 2, 5, 10, 20, 30 %% (the paper's Table 5)")
    p.add_argument("--noise-seed", type=int, default=0, help="seed of the noise draws")
    p.add_argument("--pacing", default="realtime",  # checked by EvalConfig (playback.PACINGS)
                   help="realtime: hand updates over at arrival; afap: back to back")
    p.add_argument("--points", type=int, default=1000, help="surface points per object for CD / F-score")
    p.add_argument("--seed", type=int, default=0, help="surface-sampling seed")
    p.add_argument("--assets", default=None, help="asset database dir (default: from the log config)")
    p.add_argument("--checkpoints", default=None, metavar="DIR|SET",
                   help="checkpoint directory, or a set name (" + ", ".join(CHECKPOINT_SETS) + "); default: "
                        "each log the set of its perception mode (rendered logs the 'rendered' set, oracle logs "
                        "the 'oracle' set)")
    p.add_argument("--allow-perception-mismatch", action="store_true",
                   help="evaluate with checkpoints trained for another robot than the log's (e.g. the oracle "
                        "set on rendered logs); refused otherwise")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (0 = in process)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--scheduler-timeout", type=float, default=DEFAULT_SCHEDULER_TIMEOUT_S, metavar="SECONDS",
                   help="give up when the scheduler has not answered after this long (default: %(default)s)")
    p.add_argument("--foxglove", action="store_true", help="also write Foxglove MCAPs (noise-free units)")
    p.add_argument("--foxglove-meshes", action="store_true", help="meshes instead of cubes in Foxglove output")
    p.add_argument("--write-predictions", action="store_true",
                   help="also write OUT/predictions.parquet: every placement per update (teleop-sim score reads it)")
    p.set_defaults(func=main)


def config_from_args(args) -> SweepConfig:
    from inc3d.noise import NoiseConfig, paper_noise_grid, parse_noise
    from teleop_sim.evaluate.playback import EvalConfig
    from inc3d.errors import check_output_dir
    from teleop_sim.evaluate.checkpoint_sets import resolve_checkpoints_arg
    from teleop_sim.evaluate.sweep import SweepConfig

    for flag, value in (("--seed", args.seed), ("--noise-seed", args.noise_seed)):
        if value < 0:
            raise ValueError(f"{flag} must be >= 0, got {value}")
    check_output_dir(args.out, "--out results directory", create=False)
    noises = [parse_noise(s, args.noise_seed) for s in (args.noise or ["none"])]
    if args.noise_sweep:
        noises += [n for n in paper_noise_grid(args.noise_seed) if n.label not in {m.label for m in noises}]
        if not any(n.label == "none" for n in noises):
            noises.insert(0, NoiseConfig(seed=args.noise_seed))
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    from inc3d.methods.plugins import check_method

    for m in methods:  # fail before any log is read, not once per unit (plug-ins: import errors too)
        check_method(m)
    return SweepConfig(expand_logs(args.logs), methods, args.out, noises,
                       EvalConfig(pacing=args.pacing, n_points=args.points, seed=args.seed),
                       args.assets, resolve_checkpoints_arg(args.checkpoints), args.workers, args.scheduler,
                       args.foxglove, args.foxglove_meshes, write_predictions=args.write_predictions,
                       scheduler_timeout_s=args.scheduler_timeout,
                       allow_perception_mismatch=bool(getattr(args, "allow_perception_mismatch", False)))


def main(args) -> int:
    client = None
    try:
        if args.scheduler:  # first, before torch and pandas load: an unreachable cluster is said at once
            from teleop_sim.evaluate.workers import connect_dask
            client = connect_dask(args.scheduler, args.scheduler_timeout)
        config = config_from_args(args)
        missing = [p for p in config.sources if isinstance(p, str) and not Path(p).exists()]
        if missing:  # before any unit runs
            raise EvaluationError(f"log {missing[0]} does not exist"
                                  + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
        from teleop_sim.evaluate.checkpoint_sets import precheck
        precheck(config.sources, config.methods,  # a missing set, a checkpoint of the other robot: refused now
                 None if config.checkpoint_dir is None else str(Path(config.checkpoint_dir).absolute()),
                 config.allow_perception_mismatch)
        return evaluate(config, client=client)
    except (EvaluationError, ValueError) as e:
        print(f"teleop-sim evaluate: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:  # SIGINT, or SIGTERM while local workers run (their processes are ended)
        signum = getattr(e, "signum", signal.SIGINT)
        print(f"teleop-sim evaluate: interrupted by {signal.Signals(signum).name}; finished units are kept "
              f"in {args.out}, run the same command again to resume", file=sys.stderr)
        return 128 + signum
    finally:
        if client is not None:
            client.close()


def evaluate(config: SweepConfig, client=None) -> int:
    """Run a sweep with a progress bar; print a one-line summary; exit code 1 when units failed."""
    from tqdm import tqdm

    from teleop_sim.evaluate.sweep import run_sweep

    n = len(config.units())
    with tqdm(total=n, desc="evaluate", unit="unit", file=sys.stderr, disable=None) as bar:
        res = run_sweep(config, client=client, progress=lambda st: bar.update(1))
        bar.update(n - bar.n)
    if res.failed and not res.computed and not res.skipped:  # one error line: the distinct reasons
        raise EvaluationError(f"no unit could be evaluated ({len(res.failed)} failed): "
                              + "; ".join(sorted(set(res.failed.values()))))
    print(f"{len(res.computed)} units computed, {len(res.skipped)} already done, {len(res.failed)} failed "
          f"-> {res.out_dir}")
    print(_checkpoint_line(res.out_dir))
    for key, err in res.failed.items():
        print(f"  failed {key}: {err}", file=sys.stderr)
    absent = _accuracy_absent(res.out_dir)
    if absent:
        print(f"note: {len(absent['sessions'])} sessions without ground truth, e.g. {absent['sessions'][0]}: "
              f"{absent['why']}", file=sys.stderr)
    return 1 if res.failed else 0


def _checkpoint_line(out_dir) -> str:
    """One line: the checkpoint sets (or directories) the results were computed with, per log mode."""
    import json

    from teleop_sim.evaluate.checkpoint_sets import describe_sets
    try:
        rows = json.loads((Path(out_dir) / "summary.json").read_text()).get("checkpoint_sets") or []
    except (OSError, ValueError):
        rows = []
    return describe_sets(rows)


def _accuracy_absent(out_dir) -> dict:
    import json
    try:
        return json.loads((Path(out_dir) / "summary.json").read_text()).get("accuracy_absent") or {}
    except (OSError, ValueError):
        return {}
