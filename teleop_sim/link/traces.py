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
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Bytes one delivery opportunity can carry: mahimahi's ``PACKET_SIZE`` (1504, the maximum TUN
#: payload: a 1500-byte IP packet plus the 4-byte TUN packet-information header).
OPPORTUNITY_BYTES = 1504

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
    """Path of a trace given by name (see :data:`TRACE_NAMES`) or by file path."""
    p = Path(name_or_path)
    if p.is_file():
        return p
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


def parse_trace(text: str, source: str = "<trace>") -> np.ndarray:
    """Parse mahimahi trace text into (n,) int64 milliseconds, with mahimahi's checks."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines = lines[:-1]
    if any(not ln.strip() for ln in lines):
        raise TraceError(f"{source}: invalid empty line")
    try:
        ms = np.array([int(ln) for ln in lines], dtype=np.int64)
    except ValueError as e:
        raise TraceError(f"{source}: expected one integer millisecond per line ({e})") from None
    if ms.size == 0:
        raise TraceError(f"{source}: no valid timestamps found")
    if np.any(ms < 0) or np.any(np.diff(ms) < 0):
        raise TraceError(f"{source}: timestamps must be non-negative and non-decreasing")
    if ms[-1] == 0:
        raise TraceError(f"{source}: trace must last for a nonzero amount of time")
    return ms


@functools.lru_cache(maxsize=32)
def _load_cached(path: str, mtime_ns: int) -> np.ndarray:
    ms = parse_trace(Path(path).read_text(), source=path)
    ms.setflags(write=False)
    return ms


def load_trace(name_or_path: str | os.PathLike, traces_dir: str | os.PathLike | None = None) -> Trace:
    """Find and parse a trace (cached per file)."""
    path = resolve_trace(name_or_path, traces_dir)
    ms = _load_cached(str(path), path.stat().st_mtime_ns)
    return Trace(str(name_or_path), str(path), ms, int(ms[-1]))


def trace_from_array(opportunities_ms, name: str = "<array>") -> Trace:
    """A trace from an in-memory array (tests, synthetic traces)."""
    ms = parse_trace("\n".join(str(int(v)) for v in np.asarray(opportunities_ms).reshape(-1)), source=name)
    return Trace(name, name, ms, int(ms[-1]))
