"""The link: packetisation, bottleneck, loss, queue, transport, delay and jitter.

One :class:`Link` models one direction of a link carrying one stream of messages through one
FIFO queue. :meth:`Link.transmit` takes every message of the stream at once (send times and
sizes) and returns a :class:`Delivery` with per-message results. Each call starts from an empty
link, so the comparison streams of a session each get an identical, independent copy.

Pipeline, per message of N payload bytes sent at time t (ns):

1. **Packets.** ``k = max(1, ceil(N / (mtu_bytes - header_bytes)))`` packets; every packet carries
   ``header_bytes`` of headers, so the wire size is ``N + k * header_bytes``.
2. **Queue.** With a ``droptail`` queue, packets that find the queue full (``queue_limit``
   packets or bytes waiting, the packet in service not counted, as mahimahi's
   ``DroppingPacketQueue``) are dropped on arrival.
3. **Bottleneck.** A FIFO server (:mod:`teleop_sim.link.servers`): none (``ideal``), a rate
   (``netem``) or a mahimahi trace (``trace``). A message departs when its last packet does.
   The trace bottleneck (and a byte-limited queue in front of it) charges each packet its wire
   bytes plus mahimahi's 4-byte TUN header (``Server.packet_overhead_bytes``).
4. **Loss.** Packets that left the bottleneck are lost on the air by the loss process
   (:mod:`teleop_sim.link.loss`), in transmission order; a lost packet used link capacity.
5. **Transport.** ``unreliable``: a message with a lost or dropped packet is lost (the operator
   never sees its nodes). ``reliable``: a burst's timer fires ``rto_ms`` after the expected
   arrival of its last packet (its departure plus the one-way delay); the packets not delivered by
   then are enqueued again as one burst, up to ``max_retries`` rounds, after which the message is
   lost. Retransmissions share the FIFO with later messages, so delays grow.
6. **Delay and jitter.** Arrival = departure of the message's last delivered packet
   + ``delay_ms`` + jitter (uniform in ``[-jitter_ms, jitter_ms]`` or normal with standard deviation
   ``jitter_ms``, drawn per message, never below the departure time). With ``in_order`` (netem's
   behaviour with a rate) arrivals are made non-decreasing in send order.

The one-way delay sits after the bottleneck, like ``mm-link`` inside ``mm-delay``.

Fast path: with an infinite queue and no retransmissions, the whole stream is computed by
vectorised numpy (:func:`teleop_sim.link.servers.lindley`); otherwise an event loop over bursts
(each burst's packets handled as arrays) gives the same results where both apply.
"""

from __future__ import annotations

import heapq
from collections import deque
from dataclasses import dataclass

import numpy as np

from teleop_sim.link.config import LinkConfig
from teleop_sim.link.loss import make_loss
from teleop_sim.link.servers import InstantServer, RateServer, Server, TraceServer
from teleop_sim.link.traces import load_trace


@dataclass
class Delivery:
    """Per-message results of :meth:`Link.transmit`; every array has shape (n,).

    Attributes:
        send_time_ns: int64, as given.
        payload_bytes: int64, as given.
        wire_bytes: int64, payload plus per-packet headers (first transmission).
        packets: int64, packets of the first transmission.
        arrival_time_ns: int64, arrival at the receiver, -1 when lost.
        depart_time_ns: int64, departure of the last delivered packet from the bottleneck, -1 when lost.
        lost: bool, True when the message never arrived.
        lost_packets: int64, packets lost on the air (all rounds).
        dropped_packets: int64, packets dropped by the queue (all rounds).
        retransmissions: int64, packets sent again.
    """

    send_time_ns: np.ndarray
    payload_bytes: np.ndarray
    wire_bytes: np.ndarray
    packets: np.ndarray
    arrival_time_ns: np.ndarray
    depart_time_ns: np.ndarray
    lost: np.ndarray
    lost_packets: np.ndarray
    dropped_packets: np.ndarray
    retransmissions: np.ndarray

    def __len__(self) -> int:
        return len(self.send_time_ns)

    @property
    def delay_ns(self) -> np.ndarray:
        """(n,) int64 arrival - send; -1 when lost."""
        return np.where(self.lost, -1, self.arrival_time_ns - self.send_time_ns)

    @property
    def queue_delay_ns(self) -> np.ndarray:
        """(n,) int64 departure of the last packet from the bottleneck - send; -1 when lost."""
        return np.where(self.lost, -1, self.depart_time_ns - self.send_time_ns)

    def record(self, i: int) -> dict:
        """Plain-int dict of message i (for logs)."""
        lost = bool(self.lost[i])
        return {
            "payload_bytes": int(self.payload_bytes[i]),
            "wire_bytes": int(self.wire_bytes[i]),
            "packets": int(self.packets[i]),
            "send_time_ns": int(self.send_time_ns[i]),
            "arrival_time_ns": None if lost else int(self.arrival_time_ns[i]),
            "delay_ns": None if lost else int(self.arrival_time_ns[i] - self.send_time_ns[i]),
            "queue_delay_ns": None if lost else int(self.depart_time_ns[i] - self.send_time_ns[i]),
            "lost": lost,
            "lost_packets": int(self.lost_packets[i]),
            "dropped_packets": int(self.dropped_packets[i]),
            "retransmissions": int(self.retransmissions[i]),
        }


