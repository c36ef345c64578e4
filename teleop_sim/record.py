"""``teleop-sim record``: record sessions into MCAP logs (``teleop-sim inspect`` is :mod:`teleop_sim.inspect`).

``teleop-sim record --category bedroom --sessions N --link NAME [link options] --seed S --out logs/``
records N sessions: rooms from ``generate_split(category, "test", N, seed, assets)`` with the
procedural asset library (``--asset-seed``), or, with ``--scenes DIR``, the rooms of the SG-FRONT
files ``DIR/{relationships,obj_boxes}_{category}_{split}.json`` (``--split``, default test). For
SG-FRONT rooms every object gets the asset of its class that best fits its box
(:meth:`inc3d.assets.AssetDatabase.best_fit`, done by :func:`inc3d.datasets.sgfront.load_split`)
unless its asset id is in the database; the database is ``--assets DIR`` when given (the user's
own meshes), else ``DIR/assets`` when present (written by ``teleop-sim world``), else the
procedural library.

Each session is one file ``OUT/{scene name}__{link tag}__s{seed}.mcap`` (:mod:`teleop_sim.log`),
where the scene name is the scene id when it is a plain name, else a sanitised id plus a hash
(:func:`scene_file_name`), so two rooms never share a file.
Session i draws everything from ``SeedSequence([seed, i])``: the same arguments give the same
bytes. ``--perception rendered`` (default) runs the rendered robot of :mod:`teleop_sim.perception`
(Algorithm 2 on rendered RGB-D frames; its options, ``--frame-rate-hz``, ``--drift-xy-m-per-sqrt-m``
..., are generated from :class:`teleop_sim.perception.PerceptionConfig`); ``--perception oracle``
runs today's robot (true boxes plus the noise of :class:`~teleop_sim.robot.PerceptionNoise`,
``--position-sigma-m`` ..., ``--no-noise``). Link and robot options are generated from the fields
of :class:`~teleop_sim.link.LinkConfig` and :class:`~teleop_sim.robot.RobotConfig` (``--delay-ms``,
``--trace`` ...). An option of the other perception mode is refused.

"""

from __future__ import annotations

import argparse
import functools
import inspect as _inspect
import json
import re
import sys
import warnings
from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from inc3d.graph import Scene
from teleop_sim.link import DEFAULT_STREAMS, LinkConfig, StreamSpec, make_link, simulate_streams
from teleop_sim.link.config import MODELS, unused_fields_of
from teleop_sim.link.streams import MeasuredFrames
from teleop_sim.log import topics
from teleop_sim.robot import PerceptionNoise, Robot, RobotConfig

#: Perception modes: ``rendered`` (:mod:`teleop_sim.perception`, Algorithm 2 on rendered RGB-D
#: frames) and ``oracle`` (:class:`teleop_sim.robot.Robot`: true boxes plus Gaussian noise).
PERCEPTION_MODES = topics.PERCEPTION_MODES


class PerceptionWarning(UserWarning):
    """The robot's perception reported something (e.g. nothing was confirmed: an empty session)."""


