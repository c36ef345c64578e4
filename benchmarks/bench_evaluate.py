"""Evaluator overhead: 180 default sessions with Incremental3D in one process, this build vs a reference.

    python benchmarks/bench_evaluate.py                        # reference: the commit before issue 8's evaluator work
    python benchmarks/bench_evaluate.py --reference HEAD~3 --repeats 2

What it does:

1. Records the default run's main sessions as the issue measured them (``teleop-sim run``'s setup
   at the time: the procedural asset library of seed 0, 60 test rooms per category of
   ``generate_split``, the ``verizon-lte-up`` link, oracle perception, the run's session seeds) into a temporary directory, once per build
   with that build's recorder (the log format moved on since the reference: version 2 logs are
   not readable by it). Recording is not timed.
2. Evaluates ``incremental3d`` on all of them in **one process** (``SweepConfig(workers=0)``,
   default ``EvalConfig``, assets rebuilt from the logs' seed, as ``teleop-sim evaluate logs/``
   does), once with a **reference** build (``--reference REV``, checked out with ``git worktree``
   into a temporary directory) and once with **this** build (with a cold asset cache, then warm:
   the asset database is built once per machine). Each evaluation runs in a fresh subprocess that
   imports torch before the clock starts.
3. Prints, per build: the wall time of the sweep (``total``), the method's compute time (sum of
   ``compute_ns``: generator ``apply`` plus placing meshes, what Table 1 times) and the rest
   (reading logs, ground-truth sampling, metrics, writing results, collecting), and the ratio of
   the reference's rest to this build's; then the rest split into ``shape`` (the time inside
   ``playback._shape`` and ``playback._gt_points``: surface sampling and the k-d tree CD/F-score,
   1000 points per mesh) and ``other`` (everything else), with the ratio of the other parts. Then it checks that the per-object metrics of the two
   builds are equal (``objects.parquet``: boxes, errors, CD, F-score, assets).

On a shared machine the numbers move with the load; ``--repeats`` keeps the fastest of N runs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Rooms per category (the issue's 180 default sessions: 60 per category, oracle perception).
SESSIONS_PER_CATEGORY = 60
#: The last commit before issue 8's evaluator work (k-d tree metrics were already in it).
DEFAULT_REFERENCE = "662d382"
METRIC_COLUMNS = ("object_id", "gt_asset", "pred_asset", "missing", "e_pos_cm", "e_size_cm", "e_ang_deg",
                  "cd", "fscore", "same_asset", "pred_cx", "pred_cy", "pred_cz", "pred_sx", "pred_sy", "pred_sz",
                  "pred_yaw")


def record_default_logs(out: Path, root: str) -> int:
    """The default run's main sessions (60 test rooms per category over verizon-lte-up) into ``out``,
    recorded with the code under ``root``; returns the number of logs."""
    sys.path.insert(0, root)
    from teleop_sim.link import LinkConfig
    from teleop_sim.record import SessionConfig, record_session
    from teleop_sim.run import LINKS, RunConfig, _session_seed
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_split

    import dataclasses

    rc = RunConfig()
    out.mkdir(parents=True, exist_ok=True)
    assets = build_asset_database(seed=rc.asset_seed)
    # the setup, whatever the run's defaults became since: oracle perception (builds that
    # have a perception mode), 60 rooms per category
    oracle = {"perception_mode": "oracle"} if "perception_mode" in {f.name for f in dataclasses.fields(SessionConfig)} \
        else {}
    cfg = SessionConfig(link=LinkConfig(**LINKS[rc.link]), **oracle)
    n = 0
    for ci, c in enumerate(rc.categories):
        for i, scene in enumerate(generate_split(c, "test", SESSIONS_PER_CATEGORY, rc.seed, assets)):
            p = out / f"{scene.scene_id}__{rc.link}.mcap"
            if not p.is_file():
                record_session(scene, p, cfg, seed=_session_seed(rc.seed, ci, i, 0), assets=assets)
            n += 1
    return n


def worker(root: str, logs: str, out: str, checkpoints: str) -> dict:
    """One timed sweep in this process with the code under ``root``; returns the timings."""
    sys.path.insert(0, root)
    import torch  # noqa: F401 - imported before the clock starts, as in a long-lived worker
    import pandas as pd
    from teleop_sim.evaluate import EvalConfig, SweepConfig, run_sweep

    from teleop_sim.evaluate import playback

    shape = [0.0, 0]  # seconds in the shape metrics (outermost call only), nesting depth

    def timed(f):
        def g(*a, **k):
            shape[1] += 1
            t0 = time.perf_counter()
            try:
                return f(*a, **k)
            finally:
                shape[1] -= 1
                if not shape[1]:
                    shape[0] += time.perf_counter() - t0
        return g

    # GT sampling and CD/F-score of a placement (both builds have these two functions)
    playback._shape, playback._gt_points = timed(playback._shape), timed(playback._gt_points)
    sources = sorted(str(p) for p in Path(logs).glob("*.mcap"))
    cfg = SweepConfig(sources, ["incremental3d"], out, eval=EvalConfig(), workers=0, checkpoint_dir=checkpoints)
    t = time.perf_counter()
    result = run_sweep(cfg)
    total = time.perf_counter() - t
    if result.failed:
        raise SystemExit(f"{len(result.failed)} units failed, e.g. {next(iter(result.failed.values()))}")
    compute = float(pd.read_parquet(Path(out) / "updates.parquet")["compute_ns"].sum()) / 1e9
    return {"total_s": total, "compute_s": compute, "rest_s": total - compute, "shape_s": shape[0],
            "other_s": total - compute - shape[0], "units": len(result.computed),
            "failed": len(result.failed)}


def run_worker(root: Path, logs: Path, out: Path, checkpoints: Path, cache: Path, record: bool = False) -> dict:
    # the reference looked for traces beside the checkout; point it at this build's packaged ones
    env = {**os.environ, "PYTHONPATH": str(root), "TELEOP_CACHE_DIR": str(cache),
           "TELEOP_TRACES_DIR": str(ROOT / "teleop_sim" / "data" / "traces")}
    cmd = [sys.executable, "-W", "ignore", str(Path(__file__).resolve()), "--worker", str(root), "--logs", str(logs),
           "--out", str(out), "--checkpoints", str(checkpoints)] + (["--record"] if record else [])
    proc = subprocess.run(cmd, env=env, cwd=str(root), capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"evaluation with {root} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def compare_objects(a: Path, b: Path) -> str:
    import numpy as np
    import pandas as pd
    x = pd.read_parquet(a / "objects.parquet").sort_values(["session", "object_id"]).reset_index(drop=True)
    y = pd.read_parquet(b / "objects.parquet").sort_values(["session", "object_id"]).reset_index(drop=True)
    if len(x) != len(y):
        return f"DIFFERENT: {len(x)} vs {len(y)} object rows"
    bad = []
    for c in METRIC_COLUMNS:
        u, v = x[c].to_numpy(), y[c].to_numpy()
        if u.dtype.kind == "f":
            same = np.array_equal(u, v, equal_nan=True)
        else:
            same = list(u) == list(v)
        if not same:
            bad.append(c)
    return f"identical ({len(x)} objects, columns {', '.join(METRIC_COLUMNS)})" if not bad else \
        f"DIFFERENT in {', '.join(bad)}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", default=DEFAULT_REFERENCE, help="git revision of the reference build")
    ap.add_argument("--repeats", type=int, default=1, help="runs per build; the fastest is kept")
    ap.add_argument("--checkpoints", default=str(ROOT / "teleop_sim" / "data" / "checkpoints" / "oracle"),
                    help="checkpoint directory both builds load (default: the packaged checkpoints)")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--logs", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--record", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        if args.record:
            print(json.dumps({"logs": record_default_logs(Path(args.logs), args.worker)}))
        else:
            print(json.dumps(worker(args.worker, args.logs, args.out, args.checkpoints)))
        return 0
    if args.repeats < 1:
        print(f"--repeats must be >= 1, got {args.repeats}", file=sys.stderr)
        return 2
    tmp = Path(tempfile.mkdtemp(prefix="bench-evaluate-"))
    ref_root = tmp / "reference"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(ref_root), args.reference],
                   check=True, capture_output=True)
    checkpoints = Path(args.checkpoints).resolve()
    logs = {"reference": tmp / "logs-reference", "this": tmp / "logs-this"}
    try:
        t = time.perf_counter()
        n = run_worker(ref_root, logs["reference"], tmp, checkpoints, tmp / "cache-rec", record=True)["logs"]
        n_this = run_worker(ROOT, logs["this"], tmp, checkpoints, tmp / "cache-rec", record=True)["logs"]
        print(f"logs: {n} + {n_this} sessions recorded under {tmp} ({time.perf_counter() - t:.1f} s)")
        runs: dict[str, dict] = {}
        for rep in range(args.repeats):
            for name, root, cache in (("reference", ref_root, tmp / "cache-ref"),
                                      ("this build, cold cache", ROOT, tmp / f"cache-cold-{rep}"),
                                      ("this build, warm cache", ROOT, tmp / f"cache-cold-{rep}")):
                out = tmp / f"out-{name.replace(' ', '').replace(',', '-')}-{rep}"
                r = run_worker(root, logs["reference" if root == ref_root else "this"], out, checkpoints, cache)
                r["out"] = out
                if name not in runs or r["total_s"] < runs[name]["total_s"]:
                    runs[name] = r
        ref = runs["reference"]
        print(f"\nincremental3d, {n} sessions, one process (reference = {args.reference}):")
        print(f"{'build':<26} {'total s':>8} {'compute s':>10} {'rest s':>8} {'rest ratio':>11} "
              f"{'shape s':>8} {'other s':>8} {'other ratio':>12}")
        for name, r in runs.items():
            print(f"{name:<26} {r['total_s']:8.2f} {r['compute_s']:10.2f} {r['rest_s']:8.2f} "
                  f"{ref['rest_s'] / r['rest_s']:10.1f}x {r['shape_s']:8.2f} {r['other_s']:8.2f} "
                  f"{ref['other_s'] / r['other_s']:11.1f}x   ({r['units']} units, {r['failed']} failed)")
        print("rest = total - compute; shape = ground-truth sampling + CD/F-score of each placement "
              "(part of rest); other = rest - shape")
        print(f"\nper-object metrics, reference vs this build: "
              f"{compare_objects(ref['out'], runs['this build, warm cache']['out'])}")
        print(f"load average: {', '.join(f'{x:.2f}' for x in os.getloadavg())}, {os.cpu_count()} CPUs")
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(ref_root)], capture_output=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
