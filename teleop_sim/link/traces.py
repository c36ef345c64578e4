"""Mahimahi packet-delivery traces: lookup by name or path, parsing and validation.

Format (mahimahi ``mm-link``): one integer per line, a millisecond offset from the trace start at
which one delivery opportunity of :data:`OPPORTUNITY_BYTES` bytes occurs; a repeated value means
several opportunities in that millisecond. Timestamps are non-decreasing, the last one is > 0,
and the trace repeats with period = the last timestamp (mahimahi adds ``schedule.back()`` to its
base time at each wrap).

Names are resolved relative to a traces directory: ``$TELEOP_TRACES_DIR`` when set, else the
traces shipped inside the package (``teleop_sim/data/traces``, :mod:`teleop_sim.resources`, with
their ``SOURCE.md``, licences and checksums). Any existing file path is used as is.
"""

from __future__ import annotations

import functools
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Bytes one delivery opportunity can carry: mahimahi's ``PACKET_SIZE`` (1504, the maximum TUN
#: payload: a 1500-byte IP packet plus the 4-byte TUN packet-information header).
OPPORTUNITY_BYTES = 1504

#: Bytes mahimahi counts per packet on top of the IP packet: the TUN device is opened without
#: ``IFF_NO_PI``, so every packet read from it starts with the 4-byte packet-information header
#: (flags, protocol), and ``LinkQueue`` charges ``contents.size()`` (IP packet + 4) against the
#: opportunities (and the drop-tail queue counts the same bytes).
TUN_HEADER_BYTES = 4

#: Trace names -> path relative to the traces directory.
TRACE_NAMES: dict[str, str] = {
    "verizon-lte-up": "mahimahi/Verizon-LTE-short.up",
    "verizon-lte-down": "mahimahi/Verizon-LTE-short.down",
    "tmobile-lte-up": "mahimahi/TMobile-LTE-short.up",
    "tmobile-lte-down": "mahimahi/TMobile-LTE-short.down",
    "att-lte-up": "mahimahi/ATT-LTE-driving.up",
    "att-lte-down": "mahimahi/ATT-LTE-driving.down",
    "att-lte-2016-up": "mahimahi/ATT-LTE-driving-2016.up",
    "att-lte-2016-down": "mahimahi/ATT-LTE-driving-2016.down",
    "tmobile-umts-up": "mahimahi/TMobile-UMTS-driving.up",
    "tmobile-umts-down": "mahimahi/TMobile-UMTS-driving.down",
    "verizon-lte-driving-up": "indigo/Verizon-LTE-driving-60s.up",
    "verizon-lte-driving-down": "indigo/Verizon-LTE-driving-60s.down",
    "poisson-0.57mbps": "indigo/0.57mbps-poisson.trace",
    "poisson-2.64mbps": "indigo/2.64mbps-poisson.trace",
    "poisson-3.04mbps": "indigo/3.04mbps-poisson.trace",
}

TRACES_DIR_ENV = "TELEOP_TRACES_DIR"


class TraceError(ValueError):
    """A trace that cannot be found or is not a valid mahimahi trace."""


def default_traces_dir() -> Path:
    """``$TELEOP_TRACES_DIR`` when set, else the packaged traces (``teleop_sim/data/traces``)."""
    env = os.environ.get(TRACES_DIR_ENV)
    if env:
        return Path(env)
    from teleop_sim.resources import packaged_traces_dir
    return packaged_traces_dir()


def resolve_trace(name_or_path: str | os.PathLike, traces_dir: str | os.PathLike | None = None) -> Path:
    """Path of a trace given by name (see :data:`TRACE_NAMES`) or by file path.

    Raises :class:`TraceError` naming what was asked for: an unknown name, a name whose file is
    missing, or a path that is a directory.
    """
    p = Path(name_or_path)
    if p.is_file():
        return p
    if p.is_dir():
        raise TraceError(f"trace {str(name_or_path)!r} is a directory, expected a mahimahi trace file")
    base = Path(traces_dir) if traces_dir is not None else default_traces_dir()
    key = str(name_or_path)
    if key in TRACE_NAMES:
        path = base / TRACE_NAMES[key]
        if not path.is_file():
            raise TraceError(f"trace {key!r} should be at {path}, which does not exist "
                             f"(set {TRACES_DIR_ENV} to the directory holding mahimahi/ and indigo/)")
        return path
    if (base / key).is_file():
        return base / key
    raise TraceError(f"unknown trace {key!r}: not a file and not a trace name; expected a path or one of: "
                     f"{', '.join(TRACE_NAMES)}")