@dataclass
class SessionConfig:
    """Everything a session depends on besides its room and seed."""

    link: LinkConfig = field(default_factory=LinkConfig)
    perception_mode: str = "rendered"  # rendered (Algorithm 2 on rendered RGB-D) or oracle (true boxes + noise)
    perception: object = None  # teleop_sim.perception.PerceptionConfig for rendered mode; None = its defaults
    noise: PerceptionNoise = field(default_factory=PerceptionNoise)  # the oracle's noise (oracle mode only)
    robot: RobotConfig = field(default_factory=RobotConfig)
    streams: tuple[StreamSpec, ...] = DEFAULT_STREAMS  # comparison streams (empty: none)
    stream_batch_frames: int = 30  # frames per message on the stream channel
    chunk_size: int = 256 * 1024  # MCAP chunk size, bytes
    sequence: object = None  # inc3d.datasets.sequences.SequenceConfig, None = defaults

    def __post_init__(self):
        if self.perception_mode not in PERCEPTION_MODES:
            raise ValueError(f"perception mode must be one of: {', '.join(PERCEPTION_MODES)}; "
                             f"got {self.perception_mode!r}")
        if self.perception is not None and self.perception_mode != "rendered":
            raise ValueError(f"a PerceptionConfig applies to rendered perception only, got perception_mode "
                             f"{self.perception_mode!r}")
        if not isinstance(self.stream_batch_frames, int) or self.stream_batch_frames < 1:
            raise ValueError(f"stream_batch_frames must be an integer >= 1, got {self.stream_batch_frames!r}")
        names = [s.name for s in self.streams]
        if len(set(names)) != len(names):
            raise ValueError(f"stream names must be unique, got {names}")


@dataclass
class SessionResult:
    """What one recorded session contains."""

    path: Path
    scene_id: str
    updates_sent: int
    updates_delivered: int
    payload_bytes: int
    duration_ns: int
    delays_ns: np.ndarray  # (delivered,) int64


def session_seeds(seed: int) -> dict[str, int]:
    """The independent seeds a session draws from (perception, link)."""
    s = np.random.SeedSequence(int(seed)).generate_state(2, dtype=np.uint32)
    return {"perception": int(s[0]), "link": int(s[1])}


@functools.lru_cache(maxsize=1)
def _versions() -> dict:
    import importlib.metadata as md

    import inc3d
    import teleop_sim
    from teleop_sim.log import topics

    try:
        mcap_version = md.version("mcap")
    except md.PackageNotFoundError:  # pragma: no cover
        mcap_version = "unknown"
    return {"teleop_sim": teleop_sim.__version__, "inc3d": inc3d.__version__, "mcap": mcap_version,
            "log_format": topics.FORMAT_VERSION}


def link_tag(config: LinkConfig) -> str:
    """Short file-name tag of a link (model, or the trace name)."""
    tag = config.model if config.model != "trace" else Path(config.trace).name
    return re.sub(r"[^A-Za-z0-9._-]+", "-", tag)


_PLAIN_NAME = re.compile(r"[A-Za-z0-9._-]+")
_HASHED_NAME = re.compile(r".*-[0-9a-f]{10}")


def scene_file_name(scene_id: str) -> str:
    """The file-name part of a scene id; different ids give different names.

    A plain id (letters, digits, ``.``, ``_``, ``-``; not ``.`` or ``..``; at most 120
    characters) is used as is. Any other id -- and a plain id that ends like a hashed name
    (``-`` + 10 hex digits) -- becomes its first 100 characters with every run of other characters
    replaced by ``-``, plus ``-`` and the first 10 hex digits of the SHA-256 of the id:
    ``'a/b'`` -> ``'a-b-<hash>'`` while ``'a-b'`` stays ``'a-b'``.
    """
    import hashlib

    sid = str(scene_id)
    if _PLAIN_NAME.fullmatch(sid) and sid not in (".", "..") and len(sid) <= 120 and not _HASHED_NAME.fullmatch(sid):
        return sid
    digest = hashlib.sha256(sid.encode("utf-8", "surrogatepass")).hexdigest()[:10]
    return f"{re.sub(r'[^A-Za-z0-9._-]+', '-', sid[:100]).strip('.') or 'scene'}-{digest}"


