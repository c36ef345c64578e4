"""Reader of session logs: CRC and version checks, arrival-ordered updates, recovery, value checks.

:class:`LogReader` reads the whole file once (:func:`teleop_sim.log.scan.scan_mcap`), record by
record with every chunk's CRC checked, and keeps everything intact around damage:

- a hole of zeroed bytes or flipped bytes costs only the chunks it touches: the reader
  resynchronises on the next good record, through the summary's chunk index when the summary's
  CRC holds, else by searching forward for the next valid chunk record;
- a damaged summary is detected by its CRC and ignored; a valid one never overrides the records
  (they win, a disagreement is reported);
- a truncated file (crash, copy cut short) yields the messages of its complete chunks; the
  channels lost with the first chunk are recovered by this writer's fixed channel ids;
- every message is checked for its values (:mod:`teleop_sim.log.values`): a bad object or
  relation is skipped, a bad message refused, each counted by kind;
- what was skipped is in :attr:`LogReader.problem_list` (one :class:`~teleop_sim.log.problems.LogProblem`
  each), with a :class:`~teleop_sim.log.errors.LogRecoveryWarning` for damage and a
  :class:`~teleop_sim.log.errors.LogValueWarning` for values;
- a file with no session metadata and no messages raises
  :class:`~teleop_sim.log.errors.LogCorruptError`; a log of another format or of an unknown
  format version raises :class:`~teleop_sim.log.errors.LogVersionError`.
"""

from __future__ import annotations

import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, NamedTuple

import numpy as np

from inc3d.graph import IncrementalUpdate, Scene
from teleop_sim.log import topics
from teleop_sim.log.errors import (BadMessageError, LogCorruptError, LogError, LogRecoveryWarning, LogValueWarning,
                                   LogVersionError)
from teleop_sim.log.problems import FILE_KINDS, LogProblem, count_kinds
from teleop_sim.log.scan import MCAP_MAGIC, scan_mcap
from teleop_sim.log.schemas import decode_scene, decode_update, loads, validate_message
from teleop_sim.log.values import DEFAULT_LIMITS, LogLimits, check_link_stats, screen_updates

_JSON_KEYS = ("link", "noise", "robot", "streams", "versions", "perception")


class ReceivedUpdate(NamedTuple):
    """An update as the operator receives it.

    Attributes:
        update: the incremental update.
        send_time_ns: robot send time (MCAP publish_time), integer nanoseconds.
        arrival_time_ns: operator arrival time (MCAP log_time), integer nanoseconds.
        sequence: robot send counter.
    """

    update: IncrementalUpdate
    send_time_ns: int
    arrival_time_ns: int
    sequence: int


