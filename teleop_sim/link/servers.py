"""Bottleneck servers: the FIFO part of a link that turns enqueue times into departure times.

A server works on a *service clock*: :meth:`Server.start` maps an enqueue time to the earliest
clock value at which a burst enqueued then can start, :meth:`Server.cost` maps wire bytes to clock
units, and :meth:`Server.depart_ns` maps the clock value at which a burst's last byte is served to
its departure time. With these, a work-conserving FIFO shared by the messages of one stream is
the Lindley recursion ``P_i = max(P_{i-1}, a_i) + w_i`` (``a`` = start clocks, ``w`` = costs),
which :func:`lindley` evaluates without a Python loop:
``P_i = W_i + max_{k <= i} (a_k - W_{k-1})`` with ``W`` the running sum of ``w``.

Servers:

- :class:`InstantServer`: infinite capacity; departure = enqueue time.
- :class:`RateServer`: a constant rate (netem ``rate``); clock = float nanoseconds.
- :class:`TraceServer`: a mahimahi delivery trace; clock = integer bytes of delivery capacity.
  Opportunity ``j`` (global index over the repeating trace) serves bytes
  ``[1504 j, 1504 (j + 1))``. This is mahimahi's ``LinkQueue::rationalize``
  (``src/frontend/link_queue.cc``): each opportunity grants ``PACKET_SIZE`` = 1504 bytes; the
  head packet of the queue is served byte-wise (``amount_to_send = min(bytes_left_in_this_delivery,
  packet_in_transit_bytes_left_)``), so a packet may span several opportunities and leaves at
  the one that serves its last byte; the surplus of an opportunity passes to the next queued
  packet, and is wasted when the queue is empty (``if packet_queue_->empty() break``); a packet
  enqueued at time t can only use opportunities strictly after t (``read_packet`` calls
  ``rationalize(now)`` before it enqueues). The bytes charged per packet are
  ``contents.size()``: the IP packet plus the 4-byte TUN header
  (:data:`~teleop_sim.link.traces.TUN_HEADER_BYTES`, this server's
  :attr:`~Server.packet_overhead_bytes`). A burst of k packets and W wire (IP) bytes enqueued on
  an empty queue therefore leaves at the ``ceil((W + 4 k) / 1504)``-th opportunity after its
  enqueue time; on a busy queue it continues from the byte where the previous burst ended.
"""

from __future__ import annotations

import numpy as np

from teleop_sim.link.config import LinkTimeOverflowError
from teleop_sim.link.traces import OPPORTUNITY_BYTES, TUN_HEADER_BYTES, Trace

#: Departure times must stay below this many ns (2**62: room for the delay and jitter after them).
MAX_TIME_NS = 1 << 62


def lindley(a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Vectorised FIFO recursion ``P_i = max(P_{i-1}, a_i) + w_i`` with ``P_{-1} = -inf``.

    Args:
        a: (n,) start clocks, non-decreasing (int64 or float64).
        w: (n,) costs >= 0, same dtype kind.

    Returns:
        (n,) clock at which each burst's last byte is served.
    """
    if len(a) == 0:
        return np.asarray(a).copy()
    cw = np.cumsum(w)
    return cw + np.maximum.accumulate(a - (cw - w))


class Server:
    """Interface of a bottleneck server (see the module docstring)."""

    #: Bytes the bottleneck charges per packet on top of its wire (IP) bytes; the link adds them
    #: to every packet before :meth:`cost` and before a byte-limited queue counts it.
    packet_overhead_bytes: int = 0

    def start(self, t_ns: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def cost(self, wire_bytes: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def depart_ns(self, clock: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def clock_to_bytes(self, clock_span: float) -> float:
        """Bytes of capacity in a span of clock units (for byte-limited queues)."""
        raise NotImplementedError


class InstantServer(Server):
    """No bottleneck: every burst departs at its enqueue time."""

    def start(self, t_ns):
        return np.asarray(t_ns, dtype=np.int64)

    def cost(self, wire_bytes):
        return np.zeros(np.shape(wire_bytes), dtype=np.int64)

    def depart_ns(self, clock):
        return np.asarray(clock, dtype=np.int64)

    def clock_to_bytes(self, clock_span):
        return 0.0


class RateServer(Server):
    """A constant-rate bottleneck.

    Args:
        rate_bps: bits per second (> 0).
    """

    def __init__(self, rate_bps: float):
        if not rate_bps > 0:
            raise ValueError(f"rate_bps must be > 0, got {rate_bps}")
        self.rate_bps = float(rate_bps)
        self._ns_per_byte = 8e9 / self.rate_bps

    def start(self, t_ns):
        return np.asarray(t_ns, dtype=np.float64)

    def cost(self, wire_bytes):
        return np.asarray(wire_bytes, dtype=np.float64) * self._ns_per_byte

    def depart_ns(self, clock):
        clock = np.asarray(clock, dtype=np.float64)
        if clock.size and not float(clock.max()) < MAX_TIME_NS:
            raise LinkTimeOverflowError(f"at {self.rate_bps / 1e6:g} Mbit/s the stream's departures reach "
                                        f"{float(clock.max()):.3g} ns, beyond the int64 nanosecond limit "
                                        f"{MAX_TIME_NS:.3g} ns; use a higher rate or less data")
        return np.ceil(clock - 1e-6).astype(np.int64)

    def clock_to_bytes(self, clock_span):
        return float(clock_span) / self._ns_per_byte


class TraceServer(Server):
    """A mahimahi trace-driven bottleneck.

    Args:
        trace: the parsed trace.
        offset_ms: session time 0 corresponds to this trace time (ms, >= 0).
    """

    packet_overhead_bytes = TUN_HEADER_BYTES

    def __init__(self, trace: Trace, offset_ms: int = 0):
        self.trace = trace
        self.offset_ns = int(offset_ms) * 1_000_000

    def start(self, t_ns):
        t = np.asarray(t_ns, dtype=np.int64) + self.offset_ns
        return self.trace.first_opportunity_after(t) * OPPORTUNITY_BYTES

    def cost(self, wire_bytes):
        return np.asarray(wire_bytes, dtype=np.int64)

    def depart_ns(self, clock):
        clock = np.asarray(clock, dtype=np.int64)
        if clock.size:
            last = (int(clock.max()) - 1) // OPPORTUNITY_BYTES // len(self.trace.opportunities_ms) + 1
            if last * self.trace.period_ms * 1_000_000 >= MAX_TIME_NS:
                raise LinkTimeOverflowError(f"trace {self.trace.name!r}: the stream needs {last} periods of "
                                            f"{self.trace.period_ms} ms, beyond the int64 nanosecond limit "
                                            f"{MAX_TIME_NS:.3g} ns; use a faster trace or less data")
        return self.trace.opportunity_time_ns((clock - 1) // OPPORTUNITY_BYTES) - self.offset_ns

    def clock_to_bytes(self, clock_span):
        return float(clock_span)