def session_paths(scenes: list[Scene], out_dir: str | Path, config: SessionConfig, seed: int) -> list[Path]:
    """The log file of each scene's session; refuses rooms that would share a file.

    Two scenes with the same id, or whose names differ only in letter case (one file on a
    case-insensitive file system), raise :class:`~inc3d.errors.InputError` (a ValueError)
    naming both ids.
    """
    from inc3d.errors import InputError

    out_dir = Path(out_dir)
    paths, seen = [], {}
    for scene in scenes:
        path = out_dir / f"{scene_file_name(scene.scene_id)}__{link_tag(config.link)}__s{seed}.mcap"
        key = path.name.casefold()
        if key in seen:
            other = seen[key]
            why = "the same id" if other == scene.scene_id else "ids whose file names differ only in letter case"
            raise InputError(f"rooms {other!r} and {scene.scene_id!r} have {why}: both would be written to "
                             f"{path.name} in {out_dir}; give the rooms distinct ids")
        seen[key] = scene.scene_id
        paths.append(path)
    return paths


def _perceive_session():
    """The rendered pipeline's entry point (imported on first use: it needs embreex)."""
    try:
        from teleop_sim.perception import perceive_session
    except ImportError as e:
        raise ValueError(f"rendered perception is unavailable ({e}); record with perception mode 'oracle'") from e
    return perceive_session


def perceive(scene: Scene, config: SessionConfig | None = None, seed: int = 0, assets=None, plan=None):
    """The robot's side of a session in ``config.perception_mode``.

    Returns:
        ``(sent, perceived)``: the :class:`~teleop_sim.robot.SentUpdate` list in send order, and
        the :class:`teleop_sim.perception.PerceivedSession` (rendered mode) or None (oracle mode).
    """
    config = config if config is not None else SessionConfig()
    seed_p = session_seeds(seed)["perception"]
    if config.perception_mode == "oracle":
        robot = Robot(scene, assets, config.noise, config.robot, config.sequence, seed=seed_p, plan=plan)
        return robot.updates(), None
    perceived = _perceive_session()(scene, assets, config=config.perception, seed=seed_p, robot_config=config.robot,
                                    sequence_config=config.sequence, plan=plan)
    return list(perceived.updates), perceived


def prepare_session(scene: Scene, config: SessionConfig | None = None, seed: int = 0, assets=None,
                    plan=None) -> list:
    """The robot's side of a session, before anything is sent: plan the insertion path, perceive
    the room (rendered or oracle, :func:`perceive`) and infer the relations; returns the
    :class:`~teleop_sim.robot.SentUpdate` list in send order."""
    return perceive(scene, config, seed, assets, plan)[0]


def _perception_metadata(config: SessionConfig, perceived) -> dict:
    out = {"mode": config.perception_mode, "config": None}
    if perceived is not None:
        pc = config.perception
        if pc is None:
            from teleop_sim.perception import PerceptionConfig
            pc = PerceptionConfig()
        out.update(config=pc.to_dict(), counters={k: int(v) for k, v in sorted(perceived.counters.items())},
                   warnings=[str(w) for w in perceived.warnings], n_nodes=len(perceived.diagnostics),
                   n_frames=len(perceived.frames))
    return out


def _stream_metadata(config: SessionConfig, measured: MeasuredFrames | None) -> list[dict]:
    out = []
    for s in config.streams:
        d = s.to_dict()
        if measured is not None and s.name in measured.frame_bytes:
            b = np.asarray(measured.frame_bytes[s.name])
            d.update(frame_bytes=int(round(float(b.mean()))) if b.size else 0, rate_hz=round(measured.rate_hz(), 6),
                     frame_bytes_source="measured",
                     description=f"measured: the rendered robot's {s.name} frames, encoded (mean bytes per frame)")
        else:
            d["frame_bytes_source"] = "nominal"
        out.append(d)
    return out


