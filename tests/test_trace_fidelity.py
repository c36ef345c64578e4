"""Trace-driven delivery against an independent computation of mahimahi's rule, with the 4-byte
TUN header counted, on an irregular hand-made trace and message sizes at exact boundaries."""

import numpy as np
import pytest

from teleop_sim.link import make_link

# ms; irregular gaps, a burst of 3 opportunities at 4 ms, a long gap, period 23 ms
IRREGULAR_TRACE = [2, 4, 4, 4, 5, 11, 12, 12, 20, 23]


def mahimahi_departures(trace_ms, send_ns, payloads, mtu=1500, ip_udp=28, tun=4, opportunity=1504):
    """Departure time (ns) of each message's last packet, written from mahimahi's link_queue.cc.

    Packets: payload split into ``mtu - ip_udp`` byte shares (at least one packet); each packet
    is charged share + ip_udp + tun bytes (``contents.size()`` of the TUN read). The trace repeats
    with period = last entry. At each opportunity time T (in order), first every packet sent
    strictly before T joins the FIFO (``rationalize(now)`` runs before the enqueue, so a packet
    sent at T misses T), then the opportunity grants ``opportunity`` bytes, given to the head
    packet byte by byte; a finished packet leaves at T and the rest goes to the next; when the
    queue is empty the rest is lost.
    """
    share = mtu - ip_udp
    packets = []  # [send time, message, bytes left]
    for m, (t, n) in enumerate(zip(send_ns, payloads)):
        k = max(1, -(-n // share))
        for j in range(k):
            body = share if j < k - 1 else n - (k - 1) * share
            packets.append([t, m, body + ip_udp + tun])
    remaining = {}
    for _, m, _ in packets:
        remaining[m] = remaining.get(m, 0) + 1
    depart = [None] * len(send_ns)
    queue = []
    nxt = 0
    period = trace_ms[-1]
    wrap = 0
    while None in depart:
        for entry in trace_ms:
            t_opp = (wrap * period + entry) * 1_000_000
            while nxt < len(packets) and packets[nxt][0] < t_opp:
                queue.append(packets[nxt])
                nxt += 1
            grant = opportunity
            while grant > 0 and queue:
                head = queue[0]
                used = min(grant, head[2])
                head[2] -= used
                grant -= used
                if head[2] == 0:
                    queue.pop(0)
                    remaining[head[1]] -= 1
                    if remaining[head[1]] == 0:
                        depart[head[1]] = t_opp
        wrap += 1
    return depart


@pytest.fixture
def trace_link(tmp_path):
    path = tmp_path / "irregular.up"
    path.write_text("\n".join(map(str, IRREGULAR_TRACE)) + "\n")
    return make_link("trace", trace=str(path))


# (payload, the opportunity it leaves at when sent at 0 on an empty link)
BOUNDARY_CASES = [
    (0, 2),        # 0 + 28 + 4 = 32 bytes: one opportunity
    (1472, 2),     # 1500-byte IP packet + 4 = 1504: exactly fills the opportunity at 2 ms
    (1473, 4),     # one byte more: 2 packets, 1504 + 33 bytes: the second needs the opportunity at 4 ms
    (2944, 4),     # 2 full packets = 2 x 1504: exactly 2 opportunities (2 ms, 4 ms)
    (2945, 4),     # 3 packets; the third rides the second opportunity at 4 ms
    (4416, 4),     # 3 full packets: 3 opportunities 2, 4, 4
    (5888, 4),     # 4 full packets: 2, 4, 4, 4
    (5889, 5),     # one byte more: the 5th packet (33 B) needs the opportunity at 5 ms
    (7360, 5),     # 5 full packets: 2, 4, 4, 4, 5
    (7361, 11),    # one byte more: the next opportunity is at 11 ms
]


@pytest.mark.parametrize("payload,leave_ms", BOUNDARY_CASES)
def test_single_message_at_exact_boundaries(trace_link, payload, leave_ms):
    d = trace_link.transmit([0], [payload])
    assert d.depart_time_ns[0] == leave_ms * 1_000_000
    assert mahimahi_departures(IRREGULAR_TRACE, [0], [payload]) == [leave_ms * 1_000_000]
    e = trace_link.transmit([0], [payload], force_event_loop=True)
    assert e.depart_time_ns[0] == leave_ms * 1_000_000


def test_tun_header_shifts_a_message_by_one_opportunity(tmp_path):
    # one opportunity per ms. 376 full packets are 376 x 1500 = 564,000 IP bytes = exactly 375
    # opportunities if the TUN header were not counted; with it they need 376 (one per packet)
    path = tmp_path / "every-ms.up"
    path.write_text("1\n")
    link = make_link("trace", trace=str(path))
    d = link.transmit([0], [376 * 1472])
    assert d.packets[0] == 376 and d.wire_bytes[0] == 564_000
    assert d.depart_time_ns[0] == 376 * 1_000_000
    assert mahimahi_departures([1], [0], [376 * 1472]) == [376 * 1_000_000]


def test_surplus_passes_to_the_next_message_exactly(trace_link):
    # message A: 1000 payload -> 1032 bytes; 472 bytes of the 2 ms opportunity are left for B,
    # sent at the same time (both enqueued before 2 ms): 440 payload (472 bytes) fits, 441 does not
    fits = trace_link.transmit([100, 200], [1000, 440])
    assert fits.depart_time_ns.tolist() == [2_000_000, 2_000_000]
    spills = trace_link.transmit([100, 200], [1000, 441])
    assert spills.depart_time_ns.tolist() == [2_000_000, 4_000_000]
    # sent after 2 ms, B cannot use A's surplus: it is wasted (the queue was empty)
    late = trace_link.transmit([100, 2_000_000], [1000, 440])
    assert late.depart_time_ns.tolist() == [2_000_000, 4_000_000]


@pytest.mark.parametrize("seed", [3, 4])
def test_random_streams_match_the_independent_computation(trace_link, seed):
    rng = np.random.default_rng(seed)
    n = 60
    send = np.sort(rng.integers(0, 80_000_000, n))
    send[::5] = (send[::5] // 1_000_000) * 1_000_000  # some sends exactly on opportunity times
    send = np.sort(send)
    boundary = [0, 1, 440, 441, 1472, 1473, 2944, 2945, 5888, 5889]
    payload = rng.choice(boundary + [300, 9000, 20_000], n)
    ref = mahimahi_departures(IRREGULAR_TRACE, send.tolist(), payload.tolist())
    assert trace_link.transmit(send, payload).depart_time_ns.tolist() == ref
    assert trace_link.transmit(send, payload, force_event_loop=True).depart_time_ns.tolist() == ref


def test_byte_queue_counts_the_tun_header(tmp_path):
    # mahimahi's DroppingPacketQueue counts contents.size() (IP + 4): a 3008-byte limit holds two
    # 1504-byte packets; 3007 holds one (a count without the header would still fit 2 x 1500)
    path = tmp_path / "slow.up"
    path.write_text("1000\n")
    link = make_link("trace", trace=str(path), queue="droptail", queue_limit=3008, queue_unit="bytes")
    d = link.transmit([0], [4 * 1472])
    assert d.dropped_packets[0] == 2  # 4 packets arrive at once: 2 fit, 2 do not
    link = make_link("trace", trace=str(path), queue="droptail", queue_limit=3007, queue_unit="bytes")
    assert link.transmit([0], [4 * 1472]).dropped_packets[0] == 3