@dataclass
class RawMessage:
    """A message as stored: topic, times (ns), sequence and JSON bytes."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes


class LogReader:
    """Reads a session log written by :class:`teleop_sim.log.writer.SessionWriter` (or any MCAP
    file following ``docs/log_format.md``).

    Args:
        path: the ``.mcap`` file.
        validate_schema: also validate every message against its JSON Schema (slower); a message
            that fails counts as a problem (``schema``) and is skipped.
        limits: size limits on messages (:class:`~teleop_sim.log.values.LogLimits`).

    Attributes:
        metadata: the raw session metadata (str -> str).
        config: the session metadata with JSON values decoded and ``seed``/``format_version`` as ints.
        problem_list: every problem found so far (file damage at construction; value problems as
            the messages are decoded by :meth:`updates`, :attr:`ground_truth`, :meth:`link_stats`).
        truncated: True when the file ended before its footer.
        damaged: True when some bytes of the data section could not be read (truncation included).
        messages: every readable message, in file order.
        used_chunk_index: damage was resynchronised through the summary's chunk index (else,
            if there was damage, by a forward search).
        expected_counts: messages per topic according to the summary's statistics when the
            summary's CRC holds, else None (a truncated file has none).
        attachments: MCAP attachments by name -> ``(media_type, bytes)`` (a rendered session's
            sample frame, :data:`teleop_sim.log.topics.SAMPLE_ATTACHMENTS`).
    """

    def __init__(self, path: str | os.PathLike, validate_schema: bool = False, limits: LogLimits | None = None):
        self.path = Path(path)
        if not self.path.is_file():
            raise LogError(f"no log file at {self.path}")
        self.validate_schema = validate_schema
        self.limits = limits if limits is not None else DEFAULT_LIMITS
        self.problem_list: list[LogProblem] = []
        self.truncated = False
        self.damaged = False
        self.metadata: dict[str, str] = {}
        self.header = None
        self.messages: list[RawMessage] = []
        self.attachments: dict[str, tuple[str, bytes]] = {}
        self.schemas: dict[str, tuple[str, str]] = {}  # topic -> (schema name, schema encoding)
        self.encodings: dict[str, str] = {}  # topic -> message encoding
        self.expected_counts: dict[str, int] | None = None
        self.chunks_read = 0
        self._read()
        self.config = self._parse_config()
        self._ground_truth: Scene | None = None
        self._ground_truth_read = False
        self._updates: list[ReceivedUpdate] | None = None
        self._link_stats: list[dict] | None = None
        self._decoded: dict[int, dict | None] = {}

    # -- problems -------------------------------------------------------------------------------
    @property
    def problems(self) -> int:
        """Number of problems found so far (``len(problem_list)``)."""
        return len(self.problem_list)

    @property
    def recovered(self) -> list[str]:
        """One line per problem (``str`` of each :class:`LogProblem`)."""
        return [str(p) for p in self.problem_list]

    def problem_counts(self) -> dict[str, int]:
        """Problems so far by kind (see :data:`teleop_sim.log.problems.KINDS`)."""
        return count_kinds(self.problem_list)

    def _problem(self, kind: str, detail: str, topic: str | None = None, sequence: int | None = None) -> None:
        self.problem_list.append(LogProblem(kind, detail, topic, sequence))

    # -- low level ------------------------------------------------------------------------------
    def _read(self) -> None:
        data = self.path.read_bytes()
        if not data.startswith(MCAP_MAGIC):
            raise LogCorruptError(self.path, f"not an MCAP file: expected it to start with {MCAP_MAGIC!r}, "
                                             f"got {data[:len(MCAP_MAGIC)]!r} ({len(data)} bytes in all)")
        scan = scan_mcap(data)
        self.problem_list.extend(scan.problems)
        self.truncated, self.damaged, self.header = scan.truncated, scan.damaged, scan.header
        self.chunks_read = len(scan.chunks)
        self.used_chunk_index = scan.used_index
        for md in scan.metadata:
            if md.name == topics.SESSION_METADATA:
                self.metadata = dict(md.metadata)
                break
        summary = scan.summary
        channels = dict(scan.channels)
        schemas = dict(scan.schemas)
        if summary is not None:  # the summary (CRC valid) only fills in what the data section lost
            for cid, ch in summary.channels.items():
                channels.setdefault(cid, ch)
            for sid, sch in summary.schemas.items():
                schemas.setdefault(sid, sch)
        for att in scan.attachments:
            self.attachments[att.name] = (att.media_type, bytes(att.data))
        # Our writer registers the channels in TOPICS order (ids 1..n); a log whose first chunk
        # (which holds them) was lost, without a valid summary, can still be decoded by that rule.
        fallback = {i + 1: t for i, t in enumerate(topics.TOPICS)}
        ours = self.header is not None and self.header.library == "teleop_sim"
        unknown: dict[int, int] = {}
        for m in scan.messages:
            ch = channels.get(m.channel_id)
            if ch is not None:
                topic = ch.topic
                sch = schemas.get(ch.schema_id)
                self.encodings[topic] = ch.message_encoding
                if sch is not None:
                    self.schemas[topic] = (sch.name, sch.encoding)
            elif ours and m.channel_id in fallback:
                topic = fallback[m.channel_id]
            else:
                unknown[m.channel_id] = unknown.get(m.channel_id, 0) + 1
                continue
            self.messages.append(RawMessage(topic, m.log_time, m.publish_time, m.sequence, bytes(m.data)))
        for cid, n in sorted(unknown.items()):
            self._problem("unknown_channel", f"{n} messages on channel {cid}, which has no channel record, skipped")
        if summary is not None and summary.statistics is not None:
            self.expected_counts = {}
            for cid, n in summary.statistics.channel_message_counts.items():
                ch = channels.get(cid)
                topic = ch.topic if ch is not None else (fallback.get(cid) if ours else None)
                if topic is not None:
                    self.expected_counts[topic] = self.expected_counts.get(topic, 0) + n
        if not self.metadata and not self.messages:
            raise LogCorruptError(self.path, "; ".join(self.recovered) or "no session metadata and no messages")
        if self.problem_list:
            counts = self.topic_counts()
            warnings.warn(
                f"{self.path}: damaged log, recovered {len(self.messages)} messages "
                f"({', '.join(f'{t}: {n}' for t, n in counts.items()) or 'none'}) from {self.chunks_read} readable "
                f"chunks; {'; '.join(self.recovered)}",
                LogRecoveryWarning, stacklevel=3)

    def _parse_config(self) -> dict:
        md = self.metadata
        if not md:
            self._problem("metadata", f"session metadata record {topics.SESSION_METADATA!r} missing")
            return {}
        if md.get("format") != topics.FORMAT_NAME:
            raise LogVersionError(self.path, md.get("format"), topics.SUPPORTED_VERSIONS, what="format")
        try:
            version = int(md.get("format_version", ""))
        except ValueError:
            raise LogVersionError(self.path, md.get("format_version"), topics.SUPPORTED_VERSIONS) from None
        if version not in topics.SUPPORTED_VERSIONS:
            raise LogVersionError(self.path, version, topics.SUPPORTED_VERSIONS)
        config: dict = dict(md)
        config["format_version"] = version
        for key in _JSON_KEYS:
            if key in md:
                try:
                    config[key] = json.loads(md[key])
                except json.JSONDecodeError:
                    self._problem("metadata", f"metadata {key!r} is not JSON: {md[key][:60]!r}")
        if "seed" in md:
            try:
                config["seed"] = int(md["seed"])
            except ValueError:
                self._problem("metadata", f"metadata seed {md['seed']!r} is not an integer")
        return config

    # -- messages -------------------------------------------------------------------------------
    def iter_raw(self, topic: str) -> Iterator[RawMessage]:
        """Stored messages of one topic, in file order."""
        return (m for m in self.messages if m.topic == topic)

    def missing_counts(self) -> dict[str, int] | None:
        """Messages per topic that the summary lists but could not be read (None without a
        valid summary: then how many were lost is unknown)."""
        if self.expected_counts is None:
            return None
        got = self.topic_counts()
        return {t: n - got.get(t, 0) for t, n in self.expected_counts.items() if n > got.get(t, 0)}

    def _decode_json(self, m: RawMessage) -> dict | None:
        """The message's JSON object, or None (counted as a problem, once per message)."""
        key = id(m)
        if key in self._decoded:
            return self._decoded[key]
        d = None
        try:
            if len(m.data) > self.limits.max_message_bytes:
                raise BadMessageError("message_too_large", f"{len(m.data)} bytes, over the limit of "
                                                           f"{self.limits.max_message_bytes} (LogLimits.max_message_bytes)")
            try:
                d = loads(m.data)
            except ValueError as e:
                raise BadMessageError("malformed_json", f"not JSON: {e}") from None
            if not isinstance(d, dict):
                raise BadMessageError("malformed_json", f"not a JSON object but {type(d).__name__}")
            if self.validate_schema and m.topic in topics.SCHEMA_NAMES:
                try:
                    validate_message(topics.SCHEMA_NAMES[m.topic], d)
                except ValueError as e:
                    raise BadMessageError("schema", str(e)) from None
        except BadMessageError as e:
            self._problem(e.kind, e.detail, m.topic, m.sequence)
            d = None
        self._decoded[key] = d
        return d

    def topic_counts(self) -> dict[str, int]:
        """Number of readable messages per topic."""
        counts: dict[str, int] = {}
        for m in self.messages:
            counts[m.topic] = counts.get(m.topic, 0) + 1
        return counts

    def topic_bytes(self) -> dict[str, int]:
        """Total message payload bytes per topic."""
        out: dict[str, int] = {}
        for m in self.messages:
            out[m.topic] = out.get(m.topic, 0) + len(m.data)
        return out

    def _warn_values(self, before: int, what: str) -> None:
        new = [p for p in self.problem_list[before:] if p.kind not in FILE_KINDS]
        if new:
            counts = count_kinds(new)
            warnings.warn(f"{self.path}: {len(new)} bad values skipped in {what} "
                          f"({', '.join(f'{k}: {n}' for k, n in counts.items())}); e.g. {new[0]}",
                          LogValueWarning, stacklevel=3)

    def _read_ground_truth(self) -> Scene | None:
        if not self._ground_truth_read:
            self._ground_truth_read = True
            before = len(self.problem_list)
            for m in self.iter_raw(topics.GROUND_TRUTH):
                d = self._decode_json(m)
                if d is None:
                    continue
                try:
                    self._ground_truth = decode_scene(d, self.problem_list, self.limits)
                    break
                except BadMessageError as e:
                    self._problem(e.kind, f"ground truth refused: {e.detail}", m.topic, m.sequence)
            self._warn_values(before, "the ground truth")
        return self._ground_truth

    @property
    def ground_truth(self) -> Scene:
        """The room's ground truth (a :class:`inc3d.graph.Scene`); bad objects and relations
        of it are skipped and counted. Raises :class:`LogError` when there is none."""
        gt = self._read_ground_truth()
        if gt is None:
            raise LogError(f"{self.path}: no readable ground truth on {topics.GROUND_TRUTH}")
        return gt

    def updates(self) -> list[ReceivedUpdate]:
        """All delivered updates in arrival order (ties broken by send counter), with every value
        checked: bad objects and relations are skipped, bad messages refused, an object id
        already delivered by an earlier arrival skipped, and, when the log has a ground truth and
        is an oracle log (node id = object id), objects and relation ends that are not in it skipped; each counted in :attr:`problem_list`."""
        if self._updates is None:
            gt = self._read_ground_truth()
            before = len(self.problem_list)
            out = []
            for m in self.iter_raw(topics.UPDATES):
                d = self._decode_json(m)
                if d is None:
                    continue
                try:
                    update, sequence, _ = decode_update(d, self.problem_list, self.limits)
                except BadMessageError as e:
                    self._problem(e.kind, f"update refused: {e.detail}", m.topic, m.sequence)
                    continue
                out.append(ReceivedUpdate(update, int(m.publish_time_ns), int(m.log_time_ns), sequence))
            out.sort(key=lambda r: (r.arrival_time_ns, r.sequence))
            perception = self.config.get("perception")
            rendered = isinstance(perception, dict) and perception.get("mode") == "rendered"
            # a rendered robot numbers its nodes itself: they are paired through the diagnostics,
            # so only an oracle log's node ids must be ground-truth ids
            gt_ids = None if gt is None or rendered else {o.id for o in gt.objects}
            screened = screen_updates([r.update for r in out], [r.sequence for r in out], gt_ids, self.problem_list,
                                      topics.UPDATES)
            self._updates = [r if u is r.update else r._replace(update=u) for r, u in zip(out, screened)]
            self._warn_values(before, "the updates")
        return list(self._updates)

    def iter_updates(self) -> Iterator[ReceivedUpdate]:
        """Yield :class:`ReceivedUpdate` in arrival order."""
        yield from self.updates()

    def link_stats(self) -> list[dict]:
        """Per-update link statistics (delivered and lost), sorted by send counter; a record
        whose sequence, byte counts or lost flag are not of the documented types is refused."""
        if self._link_stats is None:
            before = len(self.problem_list)
            out = []
            for m in self.iter_raw(topics.LINK_STATS):
                d = self._decode_json(m)
                if d is None:
                    continue
                try:
                    out.append(check_link_stats(d))
                except BadMessageError as e:
                    self._problem(e.kind, f"link statistics refused: {e.detail}", m.topic, m.sequence)
            self._link_stats = sorted(out, key=lambda d: d["sequence"])
            self._warn_values(before, "the link statistics")
        return list(self._link_stats)

    def stream_frames(self) -> dict[str, dict[str, np.ndarray]]:
        """Comparison streams: name -> per-frame arrays (``send_time_ns``, ``arrival_time_ns``
        with -1 for lost frames, ``frame_bytes``, ``wire_bytes``, ``packets``, ``lost``), plus
        ``rate_hz`` (0-d array). A batch whose arrays are not of the documented types and one
        length is refused (``bad_field``)."""
        parts: dict[str, list[dict]] = {}
        keys = ("send_time_ns", "frame_bytes", "wire_bytes", "packets", "lost", "arrival_time_ns")
        for m in self.iter_raw(topics.STREAM_FRAMES):
            d = self._decode_json(m)
            if d is None:
                continue
            try:
                if not isinstance(d.get("stream"), str):
                    raise BadMessageError("bad_field", f"stream must be a string, got {d.get('stream')!r}")
                first = d.get("first_frame")
                if isinstance(first, bool) or not isinstance(first, int) or first < 0:
                    raise BadMessageError("bad_field", f"first_frame must be an integer >= 0, got {first!r}")
                lengths = {k: len(d[k]) if isinstance(d.get(k), list) else None for k in keys}
                if None in lengths.values() or len(set(lengths.values())) != 1:
                    raise BadMessageError("bad_field", f"frame arrays must be lists of one length, got {lengths}")
                for k in keys[:4]:  # type sets, not per-element isinstance: batches are long
                    if not set(map(type, d[k])) <= {int} or (d[k] and min(d[k]) < 0):
                        raise BadMessageError("bad_field", f"{k} must be integers >= 0")
                if not set(map(type, d["lost"])) <= {bool}:
                    raise BadMessageError("bad_field", "lost must be booleans")
                if not set(map(type, d["arrival_time_ns"])) <= {int, type(None)}:
                    raise BadMessageError("bad_field", "arrival_time_ns must be integers or null")
            except BadMessageError as e:
                self._problem(e.kind, f"stream frames refused: {e.detail}", m.topic, m.sequence)
                continue
            parts.setdefault(d["stream"], []).append(d)
        out = {}
        for name, batches in parts.items():
            batches.sort(key=lambda d: d["first_frame"])
            arrays = {}
            for key, dtype in (("send_time_ns", np.int64), ("frame_bytes", np.int64), ("wire_bytes", np.int64),
                               ("packets", np.int64), ("lost", bool)):
                arrays[key] = np.array([v for b in batches for v in b[key]], dtype=dtype)
            arrays["arrival_time_ns"] = np.array(
                [-1 if v is None else v for b in batches for v in b["arrival_time_ns"]], dtype=np.int64)
            rate = batches[0].get("rate_hz", 0.0)
            arrays["rate_hz"] = np.array(float(rate) if isinstance(rate, (int, float)) and not isinstance(rate, bool)
                                         else 0.0)
            out[name] = arrays
        return out

    def perception_nodes(self) -> list[dict]:
        """Per-node perception diagnostics (``teleop_sim.NodeDiagnostic`` dicts) in emission order;
        empty for an oracle or version-1 log."""
        out = [d for m in self.iter_raw(topics.PERCEPTION_NODES) if (d := self._decode_json(m)) is not None]
        return sorted(out, key=lambda d: (d.get("emit_time_ns", 0), d.get("node_id", 0)))

    def perception_frames(self) -> dict[str, np.ndarray]:
        """The robot's processed frames: ``index`` (F,) int64, ``time_ns`` (F,) int64, ``true_pose``
        and ``est_pose`` (F, 3) float64 (x, y m, yaw rad), ``skipped`` (F,) object (None or the
        reason); every array empty for an oracle or version-1 log."""
        batches = [d for m in self.iter_raw(topics.PERCEPTION_FRAMES) if (d := self._decode_json(m)) is not None]
        batches.sort(key=lambda d: d.get("first_frame", 0))
        try:
            return {"index": np.array([v for b in batches for v in b["index"]], dtype=np.int64),
                    "time_ns": np.array([v for b in batches for v in b["time_ns"]], dtype=np.int64),
                    "true_pose": np.array([v for b in batches for v in b["true_pose"]], dtype=np.float64).reshape(-1, 3),
                    "est_pose": np.array([v for b in batches for v in b["est_pose"]], dtype=np.float64).reshape(-1, 3),
                    "skipped": np.array([v for b in batches for v in b["skipped"]], dtype=object)}
        except (KeyError, TypeError, ValueError) as e:
            self._problem("bad_field", f"perception frames refused: {type(e).__name__}: {e}", topics.PERCEPTION_FRAMES)
            return {"index": np.zeros(0, np.int64), "time_ns": np.zeros(0, np.int64),
                    "true_pose": np.zeros((0, 3)), "est_pose": np.zeros((0, 3)), "skipped": np.zeros(0, object)}

    def time_range_ns(self) -> tuple[int, int]:
        """(first, last) log_time over all messages, integer nanoseconds."""
        if not self.messages:
            return 0, 0
        times = [m.log_time_ns for m in self.messages]
        return min(times), max(times)