def record_session(scene: Scene, path: str | Path, config: SessionConfig | None = None, seed: int = 0,
                   assets=None, source: str = "generated", plan=None, sent: list | None = None,
                   perceived=None) -> SessionResult:
    """Record one session of ``scene`` into ``path`` (written atomically).

    Args:
        scene: the room (ground truth; objects should carry shape features and asset ids).
        path: output ``.mcap`` file.
        config: link, perception, robot and stream settings.
        seed: the session seed (perception and link draws).
        assets: asset database for the relation rules (style/material).
        source: recorded in the metadata (``generated`` or ``sgfront``).
        plan: a ready :class:`~inc3d.datasets.sequences.SequencePlan` (skips planning).
        sent: the updates from :func:`prepare_session` with the same scene, config and seed
            (skips the robot; used by the benchmark to time the streaming path on its own);
            oracle mode only.
        perceived: the :class:`teleop_sim.perception.PerceivedSession` of :func:`perceive` with the
            same scene, config and seed (skips the robot); rendered mode only.

    A rendered session also writes the perception diagnostics (``/perception/nodes``), the
    frame poses (``/perception/frames``), the sample frame (PNG attachments) and, for its
    comparison streams, the measured frame sizes. A session where nothing was confirmed is
    recorded without updates; the pipeline's warnings are re-issued as :class:`PerceptionWarning`
    and kept in the ``perception`` metadata.
    """
    from teleop_sim.log import topics  # here, not at the top: `teleop-sim --help` stays fast
    from teleop_sim.log.schemas import dumps, encode_scene, encode_updates
    from teleop_sim.log.writer import SessionWriter

    config = config if config is not None else SessionConfig()
    seeds = session_seeds(seed)
    if config.perception_mode == "rendered":
        if sent is not None:
            raise ValueError("sent= is for oracle sessions; pass the rendered robot's output as perceived=")
        if perceived is None:
            sent, perceived = perceive(scene, config, seed, assets, plan)
        else:
            sent = list(perceived.updates)
        for w in perceived.warnings:
            warnings.warn(PerceptionWarning(f"{scene.scene_id}: {w}"), stacklevel=2)
    elif perceived is not None:
        raise ValueError("perceived= is for rendered sessions; this config's perception_mode is 'oracle'")
    elif sent is None:
        sent = prepare_session(scene, config, seed, assets, plan)
    measured = None
    if perceived is not None:
        measured = MeasuredFrames(np.asarray(perceived.stream_frame_times_ns, dtype=np.int64),
                                  {k: np.asarray(v, dtype=np.int64) for k, v in perceived.stream_frame_bytes.items()})
    payloads = encode_updates([s.update for s in sent], [s.sequence for s in sent], [s.send_time_ns for s in sent])
    link = make_link(config.link)
    send = np.array([s.send_time_ns for s in sent], dtype=np.int64)
    d = link.transmit(send, np.array([len(p) for p in payloads], dtype=np.int64), seed=seeds["link"])
    start = config.robot.start_time_ns
    end = int(send.max()) if send.size else start
    period = max((1e9 / s.rate_hz for s in config.streams), default=0.0)
    duration = max(end - start, 0) + int(round(period))
    streams = simulate_streams(link, duration, config.streams, seed=seeds["link"], start_ns=start, measured=measured)

    stream_meta = _stream_metadata(config, measured)
    metadata = {
        "format": topics.FORMAT_NAME, "format_version": str(topics.FORMAT_VERSION),
        "scene_id": scene.scene_id, "room_type": scene.room_type, "source": source, "seed": str(int(seed)),
        "link": json.dumps(config.link.to_dict(), sort_keys=True),
        "noise": json.dumps(config.noise.to_dict(), sort_keys=True),
        "robot": json.dumps(config.robot.to_dict(), sort_keys=True),
        "streams": json.dumps(stream_meta, sort_keys=True),
        "versions": json.dumps(_versions(), sort_keys=True),
        "perception": json.dumps(_perception_metadata(config, perceived), sort_keys=True),
    }
    if assets is not None:  # the evaluator rebuilds or checks the library by this identity
        metadata["assets"] = json.dumps(assets.identity(), sort_keys=True)
    with SessionWriter(path, chunk_size=config.chunk_size) as w:
        w.write_metadata(metadata)
        w.write(topics.GROUND_TRUTH, encode_scene(scene), start, start)
        order = np.lexsort((np.arange(len(sent)), d.arrival_time_ns))
        arrival_l, send_l, lost_l = d.arrival_time_ns.tolist(), send.tolist(), d.lost.tolist()
        for i in order.tolist():
            if not lost_l[i]:
                w.write(topics.UPDATES, payloads[i], arrival_l[i], send_l[i], sent[i].sequence)
        cols = {k: getattr(d, k).tolist() for k in ("payload_bytes", "wire_bytes", "packets", "send_time_ns",
                                                      "arrival_time_ns", "depart_time_ns", "lost", "lost_packets",
                                                      "dropped_packets", "retransmissions")}
        for i, s in enumerate(sent):
            lost, t_send, t_arr = cols["lost"][i], cols["send_time_ns"][i], cols["arrival_time_ns"][i]
            rec = {"stream": "updates", "sequence": s.sequence, "step": s.update.step,
                   "payload_bytes": cols["payload_bytes"][i], "wire_bytes": cols["wire_bytes"][i],
                   "packets": cols["packets"][i], "send_time_ns": t_send,
                   "arrival_time_ns": None if lost else t_arr, "delay_ns": None if lost else t_arr - t_send,
                   "queue_delay_ns": None if lost else cols["depart_time_ns"][i] - t_send, "lost": lost,
                   "lost_packets": cols["lost_packets"][i], "dropped_packets": cols["dropped_packets"][i],
                   "retransmissions": cols["retransmissions"][i]}
            w.write(topics.LINK_STATS, dumps(rec), t_send if lost else t_arr, t_send, s.sequence)
        rates = {d["name"]: d["rate_hz"] for d in stream_meta}
        for spec in config.streams:
            sd = streams[spec.name]
            b = config.stream_batch_frames
            for j in range(0, len(sd), b):
                sl = slice(j, j + b)
                arr = sd.arrival_time_ns[sl]
                msg = {"stream": spec.name, "rate_hz": rates[spec.name], "first_frame": j,
                       "frame_bytes": sd.payload_bytes[sl].tolist(), "wire_bytes": sd.wire_bytes[sl].tolist(),
                       "packets": sd.packets[sl].tolist(), "send_time_ns": sd.send_time_ns[sl].tolist(),
                       "arrival_time_ns": [None if a < 0 else a for a in arr.tolist()],
                       "lost": sd.lost[sl].tolist()}
                t0 = int(sd.send_time_ns[j])
                w.write(topics.STREAM_FRAMES, dumps(msg), t0, t0, j)
        if perceived is not None:
            _write_perception(w, perceived, sent, start)
    ok = ~d.lost
    return SessionResult(Path(path), scene.scene_id, len(sent), int(ok.sum()), int(sum(map(len, payloads))),
                         duration, (d.arrival_time_ns - d.send_time_ns)[ok])


