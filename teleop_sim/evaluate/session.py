"""A recorded session as the evaluator sees it, and loading one from an MCAP log.

:class:`SessionData` is everything playback needs: the ground-truth scene, the received updates in
arrival order with their send and arrival times (integer nanoseconds), the session config, and the
count of malformed records. Tests build one by hand; :func:`load_session` builds one from a log
through :class:`teleop_sim.log.reader.LogReader`.

Damaged logs: the reader yields every intact chunk of a truncated or corrupted file and counts
what it skipped by kind (damage, refused messages, skipped objects and relations);
:func:`load_session` warns (:class:`RecoveredLogWarning`) saying how many updates it recovered and
what it skipped, and raises :class:`EvaluationError` when nothing usable remains (no ground truth
or no update).

Missing link statistics are missing, not loss: when the ``/link/stats`` records of some updates
are absent (a truncated log), those updates get ``wire_bytes = -1`` (unknown), the session is
flagged ``link_stats_complete = False``, the number sent is unknown (``sent`` None), and the
delivered/lost fractions are computed over the statistics that are present only
(:meth:`SessionData.link_summary`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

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
        wire_bytes: bytes the update took on the link; -1 when its link statistics are absent
            from the log (a damaged log), 0 for a session built without a link.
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
        streams: stream-comparison statistics, name -> dict (``bytes_per_msg``, ``wire_bytes_per_msg``,
            ``rate_hz``, ``frames``, ``lost``, ``offered_kbps``, ``latencies_ns``).
        source: path of the log, or None.
        perception: what the rendered robot's simulator recorded (empty for an oracle log):
            ``mode`` (``rendered``/``oracle``), ``diagnostics`` (``teleop_sim.NodeDiagnostic``
            dicts), ``frames`` (``LogReader.perception_frames()`` arrays), ``attachments``
            (name -> (media type, bytes): the sample frame).
        problem_counts: problems by kind (:data:`teleop_sim.log.problems.KINDS`) found reading the log.
        link_stats_complete: the log's link statistics cover every update sent (False when some
            are absent: a damaged or truncated log, or a log without the channel).
        link_stats_missing: delivered updates whose link statistics are absent.
        n_link_stats: link-statistics records present (None: not from a log).
        n_link_lost: of those, updates lost on the link (None: not from a log).
        ground_truth_note: empty when the log has a ground truth; else why the accuracy columns
            are absent (:data:`NO_GROUND_TRUTH_NOTE`; ``ground_truth`` is then an empty scene).
        wire_bytes_source: ``link_stats`` (``/link/stats`` wire bytes) or ``message_bytes`` (a log
            without link statistics: the bytes of each update message).
    """

    session_id: str
    ground_truth: Scene
    arrivals: list[Arrival]
    config: dict = field(default_factory=dict)
    problems: int = 0
    sent: int | None = None
    streams: dict[str, dict] = field(default_factory=dict)
    source: str | None = None
    perception: dict = field(default_factory=dict)
    problem_counts: dict[str, int] = field(default_factory=dict)
    link_stats_complete: bool = True
    link_stats_missing: int = 0
    n_link_stats: int | None = None
    n_link_lost: int | None = None
    ground_truth_note: str = ""
    wire_bytes_source: str = "link_stats"

    def __post_init__(self):
        self.arrivals = sorted(self.arrivals, key=lambda a: (a.arrival_time_ns, a.sequence))
        self._screen()
        for a in self.arrivals:
            if a.arrival_time_ns < a.send_time_ns:
                raise EvaluationError(f"session {self.session_id}: update seq {a.sequence} arrives at "
                                      f"{a.arrival_time_ns} ns, before its send time {a.send_time_ns} ns")

    def _screen(self) -> None:
        """Skip (and count in ``problem_counts``/``problems``) object ids delivered twice and, in
        an oracle session with a ground truth (node id = object id), objects not in the ground truth and relations
        naming an object outside it, so
        that nothing is scored against an object that does not exist (a log read by
        :func:`load_session` was screened by the reader already; this finds nothing there)."""
        from teleop_sim.log.problems import count_kinds
        from teleop_sim.log.values import screen_updates

        found: list = []
        no_truth = bool(self.ground_truth_note) or self.perception_mode == "rendered"
        gt_ids = None if no_truth else {o.id for o in self.ground_truth.objects}
        screened = screen_updates([a.update for a in self.arrivals], [a.sequence for a in self.arrivals], gt_ids, found)
        if not found:
            return
        self.arrivals = [a if u is a.update else replace(a, update=u) for a, u in zip(self.arrivals, screened)]
        self.problems += len(found)
        for k, n in count_kinds(found).items():
            self.problem_counts[k] = self.problem_counts.get(k, 0) + n
        warnings.warn(RecoveredLogWarning(f"session {self.session_id}: {len(found)} objects or relations skipped "
                                          f"({', '.join(f'{k}: {n}' for k, n in count_kinds(found).items())}); "
                                          f"e.g. {found[0]}"), stacklevel=3)

    def link_summary(self, n_updates: int) -> dict:
        """Link columns of the session row: ``n_sent`` (NaN when unknown), ``n_link_stats`` and
        ``n_link_lost`` (statistics present, and lost among them), ``link_lost_fraction`` (over
        the statistics present), ``link_stats_complete`` and ``n_link_stats_missing``."""
        if self.sent is not None:
            sent = int(self.sent)
        else:
            sent = n_updates if self.link_stats_complete else math.nan
        n_stats = self.n_link_stats if self.n_link_stats is not None else sent
        lost = self.n_link_lost if self.n_link_lost is not None else (
            sent - n_updates if isinstance(sent, int) else math.nan)
        frac = lost / n_stats if isinstance(n_stats, int) and n_stats > 0 and not math.isnan(lost) else math.nan
        return {"n_sent": sent, "n_link_stats": n_stats, "n_link_lost": lost, "link_lost_fraction": frac,
                "link_stats_complete": bool(self.link_stats_complete),
                "n_link_stats_missing": int(self.link_stats_missing)}

    def problem_summary(self) -> dict:
        """Problem columns of the session row: ``problems`` (all), ``problem_kinds``
        (``"kind:n,..."``), and ``n_messages_refused``, ``n_objects_skipped``,
        ``n_relations_skipped`` (value problems by level)."""
        from teleop_sim.log.problems import MESSAGE_KINDS, OBJECT_KINDS, RELATION_KINDS, kinds_label

        c = self.problem_counts
        return {"problems": int(self.problems), "problem_kinds": kinds_label(c),
                "n_messages_refused": sum(c.get(k, 0) for k in MESSAGE_KINDS),
                "n_objects_skipped": sum(c.get(k, 0) for k in OBJECT_KINDS),
                "n_relations_skipped": sum(c.get(k, 0) for k in RELATION_KINDS)}

    @property
    def perception_mode(self) -> str:
        """``rendered`` or ``oracle`` (a log without the ``perception`` metadata is an oracle log)."""
        meta = self.config.get("perception")
        mode = meta.get("mode") if isinstance(meta, dict) else None
        return str(mode or self.perception.get("mode") or "oracle")

    def pairing(self):
        """Robot node -> true object (:func:`teleop_sim.evaluate.pairing.pair_nodes`): through the
        diagnostics of a rendered session, the identity for an oracle one."""
        from teleop_sim.evaluate.pairing import NodePairing, pair_nodes

        gt_ids = [o.id for o in self.ground_truth.objects]
        if self.perception_mode == "rendered":
            return pair_nodes(self.perception.get("diagnostics", []), gt_ids)
        return NodePairing.for_identity(gt_ids)

    @property
    def room_type(self) -> str:
        return str(self.config.get("category") or self.config.get("room_type") or self.ground_truth.room_type)

    @property
    def link(self) -> str:
        """Short link label: ``ideal``, the trace name, or ``netem-<rate>mbps-<delay>ms[-<loss>]``;
        ``@<rate>Hz`` is appended for a robot in stress mode (fixed send rate)."""
        label = link_label(self.config.get("link", "unknown"))
        robot = self.config.get("robot")
        rate = float(robot.get("stress_rate_hz", 0) or 0) if isinstance(robot, dict) else 0.0
        return f"{label}@{rate:g}Hz" if rate > 0 else label