def make_server(config: LinkConfig) -> Server:
    """The bottleneck of a config's model."""
    if config.model == "trace":
        traces_dir = config.traces_dir or None
        return TraceServer(load_trace(config.trace, traces_dir), config.trace_offset_ms)
    if config.model == "netem" and config.rate_mbps > 0:
        return RateServer(config.rate_mbps * 1e6)
    return InstantServer()


class Link:
    """One direction of a modelled link (see the module docstring).

    Args:
        config: a :class:`LinkConfig`.
    """

    def __init__(self, config: LinkConfig | None = None):
        self.config = config if config is not None else LinkConfig()
        self.server = make_server(self.config)

    def __repr__(self) -> str:
        c = self.config
        return f"Link(model={c.model!r}, server={type(self.server).__name__})"

    def packetise(self, payload_bytes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(packets, wire bytes) per message: ``k = max(1, ceil(N / payload_per_packet))``."""
        n = np.asarray(payload_bytes, dtype=np.int64)
        pp = self.config.payload_per_packet
        k = np.maximum(1, -(-n // pp))
        return k, n + k * self.config.header_bytes

    def _packet_sizes(self, payload: int, k: int) -> np.ndarray:
        pp, h = self.config.payload_per_packet, self.config.header_bytes
        sizes = np.full(k, pp + h, dtype=np.int64)
        sizes[-1] = payload - (k - 1) * pp + h
        return sizes

    @property
    def vectorisable(self) -> bool:
        """True when the fast vectorised path applies (infinite queue, no retransmission)."""
        c = self.config
        no_retx = c.transport == "unreliable" or c.loss == "none" or (c.loss == "bernoulli" and c.loss_rate == 0)
        return c.queue == "infinite" and no_retx

    def transmit(self, send_time_ns, payload_bytes, seed: int = 0, force_event_loop: bool = False) -> Delivery:
        """Send a stream of messages over a fresh copy of this link.

        Args:
            send_time_ns: (n,) integer nanosecond send times, non-decreasing.
            payload_bytes: (n,) message sizes in bytes (>= 0).
            seed: seeds the loss and jitter draws.
            force_event_loop: use the event loop even where the vectorised path applies (tests).
        """
        send = np.asarray(send_time_ns, dtype=np.int64).reshape(-1)
        payload = np.asarray(payload_bytes, dtype=np.int64).reshape(-1)
        if send.shape != payload.shape:
            raise ValueError(f"send_time_ns and payload_bytes must have one length, got {send.shape[0]} "
                             f"and {payload.shape[0]}")
        if send.size and (np.any(np.diff(send) < 0) or send[0] < 0):
            raise ValueError("send_time_ns must be >= 0 and non-decreasing (one FIFO stream)")
        if np.any(payload < 0):
            raise ValueError(f"payload_bytes must be >= 0, got minimum {int(payload.min())}")
        k, wire = self.packetise(payload)
        n = send.size
        if self.config.model == "ideal":
            z = np.zeros(n, dtype=np.int64)
            return Delivery(send, payload, wire, k, send.copy(), send.copy(), np.zeros(n, bool), z, z.copy(), z.copy())
        loss_seq, jitter_seq = np.random.SeedSequence(seed).spawn(2)
        loss = make_loss(self.config, np.random.default_rng(loss_seq))
        if self.vectorisable and not force_event_loop:
            d = self._vectorised(send, payload, k, wire, loss)
        else:
            d = self._event_loop(send, payload, k, wire, loss)
        self._delay_and_jitter(d, np.random.default_rng(jitter_seq))
        return d

    # -- fast path ------------------------------------------------------------------------------
    def _vectorised(self, send, payload, k, wire, loss) -> Delivery:
        n = send.size
        srv = self.server
        depart = srv.depart_ns(lindley_clock(srv, send, wire + k * srv.packet_overhead_bytes))
        lost_pk = loss.draw(int(k.sum()))
        if n:
            offsets = np.concatenate([[0], np.cumsum(k)[:-1]])
            lost_packets = np.add.reduceat(lost_pk.astype(np.int64), offsets) if lost_pk.size else np.zeros(n, np.int64)
        else:
            lost_packets = np.zeros(0, dtype=np.int64)
        lost = lost_packets > 0
        depart = np.where(lost, -1, depart)
        z = np.zeros(n, dtype=np.int64)
        return Delivery(send, payload, wire, k, depart.copy(), depart, lost, lost_packets, z, z.copy())

    # -- general path ---------------------------------------------------------------------------
    def _event_loop(self, send, payload, k, wire, loss) -> Delivery:
        c, srv = self.config, self.server
        n = send.size
        delay_ns = int(round(c.delay_ms * 1e6))
        rto_ns = int(round(c.rto_ms * 1e6))
        remaining = k.copy()
        last_depart = np.full(n, -1, dtype=np.int64)
        lost_packets = np.zeros(n, dtype=np.int64)
        dropped = np.zeros(n, dtype=np.int64)
        retx = np.zeros(n, dtype=np.int64)
        heap = [(int(send[i]), i, i, 0, None) for i in range(n)]  # (time, tie, message, round, sizes)
        counter = n
        queued: deque = deque()  # (start clocks, sizes) of accepted bursts, for the drop-tail queue
        clock = None
        finite = c.queue == "droptail"
        while heap:
            t, _, i, rnd, sizes = heapq.heappop(heap)
            if sizes is None:  # bottleneck bytes of each packet: wire bytes + the server's overhead
                sizes = self._packet_sizes(int(payload[i]), int(k[i])) + srv.packet_overhead_bytes
            pos = srv.start(np.array([t]))[0]
            accepted = np.ones(sizes.size, dtype=bool)
            if finite:
                accepted = self._admit(queued, pos, sizes)
            acc = sizes[accepted]
            departs = np.zeros(0, dtype=np.int64)
            lost_air = np.zeros(0, dtype=bool)
            if acc.size:
                costs = srv.cost(acc)
                start = pos if clock is None else max(clock, pos)
                ends = start + np.cumsum(costs)
                clock = ends[-1]
                if finite:
                    queued.append((ends - costs, acc))
                departs = srv.depart_ns(ends)
                lost_air = loss.draw(acc.size)
                ok = ~lost_air
                if ok.any():
                    remaining[i] -= int(ok.sum())
                    last_depart[i] = max(last_depart[i], int(departs[ok].max()))
            lost_packets[i] += int(lost_air.sum())
            dropped[i] += int((~accepted).sum())
            failed = np.concatenate([sizes[~accepted], acc[lost_air]])
            if failed.size and c.transport == "reliable" and rnd < c.max_retries:
                t_timer = (int(departs.max()) if departs.size else t) + delay_ns + rto_ns
                retx[i] += failed.size
                heapq.heappush(heap, (t_timer, counter, i, rnd + 1, failed))
                counter += 1
        lost = remaining > 0
        last_depart = np.where(lost, -1, last_depart)
        return Delivery(send, payload, wire, k, last_depart.copy(), last_depart, lost, lost_packets, dropped, retx)

    def _admit(self, queued: deque, pos, sizes: np.ndarray) -> np.ndarray:
        """Drop-tail admission of a burst arriving at clock ``pos``: the packets that fit."""
        c = self.config
        while queued and queued[0][0][-1] < pos:  # every packet of the oldest burst has begun
            queued.popleft()
        waiting_pk, waiting_b = 0, 0
        for starts, sz in queued:
            j = int(np.searchsorted(starts, pos, side="left"))
            waiting_pk += sz.size - j
            waiting_b += int(sz[j:].sum())
        accepted = np.zeros(sizes.size, dtype=bool)
        if c.queue_unit == "packets":
            accepted[: max(0, min(sizes.size, c.queue_limit - waiting_pk))] = True
        else:
            room = c.queue_limit - waiting_b
            fit = np.cumsum(sizes) <= room
            m = int(fit.sum())  # packets are full-sized except the last, so the fitting ones are a prefix
            accepted[:m] = True
            if m < sizes.size - 1 and sizes[-1] <= room - int(sizes[:m].sum()):
                accepted[-1] = True  # the smaller last packet may still fit (mahimahi checks each packet)
        return accepted

    # -- delay and jitter -----------------------------------------------------------------------
    def _delay_and_jitter(self, d: Delivery, rng: np.random.Generator) -> None:
        c = self.config
        ok = ~d.lost
        arrival = d.depart_time_ns.astype(np.int64) + int(round(c.delay_ms * 1e6))
        if c.jitter_ms > 0 and ok.any():
            j_ns = c.jitter_ms * 1e6
            if c.jitter_distribution == "uniform":
                jit = rng.uniform(-j_ns, j_ns, d.send_time_ns.size)
            else:
                jit = rng.normal(0.0, j_ns, d.send_time_ns.size)
            arrival = np.maximum(arrival + np.round(jit).astype(np.int64), d.depart_time_ns)
        if c.in_order and ok.any():
            arrival[ok] = np.maximum.accumulate(arrival[ok])
        d.arrival_time_ns = np.where(ok, arrival, -1)


def lindley_clock(server: Server, send_ns: np.ndarray, wire_bytes: np.ndarray) -> np.ndarray:
    """Service-clock end of each message on an initially empty FIFO (vectorised).

    ``wire_bytes`` are the bytes the server charges per message (wire bytes plus
    ``packets * server.packet_overhead_bytes``)."""
    from teleop_sim.link.servers import lindley

    return lindley(server.start(send_ns), server.cost(wire_bytes))
