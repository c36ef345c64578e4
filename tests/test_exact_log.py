"""Exact tests of the log reader: truncation keeps *every* message of *every* complete chunk (chunk
boundaries found independently, by walking the MCAP record framing), a lost channel record keeps
every topic right, arrival ties, and out-of-order link statistics and stream batches."""

import io
import json
import struct
import warnings

import numpy as np
import pytest

from inc3d.graph import Box, IncrementalUpdate, Relation, Scene, SceneObject
from teleop_sim.log import (FORMAT_NAME, FORMAT_VERSION, LogReader, LogRecoveryWarning, SessionWriter,
                            encode_scene, encode_update, topics)

MAGIC = b"\x89MCAP0\r\n"
OP_CHUNK, OP_CHANNEL = 0x06, 0x04
IDS = [41, 7, 300, 12, 95]  # not positions


def _scene():
    rng = np.random.default_rng(3)
    objs = [SceneObject(i, ["chair", "table", "sofa"][k % 3], Box(rng.uniform(0, 4, 3), rng.uniform(0.3, 1.5, 3),
                                                                   rng.uniform(-3, 3)), None, f"a-{i}")
            for k, i in enumerate(IDS)]
    rels = [Relation(IDS[0], 3, IDS[2]), Relation(IDS[4], 0, IDS[1])]
    return Scene("room-x", "bedroom", objs, rels, [0, 0, 4, 4])


def _metadata():
    return {"format": FORMAT_NAME, "format_version": str(FORMAT_VERSION), "scene_id": "room-x",
            "room_type": "bedroom", "source": "test", "seed": "3", "link": json.dumps({"model": "ideal"}),
            "noise": "{}", "robot": "{}", "streams": "[]", "versions": "{}"}


def _stat(seq, t_send, t_arr, pad):
    return {"stream": "updates", "sequence": seq, "step": seq, "payload_bytes": 100 + pad, "wire_bytes": 128 + pad,
            "packets": 1, "send_time_ns": t_send, "arrival_time_ns": t_arr, "delay_ns": t_arr - t_send,
            "queue_delay_ns": 0, "lost": False, "lost_packets": 0, "dropped_packets": 0, "retransmissions": 0}


def _write(path, n_stats=60, chunk_size=700):
    """Updates with an arrival tie (sequences 3 and 1 arrive together), link stats written in a
    shuffled sequence order, and stream batches written last-first."""
    scene = _scene()
    rng = np.random.default_rng(5)
    with SessionWriter(path, chunk_size=chunk_size) as w:
        w.write_metadata(_metadata())
        w.write(topics.GROUND_TRUTH, encode_scene(scene), 0, 0)
        arrivals = {0: 900, 3: 500, 1: 500, 2: 700}  # seq -> arrival ns; 3 and 1 tie
        for seq, t_arr in arrivals.items():
            o = scene.objects[seq]
            u = IncrementalUpdate("room-x", seq, [o], [])
            w.write(topics.UPDATES, encode_update(u, seq, 100 * seq), t_arr, 100 * seq, seq)
        for seq in rng.permutation(n_stats).tolist():
            pad = int(rng.integers(0, 10_000))
            w.write(topics.LINK_STATS, json.dumps(_stat(seq, 10 * seq, 10 * seq + 7, pad)).encode(),
                    10 * seq + 7, 10 * seq, seq)
        for first in (6, 3, 0):  # batches of 3 frames, written out of order
            frames = list(range(first, first + 3))
            msg = {"stream": "pointcloud", "rate_hz": 10.0, "first_frame": first,
                   "frame_bytes": [1000 + f for f in frames], "wire_bytes": [1100 + f for f in frames],
                   "packets": [1] * 3, "send_time_ns": [100 * f for f in frames],
                   "arrival_time_ns": [None if f == 4 else 100 * f + 9 for f in frames], "lost": [f == 4 for f in frames]}
            w.write(topics.STREAM_FRAMES, json.dumps(msg).encode(), 100 * first, 100 * first, first)


def _records(data):
    """(opcode, start, end) of every complete top-level record after the magic: MCAP framing is
    opcode (1 byte) + content length (uint64 LE) + content."""
    out, pos = [], len(MAGIC)
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        end = pos + 9 + length
        if end > len(data):
            break
        out.append((op, pos, end))
        pos = end
    return out


