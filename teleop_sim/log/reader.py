"""Reader of session logs: CRC and version checks, arrival-ordered updates, partial recovery.

:class:`LogReader` reads the whole file once, record by record, with a non-seeking
:class:`mcap.stream_reader.StreamReader` (``validate_crcs=True``), so it needs no summary section:

- a chunk whose CRC fails, or whose records cannot be parsed, is skipped and counted in
  :attr:`LogReader.problems`; so is a message that is not valid JSON of its schema;
- a truncated file (crash, copy cut short) yields the messages of its complete chunks, with a
  :class:`~teleop_sim.log.errors.LogRecoveryWarning` that says what was recovered;
- a file with no session metadata and no messages raises
  :class:`~teleop_sim.log.errors.LogCorruptError`; a log of another format or of an unknown
  format version raises :class:`~teleop_sim.log.errors.LogVersionError`.
"""

from __future__ import annotations

import io
import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, NamedTuple

import numpy as np
from mcap.records import Attachment, Channel, Chunk, DataEnd, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from inc3d.graph import IncrementalUpdate, Scene
from teleop_sim.log import topics
from teleop_sim.log.errors import LogCorruptError, LogError, LogRecoveryWarning, LogVersionError
from teleop_sim.log.schemas import decode_scene, decode_update, loads, validate_message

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


#: The 8 bytes every MCAP file starts with.
MCAP_MAGIC = b"\x89MCAP0\r\n"


