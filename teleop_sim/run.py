"""``teleop-sim run``: the whole default job in one command, on a fresh machine.

Stages (each resumable: existing logs and finished evaluation units are kept):

1. **world**: the procedural asset library (``asset_seed``) saved to ``WORK/assets``, and the test
   rooms of each category (``generate_split(category, "test", n, seed)``).
2. **record**: one session per room, perceived by the robot of ``perception`` (``rendered``: the
   rendered RGB-D pipeline of :mod:`teleop_sim.perception`, default; ``oracle``: true boxes plus
   noise), over the default link (``link``, a Verizon LTE uplink trace),
   plus ``sessions_per_other_link`` rooms per category over each of ``other_links`` (for the link
   table), and the same rooms in stress mode (``stress_rate_hz`` updates per second) on the default
   link, into ``WORK/logs`` (parallel processes; file names end in ``__rendered`` or ``__oracle``,
   so the two modes never resume each other's logs).
3. **evaluate**: every method of ``methods`` on the default-link logs; ``other_link_methods`` on
   the other links' logs; every method on the stress logs; the noise sweep (every Appendix A.2 kind at every ``noise_rates`` rate)
   of ``noise_method`` on the first ``noise_sessions`` rooms per category; into ``WORK/results``.
   **graph_use**: the graph ablations of :mod:`teleop_sim.evaluate.graph_use` (edges / context
   removed at test time, identical siblings apart) on the first ``graph_use_sessions`` default-link
   rooms per category (no meshes sampled: ~0.15 s per session for the four learned methods).
   Trained methods use the checkpoint set of ``perception`` (the ``rendered`` set for the rendered
   robot, the ``oracle`` set for the oracle one; :mod:`teleop_sim.evaluate.checkpoint_sets`) unless
   ``checkpoint_dir`` names one, whose checkpoints must then be trained for ``perception`` (unless
   ``allow_perception_mismatch``). A trained method whose checkpoint (``{method}-{category}.pt`` or
   ``{method}-all.pt``) is missing, or whose set is not installed, is skipped with a message, and
   the report says so.
4. **report**: ``REPORTS/NAME/README.md`` (``reports/default`` by default), Tables 1-5 on the
   default link, the link table over all links.

``--quick`` is a tiny version (one category, two rooms, one extra link, two noise rates, fewer
surface points) that the tests run. ``run.json`` in the results directory keeps the job's config
and the wall time of each stage; the report prints them.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from inc3d.noise import NOISE_TYPES, PAPER_NOISE_RATES, NoiseConfig
from teleop_sim.resources import CHECKPOINT_SETS, checkpoint_dir, checkpoint_set_for

#: Links the job can record over, by name. LTE/3G: mahimahi uplink traces plus a base one-way
#: delay; wifi: a netem-like 20 Mbit/s link with 1 % packet loss and a reliable transport;
#: wifi-lossy: the same with 5 % packet loss and no retransmission (lost updates lose objects).
LINKS: dict[str, dict] = {
    "ideal": {"model": "ideal"},
    "verizon-lte-up": {"model": "trace", "trace": "verizon-lte-up", "delay_ms": 20.0},
    "tmobile-lte-up": {"model": "trace", "trace": "tmobile-lte-up", "delay_ms": 20.0},
    "tmobile-umts-up": {"model": "trace", "trace": "tmobile-umts-up", "delay_ms": 50.0},
    "wifi": {"model": "netem", "rate_mbps": 20.0, "delay_ms": 2.0, "jitter_ms": 1.0, "loss": "bernoulli",
             "loss_rate": 0.01, "transport": "reliable"},
    "wifi-lossy": {"model": "netem", "rate_mbps": 20.0, "delay_ms": 2.0, "jitter_ms": 1.0, "loss": "bernoulli",
                   "loss_rate": 0.05, "transport": "unreliable"},
}
DEFAULT_METHODS = ("incremental3d", "incremental3d_nocurriculum", "baseline1", "baseline2", "passthrough")


@dataclass
class RunConfig:
    """The default job.

    Attributes:
        categories: room categories recorded and evaluated.
        sessions_per_category: rooms per category over the default link.
        link: the default link (a key of :data:`LINKS`).
        other_links: extra links for the link table.
        sessions_per_other_link: rooms per category recorded over each extra link.
        methods: methods evaluated on the default link.
        other_link_methods: methods evaluated on the extra links.
        stress_rate_hz: robot stress mode (one update every 1/rate s) on the default link for
            ``sessions_per_other_link`` rooms per category, evaluated with every method; 0 = none.
        noise_method: the method of the noise sweep (Table 5).
        noise_sessions: rooms per category in the noise sweep.
        noise_rates: rates of every noise kind.
        n_points: surface points per object (CD, F-score).
        graph_use_sessions: default-link rooms per category replayed with the graph ablations
            (``teleop-sim graph-use``; 0 = none).
        seed: rooms, sessions and noise seed.
        asset_seed: procedural asset library seed.
        work_dir: logs, assets and results go here.
        reports_root / report_name: the report goes to ``reports_root/report_name``.
        checkpoint_dir: trained methods' checkpoints; None (default): the set of ``perception``
            (:func:`checkpoint_dir_for`).
        allow_perception_mismatch: evaluate with a ``checkpoint_dir`` whose checkpoints were trained
            for the other robot (else refused).
        workers: local worker processes (None: one per CPU).
        timing_workers: worker processes of the default-link sweep whose compute times fill Table 1.
        foxglove: write ``WORK/results/foxglove/<session>__<method>.mcap`` for the first room of
            each category.
        perception: ``rendered`` (default) or ``oracle``: which robot records the sessions.
        quick: marks the tiny variant (recorded in run.json).
    """

    categories: tuple[str, ...] = ("bedroom", "livingroom", "diningroom")  # room categories
    sessions_per_category: int = 60  # rooms per category over the default link (60: ~3-4 min with the rendered robot on 2 cores)
    link: str = "verizon-lte-up"  # default link
    other_links: tuple[str, ...] = ("tmobile-lte-up", "tmobile-umts-up", "wifi", "wifi-lossy")  # link table
    sessions_per_other_link: int = 4  # rooms per category over each extra link
    methods: tuple[str, ...] = DEFAULT_METHODS  # methods on the default link
    other_link_methods: tuple[str, ...] = ("incremental3d", "passthrough")  # methods on the extra links
    stress_rate_hz: float = 100.0  # > 0: also record sessions_per_other_link rooms at this fixed send rate
    noise_method: str = "incremental3d"  # method of the noise sweep
    noise_sessions: int = 30  # rooms per category in the noise sweep
    noise_rates: tuple[float, ...] = PAPER_NOISE_RATES  # rates of each noise kind
    n_points: int = 1000  # surface points per object
    graph_use_sessions: int = 60  # rooms per category with the graph ablations (cheap: no meshes)
    seed: int = 0  # rooms / sessions / noise seed
    asset_seed: int = 0  # procedural asset library seed
    work_dir: str = "out/run"  # logs, assets, results
    reports_root: str = "reports"  # parent of reports
    report_name: str = "default"  # report directory name
    checkpoint_dir: str | None = None  # trained methods; None: the checkpoint set of `perception`
    workers: int | None = None  # local processes (None = CPU count)
    timing_workers: int = 1  # processes for the default-link sweep that Table 1 times (1 = no self-contention)
    foxglove: bool = True  # Foxglove MCAP of the first room of each category, every method
    perception: str = "rendered"  # the robot: rendered (Algorithm 2 on rendered RGB-D) or oracle (true boxes + noise)
    quick: bool = False  # the tiny variant
    allow_perception_mismatch: bool = False  # checkpoint_dir trained for the other robot: evaluate anyway

    def __post_init__(self):
        from teleop_sim.world.rooms import CATEGORIES
        for c in self.categories:
            if c not in CATEGORIES:
                raise ValueError(f"unknown category {c!r}; expected one of: {', '.join(CATEGORIES)}")
        for name in (self.link, *self.other_links):
            if name not in LINKS:
                raise ValueError(f"unknown link {name!r}; expected one of: {', '.join(LINKS)}")
        for k in ("sessions_per_category", "sessions_per_other_link", "noise_sessions", "n_points",
                  "graph_use_sessions"):
            v = getattr(self, k)
            if not isinstance(v, int) or v < (1 if k in ("sessions_per_category", "n_points") else 0):
                raise ValueError(f"{k} must be an integer >= {1 if k in ('sessions_per_category', 'n_points') else 0}, "
                                 f"got {v!r}")
        if self.noise_sessions > self.sessions_per_category:
            raise ValueError(f"noise_sessions ({self.noise_sessions}) must be <= sessions_per_category "
                             f"({self.sessions_per_category})")
        if not self.stress_rate_hz >= 0:
            raise ValueError(f"stress_rate_hz must be >= 0, got {self.stress_rate_hz}")
        for k in ("seed", "asset_seed", "timing_workers"):
            v = getattr(self, k)
            if not isinstance(v, int) or isinstance(v, bool) or v < (1 if k == "timing_workers" else 0):
                raise ValueError(f"{k} must be an integer >= {1 if k == 'timing_workers' else 0}, got {v!r}")
        if self.workers is not None and (not isinstance(self.workers, int) or self.workers < 0):
            raise ValueError(f"workers must be None (one per CPU) or an integer >= 0, got {self.workers!r}")
        if not self.methods:
            raise ValueError("methods must name at least one method, got none")
        from teleop_sim.log.topics import PERCEPTION_MODES
        if self.perception not in PERCEPTION_MODES:
            raise ValueError(f"unknown perception {self.perception!r}; expected one of: {', '.join(PERCEPTION_MODES)}")

    @classmethod
    def quick_config(cls, **overrides) -> "RunConfig":
        """The tiny variant the tests run."""
        base = dict(categories=("bedroom",), sessions_per_category=2, other_links=("wifi",),
                    sessions_per_other_link=1, noise_sessions=1, noise_rates=(0.1, 0.3), n_points=200,
                    work_dir="out/run-quick", report_name="quick", quick=True)
        base.update(overrides)
        return cls(**base)


# -- recording in worker processes -----------------------------------------------------------------
_ASSETS = {}


def _record_one(args) -> str:
    scene, path, link_name, seed, assets_dir, stress_hz, perception = args
    import warnings

    from inc3d.assets import AssetDatabase
    from teleop_sim.link import LinkConfig
    from teleop_sim.record import SessionConfig, record_session
    from teleop_sim.robot import RobotConfig
    if assets_dir not in _ASSETS:
        _ASSETS[assets_dir] = AssetDatabase.load(assets_dir)
    from teleop_sim.record import PerceptionWarning
    cfg = SessionConfig(link=LinkConfig(**LINKS[link_name]), perception_mode=perception,
                        robot=RobotConfig(stress_rate_hz=float(stress_hz)))
    with warnings.catch_warnings():  # kept in each log's perception metadata; the report counts empty sessions
        warnings.simplefilter("ignore", PerceptionWarning)
        record_session(scene, path, cfg, seed=seed, assets=_ASSETS[assets_dir])
    return str(path)


def _session_seed(seed: int, *parts: int) -> int:
    return int(np.random.SeedSequence([int(seed), *map(int, parts)]).generate_state(1, dtype=np.uint32)[0])


def checkpoint_dir_for(config: RunConfig) -> tuple[str, str | None]:
    """(checkpoint directory, set name or None) of a job: ``config.checkpoint_dir`` (a set name
    stands for its directory), else the set of ``config.perception``'s directory (present or not)."""
    from teleop_sim.evaluate.checkpoint_sets import resolve_checkpoints_arg
    from teleop_sim.resources import checkpoint_set_of_dir

    if config.checkpoint_dir is not None:
        d = os.path.abspath(resolve_checkpoints_arg(config.checkpoint_dir))
        return d, checkpoint_set_of_dir(d)
    name = checkpoint_set_for(config.perception)
    return os.path.abspath(checkpoint_dir(name)), name


