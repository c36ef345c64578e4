"""Record-level reading of an MCAP file that keeps every intact record around damage.

:func:`scan_mcap` walks the data section record by record (each chunk's CRC checked, its records
parsed). Where the bytes at the current position are no readable record (a hole of zeroed bytes,
flipped bytes, a cut), it **resynchronises** on the next good record and reports the skipped range:

- when the summary section is present and its CRC holds, the next good record is found through
  the summary's **chunk index** (and metadata index): the reader jumps to the next indexed chunk
  and checks it;
- otherwise it **searches forward** for the next position holding a valid record: a chunk
  (opcode 0x06 with a plausible length and compression whose records decompress and match the
  chunk's CRC), a metadata record (0x0C that parses to exactly its length) or the data-end record
  (an attachment after damage is found through the summary's attachment index only).

The summary never overrides the records it describes: schemas and channels come from the data
section first (the summary only fills in ids the data section lost), a summary that fails its CRC
is ignored (``summary_crc``), and one whose statistics disagree with an undamaged data section is
reported (``summary_mismatch``). A file that ends inside a record, or without footer, is
``truncated``. MCAP layout reference: https://mcap.dev/spec.
"""

from __future__ import annotations

import io
import re
import struct
import zlib
from dataclasses import dataclass, field

from mcap.data_stream import ReadDataStream
from mcap.records import (Attachment, Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message, MessageIndex,
                          Metadata, MetadataIndex, Schema, Statistics, SummaryOffset, AttachmentIndex)
from mcap.stream_reader import breakup_chunk

from teleop_sim.log.problems import LogProblem

#: The 8 bytes every MCAP file starts (and a complete one ends) with.
MCAP_MAGIC = b"\x89MCAP0\r\n"

#: Records of the data section, by opcode.
_DATA_RECORDS = {0x01: Header, 0x03: Schema, 0x04: Channel, 0x05: Message, 0x06: Chunk, 0x07: MessageIndex,
                 0x09: Attachment, 0x0C: Metadata, 0x0F: DataEnd}
#: Records of the summary section, by opcode.
_SUMMARY_RECORDS = {0x03: Schema, 0x04: Channel, 0x08: ChunkIndex, 0x0A: AttachmentIndex, 0x0B: Statistics,
                    0x0D: MetadataIndex, 0x0E: SummaryOffset}
_FOOTER_BYTES = 1 + 8 + 20  # opcode, length, summary_start, summary_offset_start, summary_crc
_CANDIDATE = re.compile(rb"[\x06\x0c\x0f]")
_COMPRESSIONS = (b"", b"zstd", b"lz4")
_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")


class _Bad(Exception):
    """The bytes at a position are no readable record (``chunk``: a chunk that failed its CRC)."""

    def __init__(self, reason: str, past_end: bool = False, chunk: bool = False):
        super().__init__(reason)
        self.reason, self.past_end, self.chunk = reason, past_end, chunk