def _write_perception(w: SessionWriter, perceived, sent: list, start_ns: int) -> None:
    """The perception channels and attachments of a rendered session."""
    from teleop_sim.log.perception import PNG, encode_frame_batches, encode_node_diagnostic, encode_sample_frame

    emitted = {o.id: (o, s.update.step) for s in sent for o in s.update.new_objects}
    for k, diag in enumerate(perceived.diagnostics):
        est, step = emitted.get(int(diag.node_id), (None, None))
        t = int(diag.emit_time_ns)
        w.write(topics.PERCEPTION_NODES, encode_node_diagnostic(diag, est, step), t, t, k)
    for data, j, t in encode_frame_batches(list(perceived.frames)):
        w.write(topics.PERCEPTION_FRAMES, data, t, t, j)
    for name, png in encode_sample_frame(perceived.sample_frame or {}).items():
        w.write_attachment(name, png, PNG, start_ns)


def record_sessions(scenes: list[Scene], out_dir: str | Path, config: SessionConfig | None = None, seed: int = 0,
                    assets=None, source: str = "generated", progress: bool = True) -> list[SessionResult]:
    """Record one session per scene into ``out_dir``; session i uses seed ``SeedSequence([seed, i])``."""
    from tqdm import tqdm

    config = config if config is not None else SessionConfig()
    paths = session_paths(scenes, out_dir, config, seed)  # before anything is written
    results = []
    for i, (scene, path) in enumerate(zip(tqdm(scenes, desc="record", unit="session", disable=not progress), paths)):
        s = int(np.random.SeedSequence([int(seed), i]).generate_state(1, dtype=np.uint32)[0])
        results.append(record_session(scene, path, config, s, assets, source))
    return results