def link_label(link) -> str:
    """Short label of a recorded link config (a ``LinkConfig.to_dict()`` or a string)."""
    if not isinstance(link, dict):
        return str(link)
    model = str(link.get("model") or link.get("name") or "unknown")
    if model == "trace":
        label = Path(str(link.get("trace") or "trace")).name
    elif model == "netem":
        label = f"netem-{float(link.get('rate_mbps', 0)):g}mbps-{float(link.get('delay_ms', 0)):g}ms"
        if link.get("loss", "none") != "none":
            label += f"-{link['loss']}{float(link.get('loss_rate', 0)):g}"
    else:
        label = model
    if link.get("transport", "unreliable") == "reliable":
        label += "-reliable"
    return label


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
        from teleop_sim.log.topics import LINK_STATS
    except ImportError as e:  # the log layer is another module of this package
        raise EvaluationError(f"cannot read {path}: the log reader is unavailable ({e})") from e
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the reader's own recovery warning: we say it below
            reader = LogReader(path)
            config = dict(_get(reader, "config", default={}) or {})
            gt_note = ""
            try:
                gt = reader.ground_truth
            except Exception as e:  # noqa: BLE001
                if _gt_message_count(reader):  # there but unreadable: a damaged log
                    raise EvaluationError(f"nothing usable in log {path}: no ground truth could be read ({e})") from e
                gt, gt_note = _no_ground_truth(path, config), NO_GROUND_TRUTH_NOTE  # timing only
            received = list(reader.iter_updates())
            stats = list(reader.link_stats()) if hasattr(reader, "link_stats") else []
            streams = _read_streams(reader)
            perception = {"diagnostics": reader.perception_nodes(), "frames": reader.perception_frames(),
                          "attachments": dict(reader.attachments)} if hasattr(reader, "perception_nodes") else {}
    except EvaluationError:
        raise
    except Exception as e:  # noqa: BLE001 - any reader failure means the log is unusable
        raise EvaluationError(f"nothing usable in log {path}: {type(e).__name__}: {e}") from e
    wire = {int(d["sequence"]): int(d["wire_bytes"]) for d in stats}
    wire_source = "link_stats"
    if not stats:  # a robot log without /link/stats: the update messages' own bytes
        wire, wire_source = _message_bytes(reader), "message_bytes"
    arrivals = [Arrival(r.update, int(r.send_time_ns), int(r.arrival_time_ns), int(r.sequence),
                        wire.get(int(r.sequence), -1)) for r in received]
    problems = int(_get(reader, "problems", default=0) or 0)
    counts = dict(reader.problem_counts()) if hasattr(reader, "problem_counts") else {}
    if not gt_note and (gt is None or len(getattr(gt, "objects", [])) == 0):
        raise EvaluationError(f"nothing usable in log {path}: no ground truth could be read "
                              f"({len(arrivals)} updates, {problems} unreadable records)")
    meta = config.get("perception") if isinstance(config.get("perception"), dict) else {}
    empty_by_perception = not stats and meta.get("mode") == "rendered"  # nothing confirmed: every object missed
    if not arrivals and not empty_by_perception:
        raise EvaluationError(f"nothing usable in log {path}: no update could be read "
                              f"({problems} unreadable records)")
    missing = sum(1 for a in arrivals if a.wire_bytes < 0)
    # An empty rendered session sent nothing, so its (zero) link statistics are complete; a log
    # that has updates but no statistics at all (a foreign robot's, or one that lost them) is not.
    has_stats = bool(stats) or (empty_by_perception and not arrivals)
    lost_chunks = reader.missing_counts() if hasattr(reader, "missing_counts") else None
    if lost_chunks is not None:  # the summary (CRC valid) says how many records there were
        complete = missing == 0 and lost_chunks.get(LINK_STATS, 0) == 0 and has_stats
    else:  # without a summary, a damaged log may have lost statistics we cannot count
        complete = missing == 0 and has_stats and not bool(_get(reader, "damaged", default=False))
    truncated = bool(_get(reader, "truncated", default=False))
    if problems or truncated:
        kinds = ", ".join(f"{k}: {n}" for k, n in counts.items())
        link = "" if complete else (f"; link statistics incomplete ({missing} delivered updates have none): "
                                    f"sent count, loss and bandwidth are reported as missing")
        warnings.warn(RecoveredLogWarning(
            f"log {path} is damaged: recovered {len(arrivals)} updates "
            f"({sum(len(a.update.new_objects) for a in arrivals)} objects) from its intact chunks (up to its "
            f"last complete chunk when truncated); {problems} malformed or unreadable records skipped"
            + (f" ({kinds})" if kinds else "") + link), stacklevel=2)
    return SessionData(path.stem, gt, arrivals, config, problems, len(stats) if complete else None,
                       streams, str(path), perception, problem_counts=counts, link_stats_complete=complete,
                       link_stats_missing=missing, n_link_stats=len(stats),
                       n_link_lost=sum(1 for d in stats if d["lost"]), ground_truth_note=gt_note,
                       wire_bytes_source=wire_source)


