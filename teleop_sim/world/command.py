"""``teleop-sim world`` (make a procedural SG-FRONT-style dataset) and ``teleop-sim world-stats``.

``teleop-sim world --category bedroom --rooms 50 --seed 0 --out DIR [--draw N]`` writes::

    DIR/assets/                                   the asset database (index.json, meshes/*.ply)
    DIR/relationships_{category}_{split}.json     SG-FRONT layout, for split in train, val, test
    DIR/obj_boxes_{category}_{split}.json
    DIR/world_{category}.json                     manifest: format, version, config, room counts
    DIR/draw/{scene_id}.png                       with --draw N: the first N train rooms, numbered
                                                  by insertion step

Split sizes (documented choice): ``--rooms`` is the number of **train** rooms; val and test get
``round(fraction * rooms)`` rooms each (``--val-fraction`` and ``--test-fraction``, default 0.2,
at least 1 room when the fraction is positive). The same arguments give the same bytes.

``teleop-sim world-stats DIR [--out FILE]`` prints (or writes) the REAL_STATS-style table
(:mod:`teleop_sim.world.stats`) of every split found in DIR.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from teleop_sim.world.categories import CATEGORIES, SPLITS

if TYPE_CHECKING:  # the command line imports this module: trimesh only where rooms are made
    from inc3d.assets import AssetDatabase

MANIFEST_FORMAT = "teleop-sim-world"
MANIFEST_VERSION = 1


@dataclass(frozen=True)
class WorldConfig:
    """What ``teleop-sim world`` makes."""

    out: str  # output directory
    category: str = "bedroom"  # room category: bedroom, livingroom, diningroom or all
    rooms: int = 50  # number of train rooms
    seed: int = 0  # dataset seed (rooms); the splits are disjoint for one seed
    asset_seed: int = 0  # seed of the procedural asset library
    assets_per_class: int = 10  # assets built per class
    val_fraction: float = 0.2  # val rooms = round(val_fraction * rooms), at least 1 if > 0
    test_fraction: float = 0.2  # test rooms = round(test_fraction * rooms), at least 1 if > 0
    draw: int = 0  # draw the first N train rooms to out/draw/

    def __post_init__(self):
        if self.category not in CATEGORIES:
            raise ValueError(f"unknown room category {self.category!r}; expected one of: {', '.join(CATEGORIES)}")
        if not isinstance(self.out, str):
            raise ValueError(f"out must be a directory path (a string), got {self.out!r}")
        for name, low in (("rooms", 0), ("seed", 0), ("asset_seed", 0), ("draw", 0), ("assets_per_class", 1)):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
        for name in ("val_fraction", "test_fraction"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 10:  # NaN fails the range
                raise ValueError(f"{name} must be a finite number in [0, 10], got {v!r}")

    def split_sizes(self) -> dict[str, int]:
        """Rooms per split: train = rooms, val/test from their fractions."""
        def frac(f: float) -> int:
            return 0 if f == 0 or self.rooms == 0 else max(1, int(round(f * self.rooms)))
        return {"train": int(self.rooms), "val": frac(self.val_fraction), "test": frac(self.test_fraction)}


def run_world(config: WorldConfig, assets: AssetDatabase | None = None, log=print) -> dict:
    """Make the dataset described by ``config``.

    Args:
        config: what to make.
        assets: a ready asset database (default: ``build_asset_database(config.asset_seed)``).
        log: where progress lines go (``print``; pass ``lambda *a: None`` for silence).

    Returns:
        summary dict: paths written, rooms per split, generation time per room (ms).
    """
    from inc3d.datasets.sgfront import write_sgfront
    from teleop_sim.world.rooms import generate_split

    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    if assets is None:
        from teleop_sim.world.asset_library import build_asset_database

        assets = build_asset_database(config.asset_seed, per_class=config.assets_per_class)
    assets.save(out / "assets")
    sizes = config.split_sizes()
    written, gen_s, n_rooms, train = [], 0.0, 0, []
    for split in SPLITS:
        t0 = time.perf_counter()
        scenes = generate_split(config.category, split, sizes[split], config.seed, assets)
        gen_s += time.perf_counter() - t0
        n_rooms += len(scenes)
        rel, box = write_sgfront(scenes, out, config.category, split)
        written += [str(rel), str(box)]
        if split == "train":
            train = scenes
        log(f"{split}: {len(scenes)} {config.category} rooms -> {rel.name}, {box.name}")
    if config.draw:
        from teleop_sim.world.draw import draw_room, insertion_order

        for scene in train[: int(config.draw)]:
            written.append(str(draw_room(scene, out / "draw" / f"{scene.scene_id}.png", insertion_order(scene))))
        log(f"drew {min(int(config.draw), len(train))} rooms to {out / 'draw'}")
    manifest = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION, "config": asdict(config) | {"out": None},
                "splits": sizes, "assets": len(assets)}
    manifest_path = out / f"world_{config.category}.json"  # one per category: categories may share DIR
    tmp = manifest_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True))
    os.replace(tmp, manifest_path)
    ms = 1000 * gen_s / max(n_rooms, 1)
    log(f"{n_rooms} rooms in {gen_s:.2f} s ({ms:.1f} ms per room); assets in {out / 'assets'}")
    return {"paths": written, "splits": sizes, "ms_per_room": ms}


_REL = re.compile(r"^relationships_(?P<type>.+)_(?P<split>train|val|test|trainval)\.json$")


def world_stats(directory: str | os.PathLike) -> str:
    """The REAL_STATS-style markdown of every ``relationships_{type}_{split}.json`` in ``directory``."""
    from inc3d.datasets.sgfront import load_split

    from teleop_sim.world.stats import format_stats, room_stats

    directory = Path(directory)
    scenes, found = [], []
    for p in sorted(directory.glob("relationships_*.json")):
        m = _REL.match(p.name)
        if m:
            found.append(p.name)
            scenes += load_split(directory, m["type"], m["split"])
    if not scenes:
        raise FileNotFoundError(f"no relationships_<type>_<split>.json with rooms in {directory}")
    return format_stats(room_stats(scenes), title=f"Figures of {len(scenes)} rooms in {directory.name} "
                                                  f"({', '.join(found)})")


def _cmd_world(args: argparse.Namespace) -> int:
    from inc3d.errors import bad_input, check_output_dir

    with bad_input():
        config = WorldConfig(out=args.out, category=args.category, rooms=args.rooms, seed=args.seed,
                             asset_seed=args.asset_seed, assets_per_class=args.assets_per_class,
                             val_fraction=args.val_fraction, test_fraction=args.test_fraction, draw=args.draw)
    check_output_dir(config.out)
    run_world(config)
    return 0


def _cmd_stats(args: argparse.Namespace) -> int:
    from inc3d.errors import InputError, check_input_path

    check_input_path(args.dir, "dataset directory", kind="dir")
    if args.out and Path(args.out).is_dir():
        raise InputError(f"--out {args.out} is a directory, expected a file to write the markdown to")
    text = world_stats(args.dir)
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text)
    return 0


def register(subparsers) -> None:
    """Add ``world`` and ``world-stats`` to the ``teleop-sim`` command line."""
    d = WorldConfig(out="")
    p = subparsers.add_parser("world", help="make a procedural SG-FRONT-style dataset (rooms, assets, splits)",
                              description=__doc__.split("\n\n")[1], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--category", default=d.category, choices=CATEGORIES, help="room category")
    p.add_argument("--rooms", type=int, default=d.rooms, help="number of train rooms (val/test: fractions of it)")
    p.add_argument("--seed", type=int, default=d.seed, help="dataset seed")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--asset-seed", type=int, default=d.asset_seed, help="seed of the asset library")
    p.add_argument("--assets-per-class", type=int, default=d.assets_per_class, help="assets built per class")
    p.add_argument("--val-fraction", type=float, default=d.val_fraction, help="val rooms as a fraction of --rooms")
    p.add_argument("--test-fraction", type=float, default=d.test_fraction, help="test rooms as a fraction of --rooms")
    p.add_argument("--draw", type=int, default=0, metavar="N", help="draw the first N train rooms to OUT/draw/")
    p.set_defaults(func=_cmd_world)
    s = subparsers.add_parser("world-stats", help="REAL_STATS-style figures of a dataset directory")
    s.add_argument("dir", help="directory with relationships_<type>_<split>.json files")
    s.add_argument("--out", default=None, help="write the markdown here instead of printing it")
    s.set_defaults(func=_cmd_stats)