# ---------------------------------------------------------------------------------------------
# command line
# ---------------------------------------------------------------------------------------------

def _field_help(cls) -> dict[str, str]:
    """Field comments (``name: type = default  # help``) of a dataclass, as help texts."""
    helps = {}
    for line in _inspect.getsource(cls).splitlines():
        m = re.match(r"\s+(\w+): [^=]+=.*#\s*(.*)$", line)
        if m:
            helps[m.group(1)] = m.group(2)
    return helps


def _perception_config_class():
    from teleop_sim.perception import PerceptionConfig

    return PerceptionConfig


def _option_groups():
    """(title, dataclass, fields to skip) of the generated options."""
    return (("link", LinkConfig, {"model"}), ("oracle perception noise (--perception oracle)", PerceptionNoise, set()),
            ("robot", RobotConfig, set()),
            ("rendered perception (--perception rendered)", _perception_config_class(), set()))


def _option_type(f):
    """The argparse type of a dataclass field with a scalar default (None for others: no option)."""
    if isinstance(f.default, bool):
        return bool
    if isinstance(f.default, (int, float, str)):
        return type(f.default)
    if f.default is None:  # ``float | None = None`` and the like: the annotation names the type
        text = str(f.type)
        for name, kind in (("float", float), ("int", int), ("str", str)):
            if re.search(rf"\b{name}\b", text):
                return kind
    return None  # tuples, lists, nested configs: not on the command line


def _cli_fields(cls) -> list:
    """The fields of ``cls`` that have a command-line option."""
    return [f for f in fields(cls) if _option_type(f) is not None]


def _add_dataclass_options(parser: argparse.ArgumentParser) -> None:
    for title, cls, skip in _option_groups():
        group = parser.add_argument_group(title)
        helps = _field_help(cls)
        for f in _cli_fields(cls):
            if f.name in skip:
                continue
            flag = "--" + f.name.replace("_", "-")
            default = f.default
            kind = _option_type(f)
            help_text = f"{helps.get(f.name, '')} (default: {default!r})".replace("%", "%%")
            if kind is bool:
                group.add_argument(flag, dest=f.name, action=argparse.BooleanOptionalAction, default=None,
                                   help=help_text)
            else:
                group.add_argument(flag, dest=f.name, type=kind, default=None, help=help_text)


def _build(cls, args, extra: dict | None = None):
    values = {f.name: getattr(args, f.name) for f in fields(cls) if getattr(args, f.name, None) is not None}
    return cls(**{**values, **(extra or {})})


def _cli_condition(text: str) -> str:
    """``model='netem' or model='trace'`` -> ``--link netem or --link trace`` (option spelling)."""
    def flag(m):
        name = "link" if m.group(1) == "model" else m.group(1).replace("_", "-")
        return f"--{name} {m.group(3)}"
    text = re.sub(r"(\w+)=('?)([^',]*)\2", flag, text)
    return re.sub(r"\b(jitter_ms)\b", "--jitter-ms", text)


def _given(cls, args) -> list[str]:
    """Fields of ``cls`` whose options the user gave (argparse defaults are None)."""
    return [f.name for f in _cli_fields(cls) if getattr(args, f.name, None) is not None]


def _flags(names) -> str:
    return ", ".join("--" + n.replace("_", "-") for n in names)