#: why a session has no accuracy columns (in its session row and in the report)
NO_GROUND_TRUTH_NOTE = ("the log carries no ground truth (/world/ground_truth): layout and shape accuracy "
                        "(e_pos_cm, e_size_cm, e_ang_deg, cd, fscore, retrieval_acc) are absent (NaN); timing, "
                        "rates, latency and bandwidth are measured")


def _gt_message_count(reader) -> int:
    from teleop_sim.log import topics
    try:
        return int(reader.topic_counts().get(topics.GROUND_TRUTH, 0))
    except Exception:  # noqa: BLE001 - a reader without counts: assume the truth was there
        return 1


def _no_ground_truth(path: Path, config: dict) -> Scene:
    """The empty scene that stands for an absent ground truth (nothing to score against)."""
    return Scene(str(config.get("scene_id") or path.stem), str(config.get("room_type") or "unknown"), [], [])


def _message_bytes(reader) -> dict[int, int]:
    """Sequence -> bytes of its ``/robot/updates`` message (the payload the link carried)."""
    from teleop_sim.log import topics
    try:
        return {int(m.sequence): len(m.data) for m in reader.iter_raw(topics.UPDATES)}
    except Exception:  # noqa: BLE001
        return {}


def _read_streams(reader) -> dict[str, dict]:
    """Stream-comparison statistics (``LogReader.stream_frames``), name -> summary dict."""
    if not hasattr(reader, "stream_frames"):
        return {}
    out = {}
    for name, a in reader.stream_frames().items():
        lost = np.asarray(a["lost"], dtype=bool) | (np.asarray(a["arrival_time_ns"]) < 0)
        lat = (np.asarray(a["arrival_time_ns"]) - np.asarray(a["send_time_ns"]))[~lost]
        n = len(lost)
        send = np.asarray(a["send_time_ns"])
        span = (send.max() - send.min()) / 1e9 if n > 1 else 0.0
        out[str(name)] = {"bytes_per_msg": float(np.mean(a["frame_bytes"])) if n else 0.0,
                          "wire_bytes_per_msg": float(np.mean(a["wire_bytes"])) if n else 0.0,
                          "rate_hz": float(a.get("rate_hz", 0.0)), "frames": int(n), "lost": int(lost.sum()),
                          "offered_kbps": float(np.sum(a["wire_bytes"]) * 8 / 1e3 / span) if span > 0 else 0.0,
                          "latencies_ns": [int(x) for x in lat]}
    return out