@dataclass
class Summary:
    """The parts of a summary section whose CRC holds."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    statistics: Statistics | None = None
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_offsets: list[int] = field(default_factory=list)
    attachment_offsets: list[int] = field(default_factory=list)
    start: int = 0  # offset of the summary section (the data section ends 13 bytes earlier)


@dataclass
class ScanResult:
    """What :func:`scan_mcap` read.

    Attributes:
        header: the MCAP header, or None when unreadable.
        metadata: metadata records in file order.
        attachments: attachment records in file order.
        schemas, channels: from the data section (chunks and top level), by id.
        messages: every message of every readable chunk (and top-level message), in file order.
        chunks: (offset, end) of each chunk read.
        problems: what was skipped (file-level kinds of :mod:`teleop_sim.log.problems`).
        truncated: the file ends inside a record or has no footer.
        damaged: some bytes of the data section could not be read (truncation included).
        summary: the summary when present and its CRC holds, else None.
        used_index: damage was resynchronised through the summary's chunk index.
    """

    header: Header | None = None
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    chunks: list[tuple[int, int]] = field(default_factory=list)
    problems: list[LogProblem] = field(default_factory=list)
    truncated: bool = False
    damaged: bool = False
    summary: Summary | None = None
    used_index: bool = False


def _record_at(data: bytes, pos: int, limit: int, records=_DATA_RECORDS):
    """(record, inner records or None, end offset) of the record at ``pos``; raises :class:`_Bad`."""
    if pos + 9 > limit:
        raise _Bad(f"{limit - pos} bytes left, fewer than a record head", past_end=True)
    opcode = data[pos]
    (length,) = _U64.unpack_from(data, pos + 1)
    cls = records.get(opcode)
    if cls is None:
        raise _Bad(f"opcode 0x{opcode:02x} is no record of this section")
    end = pos + 9 + length
    if end > limit:
        raise _Bad(f"{cls.__name__} record of {length} bytes runs past the end ({limit - pos - 9} bytes left)",
                   past_end=True)
    stream = ReadDataStream(io.BytesIO(data[pos + 9:end]))
    try:
        record = cls.read(stream, length) if cls is Message else cls.read(stream)
    except Exception as e:  # noqa: BLE001 - any parse failure means these bytes are no record
        raise _Bad(f"{cls.__name__} record does not parse ({type(e).__name__}: {e})") from None
    exact = cls in (Chunk, Metadata, DataEnd)  # records whose last field ends the record
    if stream.count > length or (exact and stream.count != length):
        raise _Bad(f"{cls.__name__} record fills {stream.count} of the {length} bytes its length field gives",
                   chunk=cls is Chunk)
    inner = None
    if cls is Chunk:
        if record.compression == "" and len(record.data) != record.uncompressed_size:
            raise _Bad(f"uncompressed chunk holds {len(record.data)} bytes, its header says "
                       f"{record.uncompressed_size}", chunk=True)
        try:
            inner = breakup_chunk(record, validate_crc=True)
        except Exception as e:  # noqa: BLE001 - CRC, decompression or inner-record failure
            raise _Bad(f"chunk of {length} bytes fails ({type(e).__name__}: {e})", chunk=True) from None
    return record, inner, end


def _plausible(data: bytes, pos: int, limit: int) -> bool:
    """Cheap test that a chunk, metadata or data-end record may start at ``pos`` (before parsing)."""
    if pos + 9 > limit:
        return False
    opcode = data[pos]
    (length,) = _U64.unpack_from(data, pos + 1)
    if pos + 9 + length > limit:
        return False
    if opcode == 0x0F:
        return length == 4
    if opcode == 0x0C:
        return length >= 8 and _U32.unpack_from(data, pos + 9)[0] <= length - 8
    # chunk: 3 u64 times/size, u32 crc, u32 compression length, compression, u64 records length
    if length < 40:
        return False
    (clen,) = _U32.unpack_from(data, pos + 9 + 28)
    if clen > 4 or 40 + clen > length or data[pos + 9 + 32:pos + 9 + 32 + clen] not in _COMPRESSIONS:
        return False
    (rlen,) = _U64.unpack_from(data, pos + 9 + 32 + clen)
    return rlen == length - 40 - clen


def _resync(data: bytes, start: int, limit: int, targets: list[int] | None):
    """The first good record after ``start``: (position, parsed) or (limit, None)."""
    if targets is not None:
        for t in targets:
            if start < t < limit:
                try:
                    return t, _record_at(data, t, limit)
                except _Bad:
                    continue
    for m in _CANDIDATE.finditer(data, start, limit):
        p = m.start()
        if _plausible(data, p, limit):
            try:
                return p, _record_at(data, p, limit)
            except _Bad:
                continue
    return limit, None


def _footer(data: bytes) -> Footer | None:
    pos = len(data) - len(MCAP_MAGIC) - _FOOTER_BYTES
    if pos < len(MCAP_MAGIC) or not data.endswith(MCAP_MAGIC) or data[pos] != 0x02:
        return None
    if _U64.unpack_from(data, pos + 1)[0] != 20:
        return None
    summary_start, summary_offset_start = struct.unpack_from("<QQ", data, pos + 9)
    (crc,) = _U32.unpack_from(data, pos + 25)
    return Footer(summary_start, summary_offset_start, crc)


def _read_summary(data: bytes, footer: Footer, out: ScanResult) -> Summary | None:
    footer_pos = len(data) - len(MCAP_MAGIC) - _FOOTER_BYTES
    start = footer.summary_start
    if start == 0:
        return None
    if not len(MCAP_MAGIC) < start <= footer_pos:
        out.problems.append(LogProblem("summary_crc", f"the footer's summary start {start} lies outside the file "
                                                      f"(footer at {footer_pos}); summary ignored", offset=footer_pos))
        return None
    if footer.summary_crc != 0:
        actual = zlib.crc32(data[start:footer_pos + 1 + 8 + 16])
        if actual != footer.summary_crc:
            out.problems.append(LogProblem(
                "summary_crc", f"summary section CRC is {actual:#010x}, the footer says {footer.summary_crc:#010x}; "
                               f"the summary is ignored and the records are read instead", offset=start))
            return None
    summary = Summary(start=start)
    end = footer.summary_offset_start if start <= footer.summary_offset_start <= footer_pos else footer_pos
    pos = start
    try:
        while pos < end:
            record, _, pos = _record_at(data, pos, end, _SUMMARY_RECORDS)
            if isinstance(record, Schema):
                summary.schemas[record.id] = record
            elif isinstance(record, Channel):
                summary.channels[record.id] = record
            elif isinstance(record, Statistics):
                summary.statistics = record
            elif isinstance(record, ChunkIndex):
                summary.chunk_indexes.append(record)
            elif isinstance(record, MetadataIndex):
                summary.metadata_offsets.append(record.offset)
            elif isinstance(record, AttachmentIndex):
                summary.attachment_offsets.append(record.offset)
    except _Bad as e:
        out.problems.append(LogProblem("summary_unreadable", f"summary record at offset {pos} does not parse "
                                                             f"({e.reason}); summary ignored", offset=pos))
        return None
    return summary


def scan_mcap(data: bytes) -> ScanResult:
    """Read every intact record of an MCAP file held in ``data`` (see the module docstring).

    The caller has checked that ``data`` starts with :data:`MCAP_MAGIC`.
    """
    out = ScanResult()
    footer = _footer(data)
    summary = _read_summary(data, footer, out) if footer is not None else None
    out.summary = summary
    limit = len(data)
    targets = None
    if summary is not None:
        limit = summary.start
        targets = sorted({c.chunk_start_offset for c in summary.chunk_indexes} | set(summary.metadata_offsets)
                         | set(summary.attachment_offsets) | {summary.start - 13})
    pos = len(MCAP_MAGIC)
    data_end = None
    parsed = None
    while pos < limit:
        if parsed is None:
            try:
                parsed = _record_at(data, pos, limit)
            except _Bad as e:
                nxt, parsed = _resync(data, pos + 1, limit, targets)
                out.used_index = out.used_index or (targets is not None and parsed is not None)
                out.damaged = True
                if parsed is None and e.past_end and limit == len(data):
                    out.truncated = True
                    out.problems.append(LogProblem("truncated", f"the file ends inside a record at offset {pos} "
                                                                f"({e.reason}); {len(data) - pos} bytes lost", offset=pos))
                else:
                    kind = "chunk_crc" if e.chunk else "damaged_bytes"
                    out.problems.append(LogProblem(kind, f"{nxt - pos} bytes at offsets {pos}..{nxt - 1} skipped: "
                                                         f"{e.reason}", offset=pos))
                pos = nxt
                continue
        record, inner, end = parsed
        parsed = None
        if isinstance(record, Header):
            out.header = record
        elif isinstance(record, Chunk):
            out.chunks.append((pos, end))
            for r in inner:
                _keep(r, out)
        elif isinstance(record, Metadata):
            out.metadata.append(record)
        elif isinstance(record, Attachment):
            out.attachments.append(record)
        elif isinstance(record, DataEnd):
            data_end = (pos, record)
            break
        else:
            _keep(record, out)
        pos = end
    if data_end is None and footer is None and not out.truncated:
        out.truncated = out.damaged = True
        out.problems.append(LogProblem("truncated", f"the data section ends at offset {pos} without its data-end "
                                                    f"record (no footer)", offset=pos))
    elif data_end is not None and footer is None and not out.truncated:
        out.truncated = True
        out.problems.append(LogProblem("truncated", "the file has no footer after its data section",
                                       offset=data_end[0]))
    if data_end is not None and not out.damaged:
        p, rec = data_end
        actual = zlib.crc32(data[:p])
        if rec.data_section_crc not in (0, actual):
            out.damaged = True
            out.problems.append(LogProblem("data_crc", f"data section CRC is {actual:#010x}, the data-end record says "
                                                       f"{rec.data_section_crc:#010x} (damage outside the chunks)",
                                           offset=p))
    if summary is not None:
        _compare_summary(summary, out)
    return out


def _keep(r, out: ScanResult) -> None:
    if isinstance(r, Schema):  # the first record of an id wins (a later copy cannot override it)
        out.schemas.setdefault(r.id, r)
    elif isinstance(r, Channel):
        out.channels.setdefault(r.id, r)
    elif isinstance(r, Message):
        out.messages.append(r)


def _compare_summary(summary: Summary, out: ScanResult) -> None:
    """Report where a summary (CRC valid) disagrees with the records; the records win."""
    for cid, ch in summary.channels.items():
        mine = out.channels.get(cid)
        if mine is not None and (mine.topic, mine.schema_id, mine.message_encoding) != \
                (ch.topic, ch.schema_id, ch.message_encoding):
            out.problems.append(LogProblem("summary_mismatch", f"channel {cid} is {mine.topic!r} in the data section "
                                                               f"but {ch.topic!r} in the summary; the data section wins"))
    st = summary.statistics
    if st is None or out.damaged:
        return
    counts: dict[int, int] = {}
    for m in out.messages:
        counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
    expected = {c: n for c, n in st.channel_message_counts.items() if n}
    if expected != counts or st.message_count != len(out.messages):
        out.problems.append(LogProblem("summary_mismatch", f"the summary statistics count {st.message_count} messages "
                                                           f"{dict(sorted(expected.items()))} by channel, the records "
                                                           f"hold {len(out.messages)} {dict(sorted(counts.items()))}; "
                                                           f"the records win"))