def config_from_args(args) -> SessionConfig:
    """A :class:`SessionConfig` from parsed ``record`` arguments (raises ValueError on bad values).

    An option given on the command line that the chosen link does not use is refused, even when
    its value equals the default (``--trace`` with ``--link netem``, ``--ge-p`` without
    ``--loss gilbert``); so are perception-noise options together with ``--no-noise``.
    """
    given = _given(LinkConfig, args)
    defaults = {f.name: f.default for f in fields(LinkConfig)}
    unused = unused_fields_of(defaults | {n: getattr(args, n) for n in given} | {"model": args.link})
    for name in given:
        if name in unused:
            have, need = unused[name]
            flag = name.replace("_", "-")
            flag = f"--{flag}/--no-{flag}" if isinstance(defaults[name], bool) else f"--{flag}"
            raise ValueError(f"{flag} does not apply to this link: it needs "
                             f"{_cli_condition(need)} (got {_cli_condition(have)})")
    noise_given = _given(PerceptionNoise, args)
    if args.no_noise and noise_given:
        raise ValueError(f"--no-noise makes every noise sigma 0; it cannot be combined with "
                         f"{_flags(noise_given)}")
    mode = getattr(args, "perception", None) or "rendered"
    pcls = _perception_config_class()
    perception_given = _given(pcls, args)
    if mode == "rendered" and (noise_given or args.no_noise):
        raise ValueError(f"{_flags(noise_given) if noise_given else '--no-noise'} set the oracle robot's noise "
                         f"and need --perception oracle (got --perception rendered)")
    if mode == "oracle" and perception_given:
        raise ValueError(f"{_flags(perception_given)} set the rendered robot and need --perception rendered "
                         f"(got --perception oracle)")
    link = _build(LinkConfig, args, {"model": args.link})
    noise = PerceptionNoise.none() if args.no_noise else _build(PerceptionNoise, args)
    robot = _build(RobotConfig, args)
    perception = None
    if mode == "rendered":
        perception = pcls(**{n: getattr(args, n) for n in perception_given})
    if args.streams == "none":
        streams: tuple = ()
    else:
        by_name = {s.name: s for s in DEFAULT_STREAMS}
        wanted = [s.strip() for s in args.streams.split(",") if s.strip()]
        if not wanted:
            raise ValueError(f"--streams {args.streams!r} names no stream; expected 'none' or a comma list of: "
                             f"{', '.join(by_name)}")
        bad = [s for s in wanted if s not in by_name]
        if bad:
            raise ValueError(f"unknown stream(s) {bad}; expected 'none' or a comma list of: {', '.join(by_name)}")
        streams = tuple(by_name[s] for s in wanted)
    return SessionConfig(link=link, perception_mode=mode, perception=perception, noise=noise, robot=robot,
                         streams=streams)


def _load_scenes(args):
    from inc3d.assets import AssetDatabase
    from teleop_sim.world.asset_library import build_asset_database

    if args.scenes:
        from inc3d.datasets.sgfront import load_split

        scenes_dir = Path(args.scenes)
        if args.assets:
            assets = AssetDatabase.load(args.assets)
        elif (scenes_dir / "assets" / "index.json").is_file():
            assets = AssetDatabase.load(scenes_dir / "assets")
        else:
            assets = build_asset_database(seed=args.asset_seed)
        scenes = load_split(scenes_dir, args.category, args.split, assets=assets)
        if args.sessions:
            scenes = scenes[: args.sessions]
        return scenes, assets, "sgfront"
    from teleop_sim.world.rooms import generate_split

    assets = AssetDatabase.load(args.assets) if args.assets else build_asset_database(seed=args.asset_seed)
    return generate_split(args.category, args.split, args.sessions, args.seed, assets), assets, "generated"


