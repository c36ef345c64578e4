"""``teleop-sim perceive``: record what the rendered robot perceives in training rooms, for training.

The learned methods can be trained on the robot's own output instead of perturbed ground truth
(issue "Learn from what the robot perceives"). This command walks the rendered robot
(:func:`teleop_sim.perception.perceive_session`, Algorithm 2) through every room of one split of
an SG-FRONT-layout dataset (``teleop-sim world``) and writes, per room, the updates it sent and,
per node, the true object it stands for (from the simulator's diagnostics), in the format of
:mod:`inc3d.datasets.perceived`::

    teleop-sim perceive --data data/world_big --category bedroom --split train --rooms 1000 \
        --out data/world_big/perceived/rendered --workers 2

- No link and no log: only the robot's side. The comparison streams are not measured
  (``stream_keyframe_interval_s = 0``), which changes nothing the robot sends (their noise has its
  own generator) and takes about half the time.
- Seeds: a room's perception seed is derived from ``--seed`` and its scene id
  (``SeedSequence([seed, crc32(scene_id)])``), so it does not depend on ``--rooms`` or on the order.
- Resumable: rooms already in the output file are skipped; every finished room is appended and
  flushed at once, so an interrupted run keeps what it did. The manifest records the perception
  configuration; resuming with another configuration or seed is refused.
- A room the robot cannot build (:class:`teleop_sim.perception.GeometryError`) is counted, named
  on stderr and skipped.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import zlib
from dataclasses import replace
from pathlib import Path

import numpy as np

#: The perception mode recorded in the manifest (and so in the checkpoints trained on it).
PERCEPTION_MODE = "rendered"


def room_seed(seed: int, scene_id: str) -> int:
    """The perception seed of one room (see the module docstring)."""
    return int(np.random.SeedSequence([int(seed), zlib.crc32(scene_id.encode("utf-8"))]).generate_state(1)[0])


def perception_config():
    """The rendered robot's defaults, without stream measurement."""
    from teleop_sim.perception import PerceptionConfig

    return replace(PerceptionConfig(), stream_keyframe_interval_s=0.0)


_WORKER: dict = {}


def _worker_assets(assets_dir: str):
    """The asset database of this worker process, loaded on its first room."""
    if _WORKER.get("dir") != assets_dir:
        from inc3d.assets import AssetDatabase

        _WORKER.update(dir=assets_dir, assets=AssetDatabase.load(assets_dir), config=perception_config())
    return _WORKER["assets"], _WORKER["config"]


def perceive_room(scene, seed: int, assets, config=None):
    """One room -> (:class:`inc3d.datasets.perceived.PerceivedRoom` or None, problem or None)."""
    from inc3d.datasets.perceived import PerceivedRoom
    from teleop_sim.perception import GeometryError, perceive_session

    config = config if config is not None else perception_config()
    s = room_seed(seed, scene.scene_id)
    try:
        session = perceive_session(scene, assets, config=config, seed=s)
    except GeometryError as e:
        return None, f"room {scene.scene_id}: {e}"
    true_of = {d.node_id: d.true_id for d in session.diagnostics}
    updates = [su.update for su in session.updates]
    true_ids = [[true_of.get(o.id) for o in u.new_objects] for u in updates]
    return PerceivedRoom(scene.scene_id, s, updates, true_ids), None


def _perceive_job(args):
    scene, seed, assets_dir = args
    assets, config = _worker_assets(assets_dir)
    room, problem = perceive_room(scene, seed, assets, config)
    return scene.scene_id, (room.to_json() if room is not None else None), problem


