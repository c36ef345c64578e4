"""A recorded session as the evaluator sees it, and loading one from an MCAP log.

:class:`SessionData` is everything playback needs: the ground-truth scene, the received updates in
arrival order with their send and arrival times (integer nanoseconds), the session config, and the
count of malformed records. Tests build one by hand; :func:`load_session` builds one from a log
through :class:`teleop_sim.log.reader.LogReader`.

Damaged logs: the reader yields the complete part of a truncated or corrupted file and counts
malformed records in ``.problems``; :func:`load_session` warns (:class:`RecoveredLogWarning`)
saying how many updates it recovered and how many records it skipped, and raises
:class:`EvaluationError` when nothing usable remains (no ground truth or no update).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from inc3d.graph import IncrementalUpdate, Scene


class EvaluationError(RuntimeError):
    """An evaluation that cannot run: unusable log, unknown method, bad results directory."""


class RecoveredLogWarning(UserWarning):
    """A log was damaged; the evaluation uses the part that could be read."""


@dataclass
class Arrival:
    """One update as the operator received it.

    Attributes:
        update: the incremental update.
        send_time_ns: robot send time, integer nanoseconds.
        arrival_time_ns: operator arrival time, integer nanoseconds (>= send time).
        sequence: robot send counter.
        wire_bytes: bytes the update took on the link (0 when unknown).
    """

    update: IncrementalUpdate
    send_time_ns: int
    arrival_time_ns: int
    sequence: int = 0
    wire_bytes: int = 0


@dataclass
class SessionData:
    """One session ready for playback.

    Attributes:
        session_id: name used in result files (the log's file stem).
        ground_truth: the scene the robot saw (objects carry ``asset_id``).
        arrivals: received updates sorted by arrival time.
        config: the session config (room, seed, link, noise, versions; free-form dict).
        problems: malformed or unreadable records skipped while reading.
        sent: number of updates the robot sent (>= len(arrivals); the rest were lost), or None.
        streams: stream-comparison statistics, name -> dict (see :func:`stream_summary`).
        source: path of the log, or None.
    """

    session_id: str
    ground_truth: Scene
    arrivals: list[Arrival]
    config: dict = field(default_factory=dict)
    problems: int = 0
    sent: int | None = None
    streams: dict[str, dict] = field(default_factory=dict)
    source: str | None = None

    def __post_init__(self):
        self.arrivals = sorted(self.arrivals, key=lambda a: (a.arrival_time_ns, a.sequence))
        for a in self.arrivals:
            if a.arrival_time_ns < a.send_time_ns:
                raise EvaluationError(f"session {self.session_id}: update seq {a.sequence} arrives at "
                                      f"{a.arrival_time_ns} ns, before its send time {a.send_time_ns} ns")

    @property
    def room_type(self) -> str:
        return str(self.config.get("category") or self.config.get("room_type") or self.ground_truth.room_type)

    @property
    def link(self) -> str:
        link = self.config.get("link", "unknown")
        if isinstance(link, dict):
            return str(link.get("name") or link.get("kind") or "unknown")
        return str(link)


def _get(obj: Any, *names, default=None):
    for n in names:
        if isinstance(obj, dict) and n in obj:
            return obj[n]
        if hasattr(obj, n):
            return getattr(obj, n)
    return default


def load_session(path: str | Path) -> SessionData:
    """Read a session log into :class:`SessionData`.

    Raises:
        EvaluationError: the file is missing, or nothing usable could be read from it.
    """
    path = Path(path)
    if not path.is_file():
        raise EvaluationError(f"log {path} does not exist")
    try:
        from teleop_sim.log.reader import LogReader
    except ImportError as e:  # the log layer is another module of this package
        raise EvaluationError(f"cannot read {path}: the log reader is unavailable ({e})") from e
    try:
        reader = LogReader(path)
        config = dict(_get(reader, "config", default={}) or {})
        gt = _get(reader, "ground_truth")
        arrivals = [Arrival(r.update, int(r.send_time_ns), int(r.arrival_time_ns), int(_get(r, "sequence", default=0)),
                            int(_get(r, "wire_bytes", "bytes", default=0) or 0))
                    for r in reader.iter_updates()]
        problems = int(_get(reader, "problems", default=0) or 0)
        streams = _read_streams(reader)
        sent = _get(reader, "sent_updates", "sent", default=None)
    except EvaluationError:
        raise
    except Exception as e:  # noqa: BLE001 - any reader failure means the log is unusable
        raise EvaluationError(f"nothing usable in log {path}: {type(e).__name__}: {e}") from e
    if gt is None or len(getattr(gt, "objects", [])) == 0:
        raise EvaluationError(f"nothing usable in log {path}: no ground truth could be read "
                              f"({len(arrivals)} updates, {problems} unreadable records)")
    if not arrivals:
        raise EvaluationError(f"nothing usable in log {path}: no update could be read "
                              f"({problems} unreadable records)")
    truncated = bool(_get(reader, "truncated", default=False))
    if problems or truncated:
        warnings.warn(RecoveredLogWarning(
            f"log {path} is damaged: recovered {len(arrivals)} updates "
            f"({sum(len(a.update.new_objects) for a in arrivals)} objects) up to its last complete chunk; "
            f"{problems} malformed or unreadable records skipped"), stacklevel=2)
    return SessionData(path.stem, gt, arrivals, config, problems, None if sent is None else int(sent),
                       streams, str(path))


def _read_streams(reader) -> dict[str, dict]:
    """Stream-comparison statistics from the reader, when the log carries them."""
    raw = _get(reader, "streams", "stream_stats", default=None)
    if callable(raw):
        raw = raw()
    return stream_summary(raw) if raw else {}


def stream_summary(raw) -> dict[str, dict]:
    """Normalise stream statistics to ``name -> {bytes_per_msg, rate_hz, latencies_ns}``.

    Accepts ``name -> dict`` with keys among ``bytes``/``bytes_per_msg``/``bytes_per_frame``,
    ``rate_hz``/``fps`` and ``latencies_ns``/``delays_ns`` (a list), or a list of per-message
    dicts with ``stream``, ``bytes``, ``send_time_ns`` and ``arrival_time_ns``.
    """
    out: dict[str, dict] = {}
    if isinstance(raw, dict):
        for name, d in raw.items():
            d = dict(d) if isinstance(d, dict) else vars(d)
            lat = d.get("latencies_ns", d.get("delays_ns", []))
            out[str(name)] = {"bytes_per_msg": float(d.get("bytes_per_msg", d.get("bytes_per_frame", d.get("bytes", 0)))),
                              "rate_hz": float(d.get("rate_hz", d.get("fps", 0.0))),
                              "latencies_ns": [int(x) for x in lat if x is not None],
                              "lost": int(d.get("lost", 0))}
    else:
        for m in raw:
            m = dict(m) if isinstance(m, dict) else vars(m)
            s = out.setdefault(str(m["stream"]), {"bytes_per_msg": 0.0, "rate_hz": 0.0, "latencies_ns": [],
                                                  "lost": 0, "_n": 0, "_b": 0})
            s["_n"] += 1
            s["_b"] += int(m.get("bytes", 0))
            if m.get("arrival_time_ns") is None:
                s["lost"] += 1
            else:
                s["latencies_ns"].append(int(m["arrival_time_ns"]) - int(m["send_time_ns"]))
        for s in out.values():
            s["bytes_per_msg"] = s.pop("_b") / max(s.pop("_n"), 1)
    return out
