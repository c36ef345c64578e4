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


#: Largest ``delay_ms``, ``jitter_ms``, ``rto_ms`` and ``trace_offset_ms`` accepted: one day, so
#: that every time of a session stays far inside int64 nanoseconds.
MAX_TIME_MS = 86_400_000
#: Smallest non-zero ``rate_mbps`` accepted (1 kbit/s). At this rate 2**63 ns (292 years) carry
#: about 1.15e12 bytes, far more than any session sends; a stream that still reaches 2**63 ns
#: raises :class:`LinkTimeOverflowError` instead of wrapping around.
MIN_RATE_MBPS = 1e-3
#: Largest ``max_retries`` accepted (each round waits at least ``rto_ms``).
MAX_RETRIES = 1000
#: Largest ``mtu_bytes`` (an IPv4 packet's total length is 16 bits).
MAX_MTU_BYTES = 65535
#: Largest IP packet mahimahi accepts: 1504 bytes per opportunity less its 4-byte TUN header.
TRACE_MAX_MTU_BYTES = 1500


class LinkTimeOverflowError(ValueError):
    """A link time that would not fit int64 nanoseconds (a rate or trace far too slow for the data)."""


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of: {', '.join(choices)}; got {value!r}")


def _nonneg(name: str, value: float, upper: float | None = None) -> None:
    if not (_is_number(value) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    if upper is not None and value > upper:
        raise ValueError(f"{name} must be at most {upper:g}, got {value!r}")


def _prob(name: str, value: float) -> None:
    if not (_is_number(value) and 0.0 <= value <= 1.0):
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")


def _int_in(name: str, value, low: int, high: int | None = None) -> None:
    if not isinstance(value, int) or isinstance(value, bool) or value < low or (high is not None and value > high):
        bound = f">= {low}" if high is None else f"in [{low}, {high}]"
        raise ValueError(f"{name} must be an integer {bound}, got {value!r}")


#: When a field is used: field -> (the field it depends on, the values of that field that use it).
#: ``model`` conditions come first, so a field of another model is reported against the model.
#: A field used in every case (mtu_bytes, header_bytes) is not listed.
_USED_WHEN: dict[str, tuple[tuple[str, tuple], ...]] = {
    "rate_mbps": (("model", ("netem",)),),
    "trace": (("model", ("trace",)),),
    "traces_dir": (("model", ("trace",)),),
    "trace_offset_ms": (("model", ("trace",)),),
    "delay_ms": (("model", ("netem", "trace")),),
    "jitter_ms": (("model", ("netem", "trace")),),
    "jitter_distribution": (("model", ("netem", "trace")), ("jitter_ms", "> 0")),
    "in_order": (("model", ("netem", "trace")), ("jitter_ms or transport", "jitter_ms > 0 or transport reliable")),
    "loss": (("model", ("netem", "trace")),),
    "loss_rate": (("model", ("netem", "trace")), ("loss", ("bernoulli",))),
    "ge_p": (("model", ("netem", "trace")), ("loss", ("gilbert",))),
    "ge_r": (("model", ("netem", "trace")), ("loss", ("gilbert",))),
    "ge_loss_bad": (("model", ("netem", "trace")), ("loss", ("gilbert",))),
    "ge_loss_good": (("model", ("netem", "trace")), ("loss", ("gilbert",))),
    "queue": (("model", ("netem", "trace")),),
    "queue_limit": (("model", ("netem", "trace")), ("queue", ("droptail",))),
    "queue_unit": (("model", ("netem", "trace")), ("queue", ("droptail",))),
    "transport": (("model", ("netem", "trace")),),
    "rto_ms": (("model", ("netem", "trace")), ("transport", ("reliable",))),
    "max_retries": (("model", ("netem", "trace")), ("transport", ("reliable",))),
}


@dataclass
class LinkConfig:
    """Parameters of a link. A field that the model and options do not use (see
    :meth:`unused_fields`: ``rate_mbps`` with ``model='trace'``, ``ge_p`` without
    ``loss='gilbert'`` ...) must keep its default; any other value is refused.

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
        if not isinstance(self.in_order, bool):
            raise ValueError(f"in_order must be True or False, got {self.in_order!r}")
        for name in ("trace", "traces_dir"):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"{name} must be a string, got {getattr(self, name)!r}")
        _nonneg("rate_mbps", self.rate_mbps)
        if 0 < self.rate_mbps < MIN_RATE_MBPS:
            raise ValueError(f"rate_mbps must be 0 (no limit) or >= {MIN_RATE_MBPS:g} (1 kbit/s; slower rates make "
                             f"times overflow int64 nanoseconds), got {self.rate_mbps!r}")
        for name in ("delay_ms", "jitter_ms", "rto_ms"):
            _nonneg(name, getattr(self, name), MAX_TIME_MS)
        for name in ("loss_rate", "ge_p", "ge_r", "ge_loss_bad", "ge_loss_good"):
            _prob(name, getattr(self, name))
        if self.loss == "gilbert" and self.ge_p > 0 and self.ge_r == 0:
            raise ValueError("ge_r must be > 0 when ge_p > 0 (the bad state would never end), got ge_r=0")
        _int_in("queue_limit", self.queue_limit, 0)
        _int_in("trace_offset_ms", self.trace_offset_ms, 0, MAX_TIME_MS)
        _int_in("max_retries", self.max_retries, 0, MAX_RETRIES)
        if self.queue == "droptail" and self.queue_limit <= 0:
            raise ValueError(f"queue_limit must be > 0 for a droptail queue, got {self.queue_limit}")
        _int_in("header_bytes", self.header_bytes, 0)
        _int_in("mtu_bytes", self.mtu_bytes, self.header_bytes + 1, MAX_MTU_BYTES)
        if self.model == "trace" and self.mtu_bytes > TRACE_MAX_MTU_BYTES:
            raise ValueError(f"mtu_bytes must be <= {TRACE_MAX_MTU_BYTES} with the trace model (mahimahi refuses "
                             f"packets over 1504 bytes, its 4-byte TUN header included), got {self.mtu_bytes}")
        if self.model == "trace" and not self.trace:
            raise ValueError("the trace model needs trace= (a trace name or a mahimahi trace file), got ''")
        defaults = {f.name: f.default for f in fields(self)}
        for name, (cond, wanted) in self.unused_fields().items():
            value = getattr(self, name)
            if value != defaults[name]:
                raise ValueError(f"{name}={value!r} is not used by this link: it applies only with {wanted} "
                                 f"(got {cond}); leave it at its default {defaults[name]!r}")

    def unused_fields(self) -> dict[str, tuple[str, str]]:
        """Fields this config's model and options do not use (see :func:`unused_fields_of`)."""
        return unused_fields_of(asdict(self))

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


def unused_fields_of(values: dict) -> dict[str, tuple[str, str]]:
    """Fields that a link with these values would not use.

    Args:
        values: every :class:`LinkConfig` field -> value (only ``model``, ``loss``, ``queue``,
            ``transport`` and ``jitter_ms`` are read), e.g. ``asdict(config)``.

    Returns:
        field -> (what the values have, what the field needs), e.g.
        ``{"rate_mbps": ("model='trace'", "model='netem'")}``.
    """
    out = {}
    for name, conditions in _USED_WHEN.items():
        for cond, wanted in conditions:
            if cond == "jitter_ms":
                ok, have, need = values["jitter_ms"] > 0, f"jitter_ms={values['jitter_ms']!r}", "jitter_ms > 0"
            elif cond == "jitter_ms or transport":
                ok = values["jitter_ms"] > 0 or values["transport"] == "reliable"
                have = f"jitter_ms={values['jitter_ms']!r}, transport={values['transport']!r}"
                need = "jitter_ms > 0 or transport='reliable'"
            else:
                ok, have = values[cond] in wanted, f"{cond}={values[cond]!r}"
                need = " or ".join(f"{cond}={v!r}" for v in wanted)
            if not ok:
                out[name] = (have, need)
                break
    return out


def link_fields() -> list:
    """The dataclass fields of :class:`LinkConfig` (for building command-line options)."""
    return list(fields(LinkConfig))