def run_perceive(args) -> int:
    from inc3d.assets import AssetDatabase
    from inc3d.datasets.perceived import read_manifest, split_file, write_manifest, done_scene_ids
    from inc3d.datasets.sgfront import load_split
    from inc3d.errors import InputError, check_input_path, check_output_dir

    from teleop_sim.evaluate.workers import local_pool

    for flag, value, low in (("--rooms", args.rooms, 0), ("--seed", args.seed, 0), ("--workers", args.workers, 1)):
        if value < low:
            raise InputError(f"{flag} must be >= {low}, got {value}")
    check_input_path(args.data, "--data directory", kind="dir")
    assets_dir = Path(args.data) / "assets"
    check_input_path(assets_dir, "asset database directory (--data DIR/assets)", kind="dir")
    out = check_output_dir(args.out, "--out directory", create=False)
    cfg = perception_config()
    source = {"producer": "teleop-sim perceive", "perception_config": cfg.to_dict(), "seed": int(args.seed),
              "data": str(Path(args.data).resolve())}
    if (out / "manifest.json").is_file():
        man = read_manifest(out)
        old = man.get("source", {})
        if man["perception"] != PERCEPTION_MODE or old.get("perception_config") != source["perception_config"] \
                or old.get("seed") != source["seed"]:
            raise InputError(f"{out} already holds perceived sequences made with another perception configuration "
                             f"or seed (manifest seed {old.get('seed')!r}, asked {args.seed}); give another --out")
    else:
        write_manifest(out, PERCEPTION_MODE, source)
    assets = AssetDatabase.load(assets_dir)
    scenes = load_split(args.data, args.category, args.split, assets=assets)
    if args.rooms:
        scenes = scenes[:args.rooms]
    path = split_file(out, args.category, args.split)
    done = done_scene_ids(path)
    todo = [s for s in scenes if s.scene_id not in done]
    print(f"perceive: {len(scenes)} {args.category} {args.split} rooms, {len(done & {s.scene_id for s in scenes})} "
          f"already in {path}, {len(todo)} to do with {args.workers} worker(s)", flush=True)
    start, n_ok, problems = time.perf_counter(), 0, []
    if todo:
        try:
            with open(path, "a", encoding="utf-8") as fh, local_pool(args.workers) as pool:
                jobs = pool.map(_perceive_job, [(s, args.seed, str(assets_dir)) for s in todo], chunksize=4)
                for k, (scene_id, line, problem) in enumerate(jobs, 1):
                    if line is not None:
                        fh.write(line + "\n")
                        fh.flush()
                        n_ok += 1
                    if problem:
                        problems.append(problem)
                        print(f"perceive: skipped {problem}", file=sys.stderr, flush=True)
                    if not args.quiet and (k % 100 == 0 or k == len(todo)):
                        el = time.perf_counter() - start
                        print(f"perceive: {k}/{len(todo)} rooms, {el:.0f} s ({el / k:.2f} s per room)", flush=True)
        except KeyboardInterrupt as e:  # SIGINT, or SIGTERM while the workers run (local_pool ends them)
            import signal

            signum = getattr(e, "signum", signal.SIGINT)
            print(f"teleop-sim perceive: interrupted by {signal.Signals(signum).name} after {n_ok} new rooms; every "
                  f"finished room is kept in {path}, run the same command again to resume", file=sys.stderr)
            return 128 + signum
    print(f"perceive: wrote {n_ok} rooms to {path}" + (f", skipped {len(problems)}" if problems else "")
          + f" in {time.perf_counter() - start:.1f} s")
    return 0


def register(subparsers) -> None:
    from teleop_sim.world.categories import CATEGORIES, SPLITS

    p = subparsers.add_parser("perceive", help="record the rendered robot's updates in training rooms (for training)",
                              description=__doc__.split("\n\n")[1])
    p.add_argument("--data", required=True, help="SG-FRONT-layout dataset directory (teleop-sim world), with assets/")
    p.add_argument("--category", default="bedroom", choices=[c for c in CATEGORIES if c != "all"],
                   help="room category (default: bedroom)")
    p.add_argument("--split", default="train", choices=SPLITS, help="split (default: train)")
    p.add_argument("--rooms", type=int, default=0, help="at most this many rooms of the split (0: all)")
    p.add_argument("--seed", type=int, default=0, help="perception seed base (default: 0)")
    p.add_argument("--workers", type=int, default=1, help="processes (default: 1)")
    p.add_argument("--out", required=True, help="output directory (manifest.json, {category}_{split}.jsonl)")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=run_perceive)
