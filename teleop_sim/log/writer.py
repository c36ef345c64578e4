"""Atomic, zstd-chunked, CRC-protected writer of session logs.

The file is written to ``NAME.partial`` and renamed onto ``NAME`` only by :meth:`SessionWriter.close`
(``os.replace``, atomic on POSIX), so a crash or Ctrl-C never leaves a half-written file under the
final name. Used as a context manager, an exception (KeyboardInterrupt included) removes the
partial file.

The mcap :class:`mcap.writer.Writer` is not a context manager; this class owns its lifetime.
Output bytes are deterministic: the same calls in the same order give the same file.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

from mcap.records import MessageIndex
from mcap.writer import CompressionType, Writer

from teleop_sim.log import topics
from teleop_sim.log.errors import LogUsageError
from teleop_sim.log.schemas import schema_bytes

try:  # a private module of mcap: without it the stock (slower, same-bytes) path is used
    from mcap._chunk_builder import ChunkBuilder
except ImportError:  # pragma: no cover
    ChunkBuilder = None

#: Chunk compressions by name.
COMPRESSIONS: dict[str, CompressionType] = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE}
PARTIAL_SUFFIX = ".partial"

#: MCAP Message record head: opcode 0x05, record length, channel id, sequence, log time, publish time.
_MESSAGE_HEAD = struct.Struct("<BQHIQQ")
_MESSAGE_OPCODE = 0x05
_MESSAGE_FIXED = 2 + 4 + 8 + 8
_MESSAGE_INDEX_OPCODE = 0x07


class _MessageIndex(MessageIndex):
    """mcap's MessageIndex record, written with one ``struct`` call for all its entries (same bytes)."""

    def write(self, stream) -> None:
        stream.start_record(_MESSAGE_INDEX_OPCODE)
        stream.write2(self.channel_id)
        stream.write4(len(self.records) * 16)
        stream.write(struct.pack(f"<{2 * len(self.records)}Q", *(v for r in self.records for v in r)))
        stream.finish_record()