@dataclass(frozen=True)
class Trace:
    """A parsed delivery trace.

    Attributes:
        name: what the user asked for (name or path).
        path: the file read.
        opportunities_ms: (n,) int64 non-decreasing millisecond offsets, one per opportunity.
        period_ms: wrap period (the last timestamp), > 0.
    """

    name: str
    path: str
    opportunities_ms: np.ndarray
    period_ms: int

    @property
    def mean_rate_bps(self) -> float:
        """Average capacity in bit/s (opportunities x 1504 bytes x 8 over one period)."""
        return len(self.opportunities_ms) * OPPORTUNITY_BYTES * 8 * 1000.0 / self.period_ms

    def opportunity_time_ns(self, index: np.ndarray) -> np.ndarray:
        """Times (int64 ns) of global opportunity indices (index n*q + r is entry r of period q)."""
        index = np.asarray(index, dtype=np.int64)
        n = len(self.opportunities_ms)
        q, r = np.divmod(index, n)
        return (q * self.period_ms + self.opportunities_ms[r]) * 1_000_000

    def first_opportunity_after(self, t_ns: np.ndarray) -> np.ndarray:
        """(m,) int64 global index of the first opportunity strictly after each time (ns).

        Strictly after, as in mahimahi: a packet enqueued at ``now`` finds every opportunity at
        or before ``now`` already used (``rationalize(now)`` runs before the enqueue).
        """
        t_ns = np.asarray(t_ns, dtype=np.int64)
        period_ns = self.period_ms * 1_000_000
        q, off = np.divmod(t_ns, period_ns)
        r = np.searchsorted(self.opportunities_ms * 1_000_000, off, side="right")
        return q * len(self.opportunities_ms) + r


#: Largest timestamp accepted, ms: times are int64 nanoseconds, and a session may run several
#: periods past the trace's end, so timestamps are kept below 2**62 ns (about 146 years).
MAX_TIMESTAMP_MS = (1 << 62) // 1_000_000

_DIGITS = re.compile(r"[0-9]+")


def parse_trace(text: str, source: str = "<trace>") -> np.ndarray:
    """Parse mahimahi trace text into (n,) int64 milliseconds, with mahimahi's checks.

    Every line must be a non-negative decimal integer (digits only, no sign, no blank; a
    trailing ``\r`` of a CRLF file is accepted); timestamps are non-decreasing, at most
    :data:`MAX_TIMESTAMP_MS`, and the last one is > 0. A violation raises :class:`TraceError`
    naming ``source`` and the 1-based line number, e.g. ``a.up:3: timestamp 7 is smaller than the
    previous one (9): timestamps must be non-decreasing``.
    """
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines = lines[:-1]
    if not lines:
        raise TraceError(f"{source}: empty trace: no valid timestamps found (expected one integer millisecond per line)")
    values = []
    prev = 0
    for n, raw in enumerate(lines, start=1):
        line = raw[:-1] if raw.endswith("\r") else raw
        if not line.strip():
            raise TraceError(f"{source}:{n}: invalid empty line (expected one integer millisecond per line)")
        if not _DIGITS.fullmatch(line):
            shown = line if len(line) <= 40 else line[:40] + "..."
            raise TraceError(f"{source}:{n}: expected a non-negative integer millisecond, got {shown!r}")
        v = int(line)
        if v > MAX_TIMESTAMP_MS:
            raise TraceError(f"{source}:{n}: timestamp {v} ms is larger than the maximum {MAX_TIMESTAMP_MS} ms")
        if v < prev:
            raise TraceError(f"{source}:{n}: timestamp {v} is smaller than the previous one ({prev}): "
                             "timestamps must be non-decreasing")
        values.append(v)
        prev = v
    if values[-1] == 0:
        raise TraceError(f"{source}:{len(values)}: last timestamp is 0: the trace must last for a nonzero "
                         "amount of time")
    return np.array(values, dtype=np.int64)


def read_trace_file(path: str | os.PathLike) -> np.ndarray:
    """Read and parse a trace file; unreadable or non-UTF-8 files raise :class:`TraceError`."""
    try:
        data = Path(path).read_bytes()
    except IsADirectoryError:
        raise TraceError(f"trace {str(path)!r} is a directory, expected a mahimahi trace file") from None
    except OSError as e:
        raise TraceError(f"cannot read trace file {path}: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise TraceError(f"{path}:{line}: not a text trace (byte 0x{data[e.start]:02x} at offset {e.start} is not "
                         "UTF-8); expected one integer millisecond per line") from None
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise TraceError(f"{path}:{line}: not a text trace (NUL byte); expected one integer millisecond per line")
    return parse_trace(text, source=str(path))


@functools.lru_cache(maxsize=32)
def _load_cached(path: str, mtime_ns: int, size: int) -> np.ndarray:
    ms = read_trace_file(path)
    ms.setflags(write=False)
    return ms


def load_trace(name_or_path: str | os.PathLike, traces_dir: str | os.PathLike | None = None) -> Trace:
    """Find and parse a trace (cached per file, modification time and size)."""
    path = resolve_trace(name_or_path, traces_dir)
    try:
        st = path.stat()
    except OSError as e:
        raise TraceError(f"cannot read trace file {path}: {e.strerror or e}") from None
    ms = _load_cached(str(path), st.st_mtime_ns, st.st_size)
    return Trace(str(name_or_path), str(path), ms, int(ms[-1]))


def trace_from_array(opportunities_ms, name: str = "<array>") -> Trace:
    """A trace from an in-memory array (tests, synthetic traces)."""
    ms = parse_trace("\n".join(str(int(v)) for v in np.asarray(opportunities_ms).reshape(-1)), source=name)
    return Trace(name, name, ms, int(ms[-1]))
