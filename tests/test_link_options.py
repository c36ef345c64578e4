"""Link options that the chosen model does not use are refused; bounds that keep times in int64."""

import numpy as np
import pytest

from teleop_sim.link import LinkConfig, make_link
from teleop_sim.link.config import LinkTimeOverflowError

REFUSED = [  # (config fields, message)
    (dict(model="trace", trace="x", rate_mbps=5.0), r"rate_mbps=5.0 is not used .*model='netem' \(got model='trace'\)"),
    (dict(model="netem", trace="verizon-lte-up"), r"trace='verizon-lte-up' is not used .*model='trace'"),
    (dict(model="netem", trace_offset_ms=3), r"trace_offset_ms=3 is not used"),
    (dict(model="netem", ge_p=0.1), r"ge_p=0.1 is not used .*loss='gilbert' \(got loss='none'\)"),
    (dict(model="netem", loss="bernoulli", ge_r=0.5), r"ge_r=0.5 .*loss='gilbert' \(got loss='bernoulli'\)"),
    (dict(model="netem", loss="gilbert", loss_rate=0.1), r"loss_rate=0.1 .*loss='bernoulli'"),
    (dict(model="ideal", delay_ms=5.0), r"delay_ms=5.0 .*model='netem' or model='trace' \(got model='ideal'\)"),
    (dict(model="ideal", loss_rate=0.1), r"loss_rate=0.1 .*model='netem' or model='trace'"),
    (dict(model="netem", queue_limit=10), r"queue_limit=10 .*queue='droptail'"),
    (dict(model="netem", queue_unit="bytes"), r"queue_unit='bytes' .*queue='droptail'"),
    (dict(model="netem", rto_ms=100.0), r"rto_ms=100.0 .*transport='reliable'"),
    (dict(model="netem", max_retries=3), r"max_retries=3 .*transport='reliable'"),
    (dict(model="netem", jitter_distribution="normal"), r"jitter_distribution='normal' .*jitter_ms > 0"),
    (dict(model="netem", in_order=False), r"in_order=False .*jitter_ms > 0 or transport='reliable'"),
    (dict(model="netem", rate_mbps=1e-4), r"rate_mbps must be 0 \(no limit\) or >= 0.001"),
    (dict(model="netem", rate_mbps=True), r"rate_mbps must be a finite number >= 0, got True"),
    (dict(model="netem", delay_ms=float("nan")), r"delay_ms must be a finite number >= 0, got nan"),
    (dict(model="netem", delay_ms=86_400_001.0), r"delay_ms must be at most 8.64e\+07"),
    (dict(model="trace", trace="x", trace_offset_ms=86_400_001), r"trace_offset_ms must be an integer in"),
    (dict(model="netem", transport="reliable", max_retries=1001), r"max_retries must be an integer in \[0, 1000\]"),
    (dict(model="trace", trace="x", mtu_bytes=1501), r"mtu_bytes must be <= 1500 with the trace model"),
    (dict(model="netem", mtu_bytes=70_000), r"mtu_bytes must be an integer in \[29, 65535\]"),
    (dict(model="netem", loss="bernoulli", loss_rate=float("nan")), r"loss_rate must be a probability"),
    (dict(model="netem", in_order="yes"), r"in_order must be True or False, got 'yes'"),
]


@pytest.mark.parametrize("kw,msg", REFUSED, ids=[f"r{i}" for i in range(len(REFUSED))])
def test_refused(kw, msg):
    with pytest.raises(ValueError, match=msg):
        LinkConfig(**kw)


def test_applicable_options_and_defaults_are_accepted():
    LinkConfig(model="netem", rate_mbps=0.001, jitter_ms=1.0, jitter_distribution="normal", in_order=False)
    LinkConfig(model="netem", loss="gilbert", ge_p=0.1, ge_r=0.5, transport="reliable", rto_ms=50.0, in_order=False)
    LinkConfig(model="trace", trace="x", mtu_bytes=1500, queue="droptail", queue_limit=5, queue_unit="bytes")
    LinkConfig(model="ideal", rate_mbps=0.0, mtu_bytes=9000)  # a default value is not an option given
    assert LinkConfig(model="trace", trace="x").unused_fields()["rate_mbps"] == ("model='trace'", "model='netem'")


def test_times_beyond_int64_are_refused(tmp_path):
    slow = make_link("netem", rate_mbps=0.001)
    assert slow.transmit([0], [1000]).depart_time_ns[0] == 8_000_000_000 + 224_000_000  # 1028 bytes at 1 kbit/s
    with pytest.raises(LinkTimeOverflowError, match="beyond the int64 nanosecond limit"):
        slow.transmit(np.arange(3), [10**15] * 3)
    path = tmp_path / "sparse.up"
    path.write_text("4000000000000\n")  # one opportunity every 127 years
    with pytest.raises(LinkTimeOverflowError, match="periods of 4000000000000 ms"):
        make_link("trace", trace=str(path)).transmit([0], [10**6])