def run_record(args) -> int:
    """``teleop-sim record``: every option, the link (its trace is read), the inputs and the
    output directory are checked before any room is made; bad input raises InputError."""
    from inc3d.errors import InputError, bad_input, check_input_path, check_output_dir

    low = 0 if args.scenes else 1
    for flag, value, minimum in (("--seed", args.seed, 0), ("--asset-seed", args.asset_seed, 0),
                                 ("--sessions", args.sessions, low)):
        if value < minimum:
            why = " (0 = all rooms of --scenes)" if flag == "--sessions" and args.scenes else ""
            raise InputError(f"{flag} must be >= {minimum}{why}, got {value}")
    with bad_input():
        config = config_from_args(args)
        make_link(config.link)  # reads and checks the trace now, not after the rooms are made
    if args.scenes:
        check_input_path(args.scenes, "--scenes directory", kind="dir")
    if args.assets:
        check_input_path(args.assets, "--assets directory", kind="dir")
    check_output_dir(args.out, "--out directory", create=False)  # made when the first log is written
    scenes, assets, source = _load_scenes(args)
    if not scenes:
        raise InputError(f"no rooms to record (--scenes {args.scenes}, --category {args.category}, --split {args.split})")
    if config.perception_mode == "rendered":
        from teleop_sim.perception import GeometryError
        try:
            results = record_sessions(scenes, args.out, config, args.seed, assets, source, progress=not args.quiet)
        except GeometryError as e:  # a room the rendered robot cannot build (the error names the object)
            raise InputError(str(e)) from e
    else:
        results = record_sessions(scenes, args.out, config, args.seed, assets, source, progress=not args.quiet)
    sent = sum(r.updates_sent for r in results)
    got = sum(r.updates_delivered for r in results)
    delays = np.concatenate([r.delays_ns for r in results]) if results else np.zeros(0)
    p = (lambda q: f"{np.percentile(delays, q) / 1e6:.1f}") if delays.size else (lambda q: "n/a")
    print(f"recorded {len(results)} sessions into {args.out}: {sent} updates sent, {got} delivered, "
          f"delay p50 {p(50)} ms, p95 {p(95)} ms")
    return 0


def register(subparsers) -> None:
    from teleop_sim.world.categories import CATEGORIES, SPLITS

    rec = subparsers.add_parser("record", help="record teleoperation sessions into MCAP logs",
                                description=__doc__.split("\n\n")[1])
    rec.add_argument("--category", default="bedroom", choices=CATEGORIES, help="room category (default: bedroom)")
    rec.add_argument("--sessions", type=int, default=10,
                     help="number of sessions (generated rooms); with --scenes, at most this many (0 = all)")
    rec.add_argument("--split", default="test", choices=SPLITS, help="split the rooms come from (default: test)")
    rec.add_argument("--link", default="ideal", choices=MODELS, help="link model (default: ideal)")
    rec.add_argument("--seed", type=int, default=0, help="seed of the rooms and sessions (default: 0)")
    rec.add_argument("--asset-seed", type=int, default=0, help="seed of the procedural asset library (default: 0)")
    rec.add_argument("--out", default="logs", help="output directory (default: logs)")
    rec.add_argument("--scenes", default=None, help="record the rooms of SG-FRONT files in this directory")
    rec.add_argument("--assets", default=None, help="asset database directory (the user's own meshes)")
    rec.add_argument("--streams", default=",".join(s.name for s in DEFAULT_STREAMS),
                     help="comparison streams: 'none' or a comma list (default: all)")
    rec.add_argument("--perception", default="rendered", choices=PERCEPTION_MODES,
                     help="the robot: rendered (Algorithm 2 on rendered RGB-D frames) or oracle (true boxes "
                          "plus noise) (default: rendered)")
    rec.add_argument("--no-noise", action="store_true",
                     help="perfect oracle perception (all noise sigmas 0; --perception oracle only)")
    rec.add_argument("--quiet", action="store_true", help="no progress bar")
    _add_dataclass_options(rec)
    rec.set_defaults(func=run_record)

