"""Per-update compute time of Incremental3D, Baseline 1 and Baseline 2 on one CPU thread.

Prints, for each method, the median and 95th percentile of the time of one ``apply(update)``:

- on room-scale updates (the test rooms of ``--data``, or fake rooms of 5-12 objects without it);
- on synthetic scenes of 10, 100 and 1,000 objects (:func:`inc3d.datasets.fake.fake_scene`,
  cut into updates by :func:`inc3d.datasets.sequences.build_sequence`);

and the ratio of the 1,000-object to the 10-object median (Incremental3D should stay < 1.5x,
Baseline 1 grows with the scene). Timings use ``time.perf_counter`` around ``apply`` only.

With ``--accuracy`` it also evaluates every method (and passthrough) on the test split of
``--data``: E_pos / E_size (cm), E_ang (deg) and retrieval accuracy, inputs perturbed with the
default robot noise (seed ``--seed``).

    python benchmarks/bench_methods.py --checkpoints teleop_sim/data/checkpoints/oracle --category bedroom --data data/world
    python benchmarks/bench_methods.py --accuracy --data data/world --categories bedroom,livingroom,diningroom

Without a checkpoint a method is timed with random weights (the time does not depend on them) and
the line says so. This is a benchmark, not a test.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's inc3d, not an installed one

from inc3d.datasets.fake import fake_scene, fake_scenes  # noqa: E402
from inc3d.datasets.sequences import build_sequence  # noqa: E402
from inc3d.methods import FullRegenerationGenerator, IncrementalGenerator, make_method, method_spec  # noqa: E402
from inc3d.methods.base import checkpoint_path  # noqa: E402
from inc3d.nn import ModelConfig, NormStats, SceneGraphNet  # noqa: E402
from inc3d.vocab import DEFAULT_VOCABULARY  # noqa: E402

TIMED = ("incremental3d", "baseline1", "baseline2")


def _generator(name: str, checkpoints: str, category: str, feature_dim: int):
    if checkpoint_path(checkpoints, name, category).is_file():
        return make_method(name, checkpoint_dir=checkpoints, category=category), "trained"
    torch.manual_seed(0)
    net = SceneGraphNet(ModelConfig(context=method_spec(name).context), DEFAULT_VOCABULARY, feature_dim,
                        NormStats.identity(feature_dim))
    cls = FullRegenerationGenerator if method_spec(name).regime == "full" else IncrementalGenerator
    return cls(net, None, name=name), "random weights"


def time_updates(gen, sequences) -> np.ndarray:
    """Seconds per ``apply`` over all updates of all sequences."""
    out = []
    for seq in sequences:
        gen.reset()
        for u in seq:
            t = time.perf_counter()
            gen.apply(u)
            out.append(time.perf_counter() - t)
    return np.asarray(out)


def timing(args) -> None:
    torch.set_num_threads(1)
    feature_dim = 74
    if args.data:
        from inc3d.assets import AssetDatabase
        from inc3d.datasets.sgfront import load_split

        assets = AssetDatabase.load(Path(args.data) / "assets")
        feature_dim = assets.feature_dim
        rooms = load_split(args.data, args.category, "test", assets)[: args.rooms]
    else:
        rooms = fake_scenes(args.rooms, 0, (5, 12), feature_dim=feature_dim)
    workloads = {"rooms": [build_sequence(s) for s in rooms]}
    for n in (10, 100, 1000):
        workloads[f"{n} objects"] = [build_sequence(fake_scene(n, n, feature_dim))]
    print(f"per-update time, one CPU thread (torch {torch.__version__}), category {args.category}")
    print(f"{'method':<16}{'workload':<14}{'updates':>8}{'objects/upd':>12}{'median ms':>11}{'p95 ms':>9}"
          f"{'upd/s':>9}")
    medians: dict[tuple[str, str], float] = {}
    for name in TIMED:
        gen, how = _generator(name, args.checkpoints, args.category, feature_dim)
        time_updates(gen, workloads["rooms"][:2])  # warm-up
        for wl, seqs in workloads.items():
            if name == "baseline1" and wl == "1000 objects" and args.quick:
                continue
            t = time_updates(gen, seqs)
            per = np.mean([len(u.new_objects) for s in seqs for u in s])
            med = float(np.median(t))
            medians[(name, wl)] = med
            print(f"{name:<16}{wl:<14}{len(t):>8}{per:>12.1f}{1e3 * med:>11.3f}{1e3 * np.percentile(t, 95):>9.3f}"
                  f"{1 / med:>9.0f}" + ("" if how == "trained" else f"   ({how})"))
    for name in ("incremental3d", "baseline1", "baseline2"):
        if (name, "1000 objects") in medians:
            print(f"ratio median 1000/10 objects, {name}: "
                  f"{medians[(name, '1000 objects')] / medians[(name, '10 objects')]:.2f}x")


def accuracy(args) -> None:
    from inc3d.assets import AssetDatabase
    from inc3d.datasets.sgfront import load_split
    from inc3d.train.augment import InputNoiseConfig, perturb_sequence
    from inc3d.train.evaluate import evaluate_generator

    torch.set_num_threads(1)
    assets = AssetDatabase.load(Path(args.data) / "assets")
    methods = ("passthrough", "incremental3d", "incremental3d_nocurriculum", "baseline1", "baseline2")
    print(f"{'category':<12}{'method':<28}{'objects':>8}{'E_pos cm':>10}{'E_size cm':>10}{'E_ang deg':>10}"
          f"{'retrieval':>10}")
    for cat in args.categories.split(","):
        test = load_split(args.data, cat, args.split, assets)
        rng = np.random.default_rng(args.seed)
        inputs = [perturb_sequence(build_sequence(s), InputNoiseConfig(), int(rng.integers(2**31))) for s in test]
        for m in methods:
            try:
                gen = make_method(m, checkpoint_dir=args.checkpoints, category=cat, assets=assets)
            except ValueError as exc:
                print(f"{cat:<12}{m:<28} skipped: {exc}")
                continue
            r = evaluate_generator(gen, m, test, inputs)
            print(f"{cat:<12}{m:<28}{r.objects:>8}{r.pos_cm:>10.2f}{r.size_cm:>10.2f}{r.ang_deg:>10.2f}"
                  f"{r.retrieval:>10.3f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoints", default=None, help="checkpoint directory (default: the packaged oracle set)")
    p.add_argument("--category", default="bedroom", help="checkpoint category for the timing")
    p.add_argument("--data", default="", help="world directory (test rooms, assets)")
    p.add_argument("--rooms", type=int, default=30, help="rooms to time")
    p.add_argument("--quick", action="store_true", help="skip Baseline 1 on 1,000 objects")
    p.add_argument("--accuracy", action="store_true", help="evaluate accuracy instead of timing")
    p.add_argument("--categories", default="bedroom,livingroom,diningroom")
    p.add_argument("--split", default="test")
    p.add_argument("--seed", type=int, default=1234, help="seed of the test input noise")
    args = p.parse_args(argv)
    if args.checkpoints is None:
        from teleop_sim.resources import checkpoint_dir
        args.checkpoints = str(checkpoint_dir())
    if args.accuracy:
        if not args.data:
            p.error("--accuracy needs --data")
        accuracy(args)
    else:
        timing(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