class LogReader:
    """Reads a session log written by :class:`teleop_sim.log.writer.SessionWriter` (or any MCAP
    file following ``docs/log_format.md``).

    Args:
        path: the ``.mcap`` file.
        validate_schema: also validate every message against its JSON Schema (slower); a message
            that fails counts as a problem and is skipped.

    Attributes:
        metadata: the raw session metadata (str -> str).
        config: the session metadata with JSON values decoded and ``seed``/``format_version`` as ints.
        problems: number of unreadable chunks, failed CRCs and malformed messages.
        truncated: True when the file ended before its footer.
        recovered: human-readable notes on what was skipped or recovered.
        messages: every readable message, in file order.
        attachments: MCAP attachments by name -> ``(media_type, bytes)`` (a rendered session's
            sample frame, :data:`teleop_sim.log.topics.SAMPLE_ATTACHMENTS`).
    """

    def __init__(self, path: str | os.PathLike, validate_schema: bool = False):
        self.path = Path(path)
        if not self.path.is_file():
            raise LogError(f"no log file at {self.path}")
        self.validate_schema = validate_schema
        self.problems = 0
        self.truncated = False
        self.recovered: list[str] = []
        self.metadata: dict[str, str] = {}
        self.header: Header | None = None
        self.messages: list[RawMessage] = []
        self.attachments: dict[str, tuple[str, bytes]] = {}
        self.schemas: dict[str, tuple[str, str]] = {}  # topic -> (schema name, schema encoding)
        self.encodings: dict[str, str] = {}  # topic -> message encoding
        self._read()
        self.config = self._parse_config()
        self._ground_truth: Scene | None = None
        self._updates: list[ReceivedUpdate] | None = None

    # -- low level ------------------------------------------------------------------------------
    def _problem(self, note: str) -> None:
        self.problems += 1
        self.recovered.append(note)

    def _read(self) -> None:
        data = self.path.read_bytes()
        if not data.startswith(MCAP_MAGIC):
            raise LogCorruptError(self.path, f"not an MCAP file: expected it to start with {MCAP_MAGIC!r}, "
                                             f"got {data[:len(MCAP_MAGIC)]!r} ({len(data)} bytes in all)")
        reader = StreamReader(io.BytesIO(data), emit_chunks=True, validate_crcs=True)
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        pending: list[Message] = []
        chunks_ok = chunks_bad = 0
        footer = False
        records = reader.records
        while True:
            try:
                record = next(records)
            except StopIteration:
                break
            except Exception as e:  # truncation or damage outside chunks ends the stream
                name = type(e).__name__
                if name == "InvalidMagic" and self.header is None:
                    raise LogCorruptError(self.path, f"not an MCAP file ({e})") from None
                if name == "CRCValidationError":
                    footer = True  # the stream stops at the data-end record; the data was all read
                    self._problem(f"data section CRC mismatch ({e})")
                else:
                    self.truncated = True
                    self._problem(f"file ends or is damaged after {chunks_ok} complete chunks ({name}: {e})")
                break
            if isinstance(record, Header):
                self.header = record
            elif isinstance(record, Chunk):
                try:
                    inner = breakup_chunk(record, validate_crc=True)
                except Exception as e:
                    chunks_bad += 1
                    self._problem(f"chunk {chunks_ok + chunks_bad} skipped ({type(e).__name__}: {e})")
                    continue
                chunks_ok += 1
                for r in inner:
                    if isinstance(r, Schema):
                        schemas[r.id] = r
                    elif isinstance(r, Channel):
                        channels[r.id] = r
                    elif isinstance(r, Message):
                        pending.append(r)
            elif isinstance(r := record, Schema):
                schemas[r.id] = r
            elif isinstance(r, Channel):
                channels[r.id] = r
            elif isinstance(r, Message):
                pending.append(r)
            elif isinstance(r, Attachment):
                self.attachments[r.name] = (r.media_type, bytes(r.data))
            elif isinstance(r, Metadata):
                if r.name == topics.SESSION_METADATA:
                    self.metadata = dict(r.metadata)
            elif isinstance(r, (DataEnd, Footer)):
                footer = footer or isinstance(r, Footer)
        if not footer and not self.truncated:
            self.truncated = True
            self._problem("file has no footer")
        # Our writer registers the channels in TOPICS order (ids 1..n); a log whose first chunk
        # (which holds them) was lost can still be decoded by that rule.
        fallback = {i + 1: t for i, t in enumerate(topics.TOPICS)}
        ours = self.header is not None and self.header.library == "teleop_sim"
        unknown = 0
        for m in pending:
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
                unknown += 1
                continue
            self.messages.append(RawMessage(topic, m.log_time, m.publish_time, m.sequence, bytes(m.data)))
        if unknown:
            self._problem(f"{unknown} messages on unknown channels skipped")
        if not self.metadata and not self.messages:
            raise LogCorruptError(self.path, "; ".join(self.recovered) or "no session metadata and no messages")
        if self.problems:
            counts = self.topic_counts()
            warnings.warn(
                f"{self.path}: damaged log, recovered {len(self.messages)} messages "
                f"({', '.join(f'{t}: {n}' for t, n in counts.items()) or 'none'}) from {chunks_ok} readable chunks; "
                f"{'; '.join(self.recovered)}",
                LogRecoveryWarning, stacklevel=3)

    def _parse_config(self) -> dict:
        md = self.metadata
        if not md:
            self._problem("session metadata missing")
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
                    self._problem(f"metadata {key!r} is not JSON")
        if "seed" in md:
            try:
                config["seed"] = int(md["seed"])
            except ValueError:
                self._problem(f"metadata seed {md['seed']!r} is not an integer")
        return config

    # -- messages -------------------------------------------------------------------------------
    def iter_raw(self, topic: str) -> Iterator[RawMessage]:
        """Stored messages of one topic, in file order."""
        return (m for m in self.messages if m.topic == topic)

    def _decode_json(self, m: RawMessage) -> dict | None:
        try:
            d = loads(m.data)
            if not isinstance(d, dict):
                raise ValueError("not a JSON object")
            if self.validate_schema:
                validate_message(topics.SCHEMA_NAMES[m.topic], d)
            return d
        except Exception as e:
            self._problem(f"malformed message on {m.topic} (sequence {m.sequence}): {type(e).__name__}: {e}")
            return None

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

    @property
    def ground_truth(self) -> Scene:
        """The room's ground truth (a :class:`inc3d.graph.Scene`)."""
        if self._ground_truth is None:
            for m in self.iter_raw(topics.GROUND_TRUTH):
                d = self._decode_json(m)
                if d is None:
                    continue
                try:
                    self._ground_truth = decode_scene(d)
                    break
                except Exception as e:
                    self._problem(f"malformed ground truth: {type(e).__name__}: {e}")
            if self._ground_truth is None:
                raise LogError(f"{self.path}: no readable ground truth on {topics.GROUND_TRUTH}")
        return self._ground_truth

    def updates(self) -> list[ReceivedUpdate]:
        """All delivered updates in arrival order (ties broken by send counter)."""
        if self._updates is None:
            out = []
            for m in self.iter_raw(topics.UPDATES):
                d = self._decode_json(m)
                if d is None:
                    continue
                try:
                    update, sequence, _ = decode_update(d)
                except Exception as e:
                    self._problem(f"malformed update (sequence {m.sequence}): {type(e).__name__}: {e}")
                    continue
                out.append(ReceivedUpdate(update, int(m.publish_time_ns), int(m.log_time_ns), sequence))
            out.sort(key=lambda r: (r.arrival_time_ns, r.sequence))
            self._updates = out
        return list(self._updates)

    def iter_updates(self) -> Iterator[ReceivedUpdate]:
        """Yield :class:`ReceivedUpdate` in arrival order."""
        yield from self.updates()

    def link_stats(self) -> list[dict]:
        """Per-update link statistics (delivered and lost), sorted by send counter."""
        out = [d for m in self.iter_raw(topics.LINK_STATS) if (d := self._decode_json(m)) is not None]
        return sorted(out, key=lambda d: d.get("sequence", 0))

    def stream_frames(self) -> dict[str, dict[str, np.ndarray]]:
        """Comparison streams: name -> per-frame arrays (``send_time_ns``, ``arrival_time_ns``
        with -1 for lost frames, ``frame_bytes``, ``wire_bytes``, ``packets``, ``lost``), plus
        ``rate_hz`` (0-d array)."""
        parts: dict[str, list[dict]] = {}
        for m in self.iter_raw(topics.STREAM_FRAMES):
            d = self._decode_json(m)
            if d is not None and "stream" in d:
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
            arrays["rate_hz"] = np.array(batches[0].get("rate_hz", 0.0))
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
            self._problem(f"malformed perception frames: {type(e).__name__}: {e}")
            return {"index": np.zeros(0, np.int64), "time_ns": np.zeros(0, np.int64),
                    "true_pose": np.zeros((0, 3)), "est_pose": np.zeros((0, 3)), "skipped": np.zeros(0, object)}

    def time_range_ns(self) -> tuple[int, int]:
        """(first, last) log_time over all messages, integer nanoseconds."""
        if not self.messages:
            return 0, 0
        times = [m.log_time_ns for m in self.messages]
        return min(times), max(times)