def available_methods(methods, categories, checkpoint_dir, perception: str | None = None,
                      allow_mismatch: bool = True, set_name: str | None = None) -> tuple[list[str], dict[str, str]]:
    """Methods that can run for every category, and why the others cannot.

    With ``perception`` and not ``allow_mismatch``, a checkpoint trained for the other robot raises
    ValueError (:func:`teleop_sim.evaluate.checkpoint_sets.perception_mismatch`'s message).
    """
    from inc3d.methods import METHODS, checkpoint_path
    from inc3d.methods.incremental3d import resolve_checkpoint
    ok, skipped = [], {}
    for m in methods:
        if m not in METHODS:
            skipped[m] = f"unknown method (known: {', '.join(METHODS)})"
            continue
        if getattr(METHODS[m], "trainable", False):
            if not Path(checkpoint_dir).is_dir():
                skipped[m] = (f"no checkpoint set {set_name!r} installed (no directory {checkpoint_dir}); train it "
                              f"(docs/model.md) or pass --checkpoints" if set_name else
                              f"no checkpoint directory {checkpoint_dir}")
                continue
            missing = [c for c in categories if not checkpoint_path(checkpoint_dir, m, c).is_file()
                       and not checkpoint_path(checkpoint_dir, m, "all").is_file()]
            if missing:
                skipped[m] = (f"no checkpoint {checkpoint_path(checkpoint_dir, m, missing[0])} "
                              f"(nor {m}-all.pt); train it with `inc3d train`")
                continue
            if perception is not None and not allow_mismatch:
                from teleop_sim.evaluate.checkpoint_sets import CheckpointChoice, perception_mismatch
                choice = CheckpointChoice(str(checkpoint_dir), set_name, perception, True)
                for c in categories:
                    why = perception_mismatch(resolve_checkpoint(checkpoint_dir, m, c)[0], choice, "",
                                              f"every session of this job (--perception {perception})")
                    if why:
                        raise ValueError(why)
        ok.append(m)
    return ok, skipped