class _FastWriter(Writer):
    """mcap's :class:`~mcap.writer.Writer` with a faster :meth:`add_message` (same bytes).

    The stock method builds a ``Message`` record object and writes it field by field through a
    seekable buffer (about 10 us a message); this one updates the same statistics, chunk index
    and chunk buffer and packs the record head in one ``struct`` call (and each chunk's message
    indexes in one call per channel). It reaches the stock
    writer's private state, so it checks at construction that the state looks as expected and
    otherwise falls back to the stock method (slower, identical bytes);
    tests/test_log.py compares the two byte for byte.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        cb = getattr(self, "_Writer__chunk_builder", None)
        buf = getattr(getattr(cb, "record_writer", None), "_buffer", None)
        self._fast = (ChunkBuilder is not None and type(cb) is ChunkBuilder and hasattr(buf, "tell") and hasattr(buf, "write")
                      and isinstance(getattr(self, "_Writer__chunk_size", None), int)
                      and hasattr(self, "_Writer__statistics") and hasattr(self, "_Writer__finalize_chunk"))

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int, sequence: int = 0):
        if not self._fast:
            return super().add_message(channel_id, log_time, data, publish_time, sequence)
        st = self._Writer__statistics
        if st.message_count == 0:
            st.message_start_time = log_time
        else:
            st.message_start_time = min(log_time, st.message_start_time)
        st.message_end_time = max(log_time, st.message_end_time)
        st.channel_message_counts[channel_id] += 1
        st.message_count += 1
        cb = self._Writer__chunk_builder
        if cb.num_messages == 0:
            cb.message_start_time = log_time
        else:
            cb.message_start_time = min(cb.message_start_time, log_time)
        cb.message_end_time = max(cb.message_end_time, log_time)
        index = cb.message_indices.get(channel_id)
        if not index:
            index = cb.message_indices[channel_id] = _MessageIndex(channel_id=channel_id, records=[])
        buf = cb.record_writer._buffer  # re-read: the builder swaps buffers when a chunk ends
        index.records.append((log_time, buf.tell()))
        cb.num_messages += 1
        buf.write(_MESSAGE_HEAD.pack(_MESSAGE_OPCODE, _MESSAGE_FIXED + len(data), channel_id, sequence, log_time,
                                     publish_time))
        buf.write(data)
        if buf.tell() > self._Writer__chunk_size:
            self._Writer__finalize_chunk()


class SessionWriter:
    """Writes one session log.

    Args:
        path: final file name (``.mcap``); parent directories are created.
        chunk_size: target uncompressed chunk size in bytes (smaller chunks lose less on truncation).
        compression: ``"zstd"`` (default) or ``"none"``.

    Usage::

        with SessionWriter("logs/s.mcap") as w:
            w.write_metadata({...})
            w.write(topics.UPDATES, data, log_time_ns=..., publish_time_ns=..., sequence=...)
        # renamed onto logs/s.mcap here; on an exception the partial file is removed
    """

    def __init__(self, path: str | os.PathLike, chunk_size: int = 256 * 1024, compression: str = "zstd"):
        if compression not in COMPRESSIONS:
            raise ValueError(f"unknown compression {compression!r}; expected one of: {', '.join(COMPRESSIONS)}")
        if compression == "zstd":
            import zstandard  # noqa: F401  (fail here, not halfway through a file)
        if int(chunk_size) <= 0:
            raise ValueError(f"chunk_size must be > 0 bytes, got {chunk_size}")
        self.path = Path(path)
        self.partial_path = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.partial_path, "wb")
        self._mcap = _FastWriter(self._file, chunk_size=int(chunk_size), compression=COMPRESSIONS[compression],
                            enable_crcs=True, enable_data_crcs=True)
        self._mcap.start(profile=topics.PROFILE, library="teleop_sim")
        self._channels: dict[str, int] = {}
        for topic, schema_name in topics.SCHEMA_NAMES.items():
            sid = self._mcap.register_schema(schema_name, topics.SCHEMA_ENCODING, schema_bytes(schema_name))
            self._channels[topic] = self._mcap.register_channel(topic, topics.MESSAGE_ENCODING, sid)
        self._open = True
        self._metadata_written = False
        self.message_count = 0

    def write_metadata(self, metadata: dict[str, str], name: str = topics.SESSION_METADATA) -> None:
        """Write a metadata record (string keys and values); the session record goes first."""
        self._check_open()
        bad = {k: type(v).__name__ for k, v in metadata.items() if not isinstance(k, str) or not isinstance(v, str)}
        if bad:
            raise LogUsageError(f"metadata values must be strings, got {bad}")
        self._mcap.add_metadata(name, dict(metadata))
        self._metadata_written = True

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int, sequence: int = 0) -> None:
        """Write one message.

        Args:
            topic: one of :data:`teleop_sim.log.topics.TOPICS`.
            data: the JSON-encoded message.
            log_time_ns: integer nanosecond timestamp (operator arrival for updates).
            publish_time_ns: integer nanosecond timestamp (robot send time for updates).
            sequence: robot send counter (uint32).
        """
        self._check_open()
        try:
            channel = self._channels[topic]
        except KeyError:
            raise LogUsageError(f"unknown topic {topic!r}; expected one of: {', '.join(topics.TOPICS)}") from None
        if log_time_ns < 0 or publish_time_ns < 0:
            raise LogUsageError(f"timestamps must be >= 0 ns, got log_time {log_time_ns}, publish_time {publish_time_ns}")
        self._mcap.add_message(channel, log_time=int(log_time_ns), data=data, publish_time=int(publish_time_ns),
                               sequence=int(sequence) & 0xFFFFFFFF)
        self.message_count += 1

    def write_attachment(self, name: str, data: bytes, media_type: str, log_time_ns: int = 0) -> None:
        """Write an MCAP attachment (e.g. a sample camera frame as PNG).

        Args:
            name: attachment name (see :data:`teleop_sim.log.topics.SAMPLE_ATTACHMENTS`).
            data: the file's bytes.
            media_type: MIME type (``image/png``).
            log_time_ns: integer nanosecond timestamp the attachment belongs to; also its create time
                (no wall-clock time in the file: same inputs, same bytes).
        """
        self._check_open()
        if not isinstance(name, str) or not name:
            raise LogUsageError(f"attachment name must be a non-empty string, got {name!r}")
        if not isinstance(data, (bytes, bytearray)):
            raise LogUsageError(f"attachment {name!r}: data must be bytes, got {type(data).__name__}")
        if log_time_ns < 0:
            raise LogUsageError(f"attachment {name!r}: log_time must be >= 0 ns, got {log_time_ns}")
        self._mcap.add_attachment(create_time=int(log_time_ns), log_time=int(log_time_ns), name=name,
                                  media_type=media_type, data=bytes(data))

    def close(self) -> Path:
        """Finish the file (summary, footer), flush it to disk and rename it onto the final name."""
        self._check_open()
        if not self._metadata_written:
            self.abort()
            raise LogUsageError("a session log needs its session metadata; call write_metadata() first")
        self._mcap.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.replace(self.partial_path, self.path)
        self._open = False
        return self.path

    def abort(self) -> None:
        """Close and delete the partial file; the final name is left untouched."""
        if not self._open:
            return
        self._open = False
        try:
            self._file.close()
        finally:
            if self.partial_path.exists():
                self.partial_path.unlink()

    def _check_open(self):
        if not self._open:
            raise LogUsageError(f"writer for {self.path} is closed")

    def __enter__(self) -> "SessionWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self.abort()
        elif self._open:
            self.close()
