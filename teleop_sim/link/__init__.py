"""Link models: ideal, netem-like (rate, delay, jitter, loss, drop-tail queue), trace-driven.

Models are chosen by name from :data:`LINK_MODELS`::

    link = make_link("trace", trace="verizon-lte-up", delay_ms=20)
    d = link.transmit(send_time_ns, payload_bytes, seed=0)   # Delivery: arrival times, losses

See ``docs/link.md`` for the semantics and :mod:`teleop_sim.link.links` for the pipeline.
"""

from __future__ import annotations

from teleop_sim.link.config import MODELS, LinkConfig
from teleop_sim.link.links import Delivery, Link
from teleop_sim.link.streams import DEFAULT_STREAMS, StreamSpec, simulate_streams
from teleop_sim.link.traces import TRACE_NAMES, Trace, TraceError, load_trace, trace_from_array

#: name -> one-line description.
LINK_MODELS: dict[str, str] = {
    "ideal": "no delay, no loss: arrival = send time",
    "netem": "rate limit + one-way delay + jitter, Bernoulli/Gilbert-Elliott loss, drop-tail queue",
    "trace": "mahimahi packet-delivery trace + one-way delay, with the same loss/queue/transport options",
}
if tuple(LINK_MODELS) != MODELS:  # one list of names (a programming error, not user input)
    raise RuntimeError(f"LINK_MODELS {tuple(LINK_MODELS)} and config.MODELS {MODELS} disagree")


def make_link(config: LinkConfig | str | None = None, **params) -> Link:
    """A link from a config, or from a model name plus :class:`LinkConfig` fields.

    A bad name raises ValueError listing the models; an unknown parameter lists the known ones.
    """
    if isinstance(config, LinkConfig):
        if params:
            raise ValueError(f"pass either a LinkConfig or parameters, got both ({sorted(params)})")
        return Link(config)
    name = config if config is not None else params.pop("model", "ideal")
    if name not in LINK_MODELS:
        raise ValueError(f"unknown link model {name!r}; expected one of: {', '.join(LINK_MODELS)}")
    return Link(LinkConfig.from_dict({"model": name, **params}))


__all__ = ["DEFAULT_STREAMS", "Delivery", "LINK_MODELS", "Link", "LinkConfig", "StreamSpec", "TRACE_NAMES",
           "Trace", "TraceError", "load_trace", "make_link", "simulate_streams", "trace_from_array"]