def run_job(config: RunConfig, progress: bool = True) -> dict:
    """Run the whole job; returns the run record (also written to ``WORK/results/run.json``)."""
    from teleop_sim.evaluate import EvalConfig, SweepConfig, run_sweep
    from teleop_sim.report import build_report
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_split

    t_start = time.perf_counter()
    stages: dict[str, float] = {}
    work = Path(config.work_dir)
    logs, results, assets_dir = work / "logs", work / "results", work / "assets"
    logs.mkdir(parents=True, exist_ok=True)
    say = (lambda *a: print(*a, file=sys.stderr, flush=True)) if progress else (lambda *a: None)
    # the checkpoints first: a set of the other robot is refused before anything is recorded
    ckpt_dir, ckpt_set = checkpoint_dir_for(config)
    methods, skipped = available_methods(config.methods, config.categories, ckpt_dir, config.perception,
                                         config.allow_perception_mismatch, ckpt_set)
    say(f"[run] checkpoints: {f'set {ckpt_set!r}' if ckpt_set else 'directory'} ({ckpt_dir}) for the "
        f"{config.perception} robot's sessions")

    t = time.perf_counter()
    if (assets_dir / "index.json").is_file():
        from inc3d.assets import AssetDatabase
        assets = AssetDatabase.load(assets_dir)
    else:
        assets = build_asset_database(seed=config.asset_seed)
        assets.save(assets_dir)
    rooms = {c: generate_split(c, "test", config.sessions_per_category, config.seed, assets)
             for c in config.categories}
    stages["world"] = time.perf_counter() - t
    say(f"[run] world: {len(assets)} assets, {sum(map(len, rooms.values()))} rooms ({stages['world']:.1f} s)")

    t = time.perf_counter()
    jobs, main_logs, other_logs, noise_logs, stress_logs, fox_logs, graph_logs = [], [], [], [], [], [], []
    for ci, c in enumerate(config.categories):
        for i, scene in enumerate(rooms[c]):
            mode = config.perception
            path = logs / f"{scene.scene_id}__{config.link}__{mode}.mcap"
            main_logs.append(str(path))
            if i == 0:
                fox_logs.append(str(path))
            if i < config.noise_sessions:
                noise_logs.append(str(path))
            if i < config.graph_use_sessions:
                graph_logs.append(str(path))
            jobs.append((scene, path, config.link, _session_seed(config.seed, ci, i, 0), str(assets_dir), 0.0, mode))
            if i < config.sessions_per_other_link:
                for li, link in enumerate(config.other_links, start=1):
                    p = logs / f"{scene.scene_id}__{link}__{mode}.mcap"
                    other_logs.append(str(p))
                    jobs.append((scene, p, link, _session_seed(config.seed, ci, i, li), str(assets_dir), 0.0, mode))
                if config.stress_rate_hz > 0:
                    p = logs / f"{scene.scene_id}__{config.link}__stress{config.stress_rate_hz:g}hz__{mode}.mcap"
                    stress_logs.append(str(p))
                    jobs.append((scene, p, config.link, _session_seed(config.seed, ci, i, 99), str(assets_dir),
                                 config.stress_rate_hz, mode))
    todo = [j for j in jobs if not Path(j[1]).is_file()]
    n_workers = min(config.workers or os.cpu_count() or 1, max(len(todo), 1))
    if n_workers <= 1 or len(todo) <= 1:
        for j in todo:
            _record_one(j)
    else:
        from teleop_sim.evaluate.workers import local_pool
        with local_pool(n_workers) as pool:  # interrupted: no recording process outlives the job
            list(pool.map(_record_one, todo))
    stages["record"] = time.perf_counter() - t
    say(f"[run] record: {len(todo)} new sessions of {len(jobs)} ({stages['record']:.1f} s)")

    for m, why in skipped.items():
        say(f"[run] skipping method {m}: {why}")
    if not methods:
        raise RuntimeError("no method can run: " + "; ".join(f"{m}: {w}" for m, w in skipped.items()))
    ev = EvalConfig(n_points=config.n_points, seed=config.seed)
    common = dict(out_dir=results, eval=ev, assets_dir=str(assets_dir),
                  checkpoint_dir=None if config.checkpoint_dir is None else ckpt_dir, workers=config.workers,
                  allow_perception_mismatch=config.allow_perception_mismatch)
    t = time.perf_counter()
    # Table 1 timings: the default-link sweep runs on timing_workers processes (1: no contention
    # between our own workers); the first room of each category also gets a Foxglove export.
    timed = {**common, "workers": config.timing_workers}
    fox = fox_logs
    failed = dict(run_sweep(SweepConfig(fox, methods, foxglove=config.foxglove, **timed)).failed)
    failed.update(run_sweep(SweepConfig(main_logs, methods, **timed)).failed)
    stages["evaluate"] = time.perf_counter() - t
    say(f"[run] evaluate: {len(main_logs)} sessions x {len(methods)} methods ({stages['evaluate']:.1f} s)")

    t = time.perf_counter()
    other_methods = [m for m in config.other_link_methods if m in methods]
    if other_logs and other_methods:
        failed.update(run_sweep(SweepConfig(other_logs, other_methods, **common)).failed)
    if stress_logs:  # timed like Table 1: the queueing depends on the compute times
        failed.update(run_sweep(SweepConfig(stress_logs, methods, **timed)).failed)
    stages["evaluate_links"] = time.perf_counter() - t
    say(f"[run] other links: {len(other_logs)} sessions x {len(other_methods)} methods, stress "
        f"{len(stress_logs)} sessions x {len(methods)} methods ({stages['evaluate_links']:.1f} s)")

    t = time.perf_counter()
    noise_method = config.noise_method if config.noise_method in methods else methods[0]
    if noise_logs and config.noise_rates:
        grid = [NoiseConfig(k, r, config.seed) for k in NOISE_TYPES for r in config.noise_rates]
        failed.update(run_sweep(SweepConfig(noise_logs, [noise_method], noises=grid, **common)).failed)
    stages["noise_sweep"] = time.perf_counter() - t
    say(f"[run] noise sweep: {len(noise_logs)} sessions x {len(NOISE_TYPES) * len(config.noise_rates)} settings "
        f"({stages['noise_sweep']:.1f} s)")

    t = time.perf_counter()
    if graph_logs:
        from inc3d.methods.ablation import learned_methods
        from teleop_sim.evaluate.graph_use import run_graph_use
        learned = [m for m in methods if m in learned_methods()]
        run_graph_use(graph_logs, results, learned, ckpt_dir, str(assets_dir))
    stages["graph_use"] = time.perf_counter() - t
    say(f"[run] graph use: {len(graph_logs)} sessions ({stages['graph_use']:.1f} s)")

    record = {"config": asdict(config), "quick": config.quick, "default_link": config.link,
              "checkpoint_set": ckpt_set, "checkpoint_dir": ckpt_dir,
              "methods": methods, "skipped_methods": skipped, "failed_units": failed, "stages_s": stages,
              "elapsed_s": time.perf_counter() - t_start, "noise_method": noise_method,
              "cpu_count": os.cpu_count()}
    (results / "run.json").write_text(json.dumps(record, indent=1, sort_keys=True))
    t = time.perf_counter()
    readme = build_report(results, config.report_name, config.reports_root, noise_method=noise_method,
                          link=config.link)
    stages["report"] = time.perf_counter() - t
    record["elapsed_s"] = time.perf_counter() - t_start
    record["report"] = str(readme)
    (results / "run.json").write_text(json.dumps(record, indent=1, sort_keys=True))
    from teleop_sim.report.builder import update_job_line
    update_job_line(readme, record)  # the total, report stage included
    say(f"[run] report: {readme} ({stages['report']:.1f} s); total {record['elapsed_s']:.0f} s")
    return record


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="the whole default job: rooms, sessions, playback of every method, report",
                              description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="a tiny version (one category, two rooms; used by the tests)")
    p.add_argument("--work", default=None, help="work directory (default out/run, out/run-quick with --quick)")
    p.add_argument("--reports", default="reports", help="parent directory of the report")
    p.add_argument("--name", default=None, help="report name (default: default, quick with --quick)")
    p.add_argument("--checkpoints", default=None, metavar="DIR|SET",
                   help="checkpoint directory, or a set name (" + ", ".join(CHECKPOINT_SETS) + "); default: "
                        "the set of --perception")
    p.add_argument("--allow-perception-mismatch", action="store_true",
                   help="evaluate with --checkpoints trained for the other robot (e.g. the oracle set on the "
                        "rendered robot's sessions); refused otherwise")
    p.add_argument("--sessions", type=int, default=None, help="rooms per category over the default link")
    p.add_argument("--link", default=None, choices=sorted(LINKS), help="default link")
    p.add_argument("--seed", type=int, default=0, help="rooms / sessions / noise seed")
    p.add_argument("--workers", type=int, default=None, help="local worker processes")
    p.add_argument("--perception", default=None, choices=("rendered", "oracle"),
                   help="the robot: rendered (Algorithm 2 on rendered RGB-D frames) or oracle (true boxes plus "
                        "noise) (default: rendered)")
    p.set_defaults(func=main)


