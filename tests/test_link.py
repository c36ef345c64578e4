"""Tests of the link models: trace-driven delivery against a naive mahimahi loop, rate, queue,
loss, transport, jitter, registry and trace lookup."""


import numpy as np
import pytest

from teleop_sim.link import (DEFAULT_STREAMS, LinkConfig, TraceError, load_trace, make_link,
                             simulate_streams, trace_from_array)
from teleop_sim.link.links import Link
from teleop_sim.link.servers import TraceServer
from teleop_sim.link.traces import OPPORTUNITY_BYTES, resolve_trace

SMALL_TRACE = [1, 1, 3, 4, 4, 4, 7, 10]  # ms; period 10 ms, 8 opportunities per period


def naive_mahimahi(trace_ms, send_ns, packet_sizes):
    """Direct per-opportunity emulation of mahimahi's LinkQueue::rationalize.

    Each opportunity (trace entry + period wraps) grants 1504 bytes, served from the head of the
    FIFO; surplus passes on within the opportunity and is lost when the queue is empty; a packet
    enqueued at t only sees opportunities at times > t. Returns the departure time (ns) of each
    message's last packet.
    """
    period = trace_ms[-1]
    packets = [(t, i, s) for i, (t, sizes) in enumerate(zip(send_ns, packet_sizes)) for s in sizes]
    left_per_msg = [len(s) for s in packet_sizes]
    depart = [None] * len(send_ns)
    queue, p, j = [], 0, 0
    while any(d is None for d in depart):
        q, r = divmod(j, len(trace_ms))
        t_opp = (q * period + trace_ms[r]) * 1_000_000
        j += 1
        while p < len(packets) and packets[p][0] < t_opp:
            queue.append(list(packets[p]))
            p += 1
        budget = OPPORTUNITY_BYTES
        while budget > 0 and queue:
            head = queue[0]
            head[2] -= budget
            budget = 0
            if head[2] <= 0:
                budget = -head[2]
                queue.pop(0)
                left_per_msg[head[1]] -= 1
                if left_per_msg[head[1]] == 0:
                    depart[head[1]] = t_opp
    return np.array(depart)


