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
from pathlib import Path

from mcap.writer import CompressionType, Writer

from teleop_sim.log import topics
from teleop_sim.log.errors import LogUsageError
from teleop_sim.log.schemas import schema_bytes

#: Chunk compressions by name.
COMPRESSIONS: dict[str, CompressionType] = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE}
PARTIAL_SUFFIX = ".partial"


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
        self._mcap = Writer(self._file, chunk_size=int(chunk_size), compression=COMPRESSIONS[compression],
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