def config_from_args(args) -> RunConfig:
    over = {"reports_root": args.reports, "checkpoint_dir": args.checkpoints,
            "seed": args.seed, "workers": args.workers,
            "allow_perception_mismatch": bool(getattr(args, "allow_perception_mismatch", False))}
    for key, val in (("work_dir", args.work), ("report_name", args.name), ("link", args.link),
                     ("sessions_per_category", args.sessions), ("perception", getattr(args, "perception", None))):
        if val is not None:
            over[key] = val
    if args.sessions is not None:
        over["noise_sessions"] = min(args.sessions, 1 if args.quick else RunConfig.noise_sessions)
    if args.quick:
        return RunConfig.quick_config(**over)
    return RunConfig(**over)


def main(args) -> int:
    from inc3d.errors import check_output_dir

    try:
        config = config_from_args(args)
        for what, path in (("--work directory", config.work_dir), ("--reports directory", config.reports_root)):
            check_output_dir(path, what, create=False)  # before any work starts
        record = run_job(config)
    except (ValueError, RuntimeError) as e:
        print(f"teleop-sim run: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as e:  # SIGINT, or SIGTERM while local workers run (they are ended)
        import signal
        signum = getattr(e, "signum", signal.SIGINT)
        print(f"teleop-sim run: interrupted by {signal.Signals(signum).name}; finished logs and units are kept, "
              f"run the same command again to resume", file=sys.stderr)
        return 128 + signum
    print(f"report: {record['report']} ({record['elapsed_s']:.0f} s)")
    return 1 if record["failed_units"] else 0