def _sizes(link, payload):
    """Bytes mahimahi charges per packet: the IP packet plus the 4-byte TUN header."""
    k, _ = link.packetise(payload)
    return [(link._packet_sizes(int(n), int(kk)) + 4).tolist() for n, kk in zip(payload, k)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_trace_delivery_matches_naive_mahimahi_loop(tmp_path, seed):
    path = tmp_path / "small.up"
    path.write_text("\n".join(map(str, SMALL_TRACE)) + "\n")
    link = make_link("trace", trace=str(path))
    rng = np.random.default_rng(seed)
    n = 40
    send = np.sort(rng.integers(0, 60_000_000, n))
    send[::7] = (send[::7] // 1_000_000) * 1_000_000  # some sends exactly on opportunity times
    send = np.sort(send)
    payload = rng.choice([0, 10, 1400, 1472, 1473, 3000, 6000, 9000], n)
    d = link.transmit(send, payload)
    ref = naive_mahimahi(SMALL_TRACE, send.tolist(), _sizes(link, payload))
    np.testing.assert_array_equal(d.depart_time_ns, ref)
    np.testing.assert_array_equal(d.arrival_time_ns, ref)  # no delay configured
    e = link.transmit(send, payload, force_event_loop=True)
    np.testing.assert_array_equal(e.arrival_time_ns, ref)


def test_trace_empty_queue_rule_and_base_delay(tmp_path):
    path = tmp_path / "small.up"
    path.write_text("\n".join(map(str, SMALL_TRACE)))
    link = make_link("trace", trace=str(path))
    # 2 KB update = 2 packets (1472 + 528 payload), 2056 wire bytes -> ceil(2056/1504) = 2 opportunities
    d = link.transmit([0], [2000])
    assert d.packets[0] == 2 and d.wire_bytes[0] == 2056
    assert d.arrival_time_ns[0] == 1_000_000  # the two opportunities at 1 ms
    d = link.transmit([1_000_000], [2000])  # opportunities at 1 ms are not after the send
    assert d.arrival_time_ns[0] == 4_000_000  # 3 ms, then 4 ms
    d = link.transmit([9_500_000], [1000])  # the last trace entry, 10 ms
    assert d.arrival_time_ns[0] == 10_000_000
    d = link.transmit([10_000_000], [2000])  # wraps: the trace repeats every 10 ms (11, 11 ms)
    assert d.arrival_time_ns[0] == 11_000_000
    link = make_link("trace", trace=str(path), delay_ms=20)
    assert link.transmit([0], [2000]).arrival_time_ns[0] == 21_000_000
    shifted = make_link("trace", trace=str(path), trace_offset_ms=2)  # session 0 = trace 2 ms
    assert shifted.transmit([0], [2000]).arrival_time_ns[0] == 2_000_000  # trace 3 and 4 ms
    mem = Link(LinkConfig(model="trace", trace=str(path)))
    mem.server = TraceServer(trace_from_array(SMALL_TRACE))
    assert mem.transmit([0], [2000]).arrival_time_ns[0] == 1_000_000


def test_rate_server_exact_times():
    link = make_link("netem", rate_mbps=1.0, delay_ms=10, header_bytes=0, mtu_bytes=1000)
    # 1000 bytes at 1 Mbit/s = 8 ms; the second message queues behind the first
    d = link.transmit([0, 1_000_000, 50_000_000], [1000, 1000, 500])
    np.testing.assert_array_equal(d.depart_time_ns, [8_000_000, 16_000_000, 54_000_000])
    np.testing.assert_array_equal(d.arrival_time_ns, [18_000_000, 26_000_000, 64_000_000])
    np.testing.assert_array_equal(d.queue_delay_ns, [8_000_000, 15_000_000, 4_000_000])


def test_ideal_link_delivers_at_send_time():
    d = make_link("ideal").transmit([5, 7], [10, 10_000_000])
    np.testing.assert_array_equal(d.arrival_time_ns, [5, 7])
    assert not d.lost.any()


def test_droptail_packets_unreliable_and_reliable():
    base = dict(rate_mbps=1.0, header_bytes=0, mtu_bytes=1000, queue="droptail", queue_limit=4)
    # 10-packet message into a 4-packet queue: the first 4 fit, 6 are dropped
    d = make_link("netem", **base).transmit([0], [10_000])
    assert d.lost[0] and d.dropped_packets[0] == 6 and d.arrival_time_ns[0] == -1
    r = make_link("netem", transport="reliable", rto_ms=50, **base).transmit([0], [10_000])
    assert not r.lost[0] and r.retransmissions[0] >= 6
    assert r.delay_ns[0] > 10 * 8_000_000  # longer than sending 10 packets back to back
    # mahimahi counts waiting packets only: with the queue drained, a later message fits again
    d = make_link("netem", **base).transmit([0, 40_000_000], [4000, 3000])
    assert not d.lost.any() and d.dropped_packets.sum() == 0


def test_droptail_bytes_limit():
    d = make_link("netem", rate_mbps=1.0, header_bytes=0, mtu_bytes=1000, queue="droptail",
                  queue_limit=2500, queue_unit="bytes").transmit([0, 0], [2000, 600])
    # 2 packets of 1000 fit (2000 <= 2500), the 600-byte message's packet fits the 500 left? no: 600 > 500
    assert not d.lost[0] and d.lost[1] and d.dropped_packets[1] == 1


def test_unreliable_bernoulli_loss_rate_and_paths_agree():
    link = make_link("netem", rate_mbps=20, delay_ms=30, loss="bernoulli", loss_rate=0.1)
    send = np.arange(3000) * 10_000_000
    d = link.transmit(send, np.full(3000, 100), seed=3)
    assert abs(d.lost.mean() - 0.1) < 0.02
    e = link.transmit(send, np.full(3000, 100), seed=3, force_event_loop=True)
    np.testing.assert_array_equal(d.arrival_time_ns, e.arrival_time_ns)
    # a 10-packet message survives with probability 0.9**10
    big = link.transmit(np.arange(2000) * 50_000_000, np.full(2000, 14_000), seed=4)
    assert abs((~big.lost).mean() - 0.9 ** 10) < 0.04


def test_gilbert_elliott_loss_is_bursty_with_stationary_rate():
    link = make_link("netem", loss="gilbert", ge_p=0.02, ge_r=0.25)
    d = link.transmit(np.arange(20_000) * 1_000_000, np.full(20_000, 100), seed=5)
    pi_bad = 0.02 / 0.27
    assert abs(d.lost.mean() - pi_bad) < 0.02
    lost = d.lost.astype(int)
    p_loss_after_loss = (lost[1:] & lost[:-1]).sum() / max(lost[:-1].sum(), 1)
    assert p_loss_after_loss > 0.6  # bursts: stays bad with probability 0.75


def test_reliable_loss_recovers_every_message_with_larger_delay():
    cfg = dict(rate_mbps=10, delay_ms=20, loss="bernoulli", loss_rate=0.2)
    send = np.arange(200) * 20_000_000
    u = make_link("netem", **cfg).transmit(send, np.full(200, 3000), seed=1)
    r = make_link("netem", transport="reliable", rto_ms=100, **cfg).transmit(send, np.full(200, 3000), seed=1)
    assert u.lost.sum() > 50 and not r.lost.any()
    assert r.retransmissions.sum() > 0
    assert np.median(r.delay_ns[r.retransmissions > 0]) > 100_000_000 + 20_000_000


def test_jitter_keeps_order_and_stays_within_bounds():
    link = make_link("netem", delay_ms=50, jitter_ms=10)
    send = np.arange(500) * 2_000_000
    d = link.transmit(send, np.full(500, 100), seed=2)
    assert np.all(np.diff(d.arrival_time_ns) >= 0)
    assert d.delay_ns.min() >= 40_000_000 and d.delay_ns.max() <= 60_000_000 + 2_000_000 * 10
    free = make_link("netem", delay_ms=50, jitter_ms=10, in_order=False, jitter_distribution="normal")
    f = free.transmit(send, np.full(500, 100), seed=2)
    assert np.any(np.diff(f.arrival_time_ns) < 0)  # reordering allowed
    assert abs(np.std(f.delay_ns) - 10_000_000) < 1_500_000


def test_same_seed_same_delivery():
    link = make_link("netem", rate_mbps=5, jitter_ms=5, delay_ms=10, loss="gilbert", ge_p=0.05, ge_r=0.3)
    send = np.arange(100) * 10_000_000
    a, b = link.transmit(send, np.full(100, 2000), seed=9), link.transmit(send, np.full(100, 2000), seed=9)
    np.testing.assert_array_equal(a.arrival_time_ns, b.arrival_time_ns)
    c = link.transmit(send, np.full(100, 2000), seed=10)
    assert not np.array_equal(a.lost, c.lost)


def test_registry_and_config_errors():
    with pytest.raises(ValueError, match="unknown link model 'wifi'; expected one of: ideal, netem, trace"):
        make_link("wifi")
    with pytest.raises(ValueError, match=r"unknown link parameters \['latency'\]"):
        make_link("netem", latency=3)
    with pytest.raises(ValueError, match="delay_ms must be a finite number >= 0, got -3"):
        LinkConfig(model="netem", delay_ms=-3)
    with pytest.raises(ValueError, match="loss must be one of: none, bernoulli, gilbert; got 'random'"):
        LinkConfig(loss="random")
    with pytest.raises(ValueError, match="queue_limit must be > 0 for a droptail queue"):
        LinkConfig(queue="droptail")
    with pytest.raises(ValueError, match="the trace model needs trace="):
        LinkConfig(model="trace")
    with pytest.raises(ValueError, match="send_time_ns must be >= 0 and non-decreasing"):
        make_link("netem").transmit([5, 3], [1, 1])


def test_trace_lookup_and_parsing(tmp_path, monkeypatch):
    (tmp_path / "mahimahi").mkdir()
    (tmp_path / "mahimahi" / "Verizon-LTE-short.up").write_text("2\n5\n5\n9\n")
    monkeypatch.setenv("TELEOP_TRACES_DIR", str(tmp_path))
    t = load_trace("verizon-lte-up")
    assert t.period_ms == 9 and t.opportunities_ms.tolist() == [2, 5, 5, 9]
    assert abs(t.mean_rate_bps - 4 * 1504 * 8 * 1000 / 9) < 1e-6
    with pytest.raises(TraceError, match="unknown trace 'sprint-5g'.*verizon-lte-up"):
        resolve_trace("sprint-5g")
    with pytest.raises(TraceError, match="should be at .*does not exist"):
        resolve_trace("tmobile-lte-up")
    bad = tmp_path / "bad.up"
    for text, msg in (("3\n2\n", "non-decreasing"), ("0\n0\n", "nonzero amount of time"),
                      ("1\n\n2\n", "invalid empty line"), ("a\n", r"bad.up:1: expected a non-negative integer millisecond")):
        bad.write_text(text)
        with pytest.raises(TraceError, match=msg):
            load_trace(str(bad))


def test_streams_over_identical_link_copies():
    assert [s.frame_bytes for s in DEFAULT_STREAMS][0] == 640 * 480 * 5 == 1_536_000
    link = make_link("netem", rate_mbps=50, delay_ms=10)
    out = simulate_streams(link, 1_000_000_000, seed=0)
    raw, pc = out["rgbd_raw"], out["pointcloud"]
    assert len(raw) == 30 and raw.send_time_ns[1] == 33_333_333
    # raw frames need 245 ms each at 50 Mbit/s: the queue grows without bound
    assert raw.delay_ns[-1] > raw.delay_ns[0] * 20
    assert pc.delay_ns[0] < raw.delay_ns[0]


def test_real_verizon_trace_is_fast_and_plausible():  # the packaged trace (teleop_sim/data/traces)
    link = make_link("trace", trace="verizon-lte-up")
    t = link.server.trace
    assert 1e6 < t.mean_rate_bps < 50e6
    send = np.arange(3000) * 33_333_333
    d = link.transmit(send, np.full(3000, 1_536_000))
    assert not d.lost.any() and np.all(np.diff(d.arrival_time_ns) >= 0)
