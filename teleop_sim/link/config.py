"""Link configuration: one dataclass for every link model, checked on creation.

The model is chosen by name (:data:`MODELS`); each field's comment is its help text (the
``record`` command builds its ``--link-*`` options from these fields).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

#: Link model names (see :mod:`teleop_sim.link.links`).
MODELS: tuple[str, ...] = ("ideal", "netem", "trace")
LOSS_MODELS: tuple[str, ...] = ("none", "bernoulli", "gilbert")
JITTER_DISTRIBUTIONS: tuple[str, ...] = ("uniform", "normal")
QUEUES: tuple[str, ...] = ("infinite", "droptail")
QUEUE_UNITS: tuple[str, ...] = ("packets", "bytes")
TRANSPORTS: tuple[str, ...] = ("unreliable", "reliable")


def _choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of: {', '.join(choices)}; got {value!r}")


def _nonneg(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")


def _prob(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and 0.0 <= value <= 1.0):
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")


@dataclass
class LinkConfig:
    """Parameters of a link; fields a model does not use are ignored by it.

    ``ideal`` delivers at the send time. ``netem`` is a rate limiter (``rate_mbps``, 0 = no
    limit) followed by a one-way delay with jitter, loss and an optional drop-tail queue, as
    Linux netem. ``trace`` replaces the rate limiter by a mahimahi packet-delivery trace.
    """

    model: str = "ideal"  # link model: ideal, netem or trace
    rate_mbps: float = 0.0  # netem bottleneck rate in Mbit/s (0 = unlimited)
    delay_ms: float = 0.0  # one-way propagation delay after the bottleneck, ms
    jitter_ms: float = 0.0  # netem jitter: half-width (uniform) or standard deviation (normal), ms
    jitter_distribution: str = "uniform"  # uniform or normal
    in_order: bool = True  # netem with a rate keeps packets in order: jitter never reorders messages
    loss: str = "none"  # packet loss model: none, bernoulli or gilbert (Gilbert-Elliott)
    loss_rate: float = 0.0  # bernoulli: probability that a packet is lost
    ge_p: float = 0.0  # gilbert: P(good -> bad) per packet
    ge_r: float = 1.0  # gilbert: P(bad -> good) per packet
    ge_loss_bad: float = 1.0  # gilbert: loss probability in the bad state (netem 1-h)
    ge_loss_good: float = 0.0  # gilbert: loss probability in the good state (netem 1-k)
    queue: str = "infinite"  # bottleneck queue: infinite or droptail
    queue_limit: int = 0  # droptail capacity, in queue_unit
    queue_unit: str = "packets"  # droptail capacity unit: packets or bytes
    trace: str = ""  # trace model: trace name (e.g. verizon-lte-up) or a mahimahi trace file
    traces_dir: str = ""  # directory trace names are resolved in ('' = $TELEOP_TRACES_DIR, else the packaged traces)
    trace_offset_ms: int = 0  # session time 0 maps to this trace time, ms
    mtu_bytes: int = 1500  # largest IP packet, bytes (headers included)
    header_bytes: int = 28  # per-packet header bytes (IPv4 20 + UDP 8)
    transport: str = "unreliable"  # unreliable (a lost packet loses the message) or reliable
    rto_ms: float = 200.0  # reliable: retransmission timeout after a burst's expected arrival, ms
    max_retries: int = 10  # reliable: retransmission rounds before a message is given up

    def __post_init__(self):
        _choice("model", self.model, MODELS)
        _choice("jitter_distribution", self.jitter_distribution, JITTER_DISTRIBUTIONS)
        _choice("loss", self.loss, LOSS_MODELS)
        _choice("queue", self.queue, QUEUES)
        _choice("queue_unit", self.queue_unit, QUEUE_UNITS)
        _choice("transport", self.transport, TRANSPORTS)
        for name in ("rate_mbps", "delay_ms", "jitter_ms", "rto_ms"):
            _nonneg(name, getattr(self, name))
        for name in ("loss_rate", "ge_p", "ge_r", "ge_loss_bad", "ge_loss_good"):
            _prob(name, getattr(self, name))
        if self.loss == "gilbert" and self.ge_p > 0 and self.ge_r == 0:
            raise ValueError("ge_r must be > 0 when ge_p > 0 (the bad state would never end), got ge_r=0")
        for name in ("queue_limit", "trace_offset_ms", "max_retries"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
        if self.queue == "droptail" and self.queue_limit <= 0:
            raise ValueError(f"queue_limit must be > 0 for a droptail queue, got {self.queue_limit}")
        if not isinstance(self.header_bytes, int) or self.header_bytes < 0:
            raise ValueError(f"header_bytes must be an integer >= 0, got {self.header_bytes!r}")
        if not isinstance(self.mtu_bytes, int) or self.mtu_bytes <= self.header_bytes:
            raise ValueError(f"mtu_bytes must be an integer > header_bytes ({self.header_bytes}), got {self.mtu_bytes!r}")
        if self.model == "trace" and not self.trace:
            raise ValueError("the trace model needs trace= (a trace name or a mahimahi trace file), got ''")

    @property
    def payload_per_packet(self) -> int:
        """Application bytes per packet: ``mtu_bytes - header_bytes``."""
        return self.mtu_bytes - self.header_bytes

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "LinkConfig":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"unknown link parameters {unknown}; expected some of: {', '.join(sorted(known))}")
        return cls(**d)


def link_fields() -> list:
    """The dataclass fields of :class:`LinkConfig` (for building command-line options)."""
    return list(fields(LinkConfig))