def _chunk_messages(data, start, end):
    """Messages inside one chunk record, decoded by the mcap library alone."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    reader = StreamReader(io.BytesIO(MAGIC + data[start:end]), emit_chunks=False)
    msgs = []
    try:
        for r in reader.records:
            if isinstance(r, Message):
                msgs.append((r.channel_id, r.log_time, r.publish_time, r.sequence, bytes(r.data)))
    except Exception:
        pass  # the stream ends without a footer
    return msgs


def _topics_of_channels(data):
    from mcap.reader import make_reader

    summary = make_reader(io.BytesIO(data)).get_summary()
    return {cid: ch.topic for cid, ch in summary.channels.items()}


def _key(m):
    return (m.topic, m.log_time_ns, m.publish_time_ns, m.sequence, m.data)


@pytest.fixture(scope="module")
def log_bytes(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "s.mcap"
    _write(path)
    return path.read_bytes()


def test_fixture_has_many_chunks(log_bytes):
    chunks = [r for r in _records(log_bytes) if r[0] == OP_CHUNK]
    assert len(chunks) >= 8
    topic_of = _topics_of_channels(log_bytes)
    assert sum(len(_chunk_messages(log_bytes, s, e)) for _, s, e in chunks) == 1 + 4 + 60 + 3
    assert {topics.GROUND_TRUTH, topics.UPDATES, topics.LINK_STATS, topics.STREAM_FRAMES} <= set(topic_of.values())


def test_truncation_keeps_every_message_of_every_complete_chunk(tmp_path, log_bytes):
    topic_of = _topics_of_channels(log_bytes)
    chunks = [(s, e) for op, s, e in _records(log_bytes) if op == OP_CHUNK]
    per_chunk = [[(topic_of[c], lt, pt, sq, d) for c, lt, pt, sq, d in _chunk_messages(log_bytes, s, e)]
                 for s, e in chunks]
    everything = {m for msgs in per_chunk for m in msgs}
    cuts = set()
    for s, e in chunks[1:-1:2]:
        cuts |= {e, e - 1, (s + e) // 2, s + 1}  # exactly at a chunk's end, one byte short, inside
    path = tmp_path / "cut.mcap"
    for cut in sorted(cuts):
        path.write_bytes(log_bytes[:cut])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LogRecoveryWarning)
            r = LogReader(path)
        assert r.truncated
        expected = [m for (s, e), msgs in zip(chunks, per_chunk) if e <= cut for m in msgs]
        got = [_key(m) for m in r.messages]
        missing = [m for m in expected if m not in set(got)]
        assert not missing, f"cut at byte {cut}: {len(missing)} messages of complete chunks lost"
        assert set(got) <= everything  # nothing invented, every topic right
        stats = r.link_stats()
        n_stats = sum(m[0] == topics.LINK_STATS for m in expected)
        assert len(stats) >= n_stats
        assert [d["sequence"] for d in stats] == sorted(d["sequence"] for d in stats)


def test_lost_channel_chunk_keeps_every_later_message_on_its_topic(tmp_path, log_bytes):
    topic_of = _topics_of_channels(log_bytes)
    chunks = [(s, e) for op, s, e in _records(log_bytes) if op == OP_CHUNK]
    first_s, first_e = chunks[0]
    data = bytearray(log_bytes)
    data[(first_s + first_e) // 2] ^= 0xFF  # damage the first chunk: it holds the channel records
    cut = chunks[-2][1]  # lose the last chunk and the summary (which repeats the channels)
    path = tmp_path / "s.mcap"
    path.write_bytes(bytes(data[:cut]))
    with pytest.warns(LogRecoveryWarning):
        r = LogReader(path)
    expected = [(topic_of[c], lt, pt, sq, d) for s, e in chunks[1:-1] for c, lt, pt, sq, d in
                _chunk_messages(log_bytes, s, e)]
    got = {_key(m) for m in r.messages}
    assert all(m in got for m in expected)
    counts = r.topic_counts()
    for t in set(topic_of.values()):
        assert counts.get(t, 0) >= sum(m[0] == t for m in expected)


def test_arrival_order_with_a_tie_and_sorted_side_channels(tmp_path):
    path = tmp_path / "s.mcap"
    _write(path, n_stats=25, chunk_size=256 * 1024)
    r = LogReader(path)
    assert r.problems == 0
    got = r.updates()
    assert [g.sequence for g in got] == [1, 3, 2, 0]  # the tie at 500 ns goes to the lower sequence
    assert [g.arrival_time_ns for g in got] == [500, 500, 700, 900]
    assert [g.send_time_ns for g in got] == [100, 300, 200, 0]
    assert [[o.id for o in g.update.new_objects] for g in got] == [[IDS[1]], [IDS[3]], [IDS[2]], [IDS[0]]]
    stats = r.link_stats()
    assert [d["sequence"] for d in stats] == list(range(25))
    assert [d["send_time_ns"] for d in stats] == [10 * s for s in range(25)]
    pc = r.stream_frames()["pointcloud"]
    np.testing.assert_array_equal(pc["send_time_ns"], np.arange(9) * 100)
    np.testing.assert_array_equal(pc["frame_bytes"], 1000 + np.arange(9))
    np.testing.assert_array_equal(pc["arrival_time_ns"], [9, 109, 209, 309, -1, 509, 609, 709, 809])
    np.testing.assert_array_equal(pc["lost"], np.arange(9) == 4)


def test_counts_bytes_and_time_range_are_exact(tmp_path, log_bytes):
    path = tmp_path / "s.mcap"
    path.write_bytes(log_bytes)
    r = LogReader(path)
    assert r.problems == 0 and not r.truncated
    assert r.topic_counts() == {topics.GROUND_TRUTH: 1, topics.UPDATES: 4, topics.LINK_STATS: 60,
                                topics.STREAM_FRAMES: 3}
    sizes = {}
    for m in r.messages:
        sizes[m.topic] = sizes.get(m.topic, 0) + len(m.data)
    assert r.topic_bytes() == sizes
    assert r.time_range_ns() == (0, 900)  # ground truth at 0, the last update arrives at 900 ns
    assert r.config["seed"] == 3 and r.ground_truth.scene_id == "room-x"
    assert [o.id for o in r.ground_truth.objects] == IDS
