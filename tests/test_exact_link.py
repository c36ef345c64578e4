"""Exact tests of the link: packetisation at the MTU boundaries, hand-computed retransmission
timelines, exact retry counts, jitter clipping, the Gilbert-Elliott stationary rate, and the
trace server at exact multiples of an opportunity and across the trace period."""

import numpy as np
import pytest

from teleop_sim.link import make_link, trace_from_array
from teleop_sim.link.loss import GilbertElliottLoss
from teleop_sim.link.servers import TraceServer
from teleop_sim.link.traces import OPPORTUNITY_BYTES

MS = 1_000_000


@pytest.mark.parametrize("force_event_loop", [False, True])
def test_packets_and_wire_bytes_at_the_mtu_boundaries(force_event_loop):
    link = make_link("netem", rate_mbps=1.0, mtu_bytes=1000, header_bytes=28)  # 972 payload bytes a packet
    payload = [0, 1, 972, 973, 1944, 1945]
    send = np.arange(6) * 100 * MS  # far apart: every message finds an empty link
    d = link.transmit(send, payload, force_event_loop=force_event_loop)
    np.testing.assert_array_equal(d.packets, [1, 1, 1, 2, 2, 3])
    wire = np.array(payload) + 28 * np.array([1, 1, 1, 2, 2, 3])
    np.testing.assert_array_equal(d.wire_bytes, wire)
    # 1 Mbit/s = 8000 ns a byte; every packet, the last one too, carries its header on the wire
    np.testing.assert_array_equal(d.depart_time_ns - send, wire * 8000)


def test_reliable_retransmission_timeline_hand_computed():
    """One 3-packet message into a 1-packet drop-tail queue at 1 Mbit/s (8 ms a packet), delay 5 ms,
    RTO 50 ms. Round 0: packet 1 served 0-8 ms, 2 dropped; timer 8 + 5 + 50 = 63 ms. Round 1:
    served 63-71 ms, 1 dropped; timer 71 + 5 + 50 = 126 ms. Round 2: served 126-134 ms; arrival
    134 + 5 = 139 ms."""
    cfg = dict(rate_mbps=1.0, mtu_bytes=1000, header_bytes=0, delay_ms=5, queue="droptail", queue_limit=1,
               transport="reliable", rto_ms=50)
    d = make_link("netem", max_retries=2, **cfg).transmit([0], [3000])
    assert not d.lost[0]
    assert (d.depart_time_ns[0], d.arrival_time_ns[0]) == (134 * MS, 139 * MS)
    assert (d.dropped_packets[0], d.retransmissions[0], d.lost_packets[0]) == (3, 3, 0)
    # one round fewer: the last packet is never sent again, the message is lost
    e = make_link("netem", max_retries=1, **cfg).transmit([0], [3000])
    assert e.lost[0] and e.arrival_time_ns[0] == -1
    assert (e.dropped_packets[0], e.retransmissions[0]) == (3, 2)


@pytest.mark.parametrize("retries", [0, 1, 3])
def test_total_loss_retries_exactly_max_retries_rounds(retries):
    link = make_link("netem", rate_mbps=10, loss="bernoulli", loss_rate=1.0, transport="reliable",
                     max_retries=retries, rto_ms=10, mtu_bytes=1000, header_bytes=0)
    d = link.transmit([0, 500 * MS], [2000, 500])  # 2 packets and 1 packet
    assert d.lost.all()
    np.testing.assert_array_equal(d.retransmissions, [2 * retries, retries])
    np.testing.assert_array_equal(d.lost_packets, [2 * (retries + 1), retries + 1])


def test_jitter_never_arrives_before_departure():
    link = make_link("netem", rate_mbps=8, delay_ms=1, jitter_ms=50, in_order=False)  # jitter >> delay
    send = np.arange(400) * 10 * MS
    d = link.transmit(send, np.full(400, 972), seed=3)  # 1000 wire bytes = 1 ms at 8 Mbit/s
    np.testing.assert_array_equal(d.depart_time_ns, send + MS)
    assert np.all(d.arrival_time_ns >= d.depart_time_ns)
    clipped = d.arrival_time_ns == d.depart_time_ns  # jitter below -1 ms: clipped to the departure
    assert 0.4 < clipped.mean() < 0.58  # P(U(-50, 50) < -1) = 0.49
    assert (d.arrival_time_ns - d.depart_time_ns).max() > 40 * MS  # and up to delay + 50 ms late


def test_gilbert_elliott_stationary_loss_hand_computed():
    ge = GilbertElliottLoss(p=0.1, r=0.3, loss_bad=0.8, loss_good=0.05, rng=np.random.default_rng(0))
    # pi_bad = p / (p + r) = 0.25: 0.25 * 0.8 + 0.75 * 0.05 = 0.2375
    assert ge.mean_loss == pytest.approx(0.2375, abs=1e-12)
    assert ge.draw(200_000).mean() == pytest.approx(0.2375, abs=0.01)
    never_bad = GilbertElliottLoss(p=0.0, r=0.5, loss_bad=1.0, loss_good=0.02, rng=np.random.default_rng(1))
    assert never_bad.mean_loss == pytest.approx(0.02, abs=1e-12)


def test_trace_server_departure_at_exact_multiples_of_an_opportunity():
    server = TraceServer(trace_from_array([1, 1, 3, 4, 4, 4, 7, 10]))  # 8 opportunities, period 10 ms
    b = OPPORTUNITY_BYTES
    clocks = np.array([1, b, b + 1, 2 * b, 2 * b + 1, 8 * b, 8 * b + 1, 9 * b])
    # the opportunity serving byte c - 1: 0, 0, 1, 1, 2, 7, 8 (period 1, entry 0), 8
    np.testing.assert_array_equal(server.depart_ns(clocks), np.array([1, 1, 1, 1, 3, 10, 11, 11]) * MS)
    # a burst enqueued at t starts at the first opportunity strictly after t
    t = np.array([0, MS - 1, MS, 3 * MS, 9 * MS, 10 * MS, 10 * MS + 1])
    np.testing.assert_array_equal(server.start(t), np.array([0, 0, 2, 3, 7, 8, 8]) * b)


def test_trace_period_is_the_last_timestamp():
    trace = trace_from_array([2, 5, 5, 9])  # opportunities at 2, 5, 5, 9 ms, then 11, 14, 14, 18 ms, ...
    assert trace.period_ms == 9
    np.testing.assert_array_equal(trace.opportunity_time_ns([0, 3, 4, 5, 7, 8]),
                                  np.array([2, 9, 11, 14, 18, 20]) * MS)
    np.testing.assert_array_equal(trace.first_opportunity_after(np.array([9 * MS, 11 * MS, 18 * MS])), [4, 5, 8])
    assert trace.mean_rate_bps == pytest.approx(4 * OPPORTUNITY_BYTES * 8 / 0.009)


def test_vectorised_and_event_loop_agree_per_message_under_loss():
    link = make_link("netem", rate_mbps=20, delay_ms=7, loss="bernoulli", loss_rate=0.15, mtu_bytes=1000,
                     header_bytes=28)
    rng = np.random.default_rng(4)
    send = np.sort(rng.integers(0, 2_000 * MS, 300))
    payload = rng.choice([0, 500, 972, 973, 3000, 9000], 300)
    a = link.transmit(send, payload, seed=6)
    b = link.transmit(send, payload, seed=6, force_event_loop=True)
    for name in ("lost", "lost_packets", "packets", "wire_bytes", "arrival_time_ns", "depart_time_ns"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    # a message is lost exactly when one of its packets is
    np.testing.assert_array_equal(a.lost, a.lost_packets > 0)
    assert 0 < a.lost.sum() < 300 and (a.lost_packets > 1).any()
    rec = a.record(int(np.flatnonzero(a.lost)[0]))
    assert rec["lost"] and rec["arrival_time_ns"] is None and rec["delay_ns"] is None
    ok = int(np.flatnonzero(~a.lost)[0])
    assert a.record(ok)["delay_ns"] == int(a.arrival_time_ns[ok] - send[ok]) == int(a.delay_ns[ok])
    np.testing.assert_array_equal(a.delay_ns[a.lost], -1)


def test_in_order_arrivals_never_decrease_among_delivered_messages():
    link = make_link("netem", delay_ms=20, jitter_ms=15, loss="bernoulli", loss_rate=0.2)
    send = np.arange(300) * MS
    d = link.transmit(send, np.full(300, 100), seed=1)
    ok = ~d.lost
    assert np.all(np.diff(d.arrival_time_ns[ok]) >= 0)
    np.testing.assert_array_equal(d.arrival_time_ns[d.lost], -1)
    free = make_link("netem", delay_ms=20, jitter_ms=15, loss="bernoulli", loss_rate=0.2, in_order=False)
    f = free.transmit(send, np.full(300, 100), seed=1)
    np.testing.assert_array_equal(f.lost, d.lost)  # same loss draws
    # in order = the running maximum of the free arrivals, over delivered messages only
    np.testing.assert_array_equal(d.arrival_time_ns[ok], np.maximum.accumulate(f.arrival_time_ns[ok]))


def test_fractional_delay_and_a_clean_start_of_the_gilbert_chain():
    d = make_link("netem", rate_mbps=1.0, mtu_bytes=1000, header_bytes=0, delay_ms=2.5).transmit([0, 3 * MS], [500, 250])
    np.testing.assert_array_equal(d.arrival_time_ns, [4 * MS + 2_500_000, 6 * MS + 2_500_000])  # 4 ms, then 2 ms queued behind
    # the chain starts good; with p = 0 it never leaves, so nothing is lost even with loss_bad = 1
    ge = GilbertElliottLoss(p=0.0, r=0.5, loss_bad=1.0, loss_good=0.0, rng=np.random.default_rng(1))
    assert not ge.draw(5000).any()
    # and with r = 0 it never comes back: everything after the first bad run is lost
    stuck = GilbertElliottLoss(p=0.05, r=0.0, loss_bad=1.0, loss_good=0.0, rng=np.random.default_rng(2))
    lost = stuck.draw(5000)
    first = int(np.argmax(lost))
    assert first > 0 and lost[first:].all() and not lost[:first].any()
