"""Damage in the middle of a real log: exactly the intact chunks survive, and the damage is named.

The log is written by the project's recorder (small room, small chunks). The expected survivors
are computed independently of the reader: the chunk boundaries and each chunk's messages come
from mcap's own seeking reader on the undamaged file; after damaging bytes [a, b), every message
of every chunk that does not intersect [a, b) must be read, in file order, and no other.
"""

import io
import math
import struct
import warnings
import zlib
from dataclasses import dataclass

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from inc3d.assets import AssetDatabase
from inc3d.datasets.fake import fake_scene
from teleop_sim.evaluate import EvalConfig, evaluate_session, load_session
from teleop_sim.link import LinkConfig
from teleop_sim.link.streams import StreamSpec
from teleop_sim.log import LogReader, topics
from teleop_sim.record import SessionConfig, record_session
from teleop_sim.robot import RobotConfig
from received_box_generator import ReceivedBoxGenerator

MAGIC = 8
FOOTER = 1 + 8 + 20


@dataclass
class ChunkSpan:
    start: int
    end: int
    messages: list  # (topic, log_time, publish_time, sequence, data)


@dataclass
class Layout:
    data: bytes
    chunks: list
    summary_start: int

    @property
    def all_messages(self):
        return [m for c in self.chunks for m in c.messages]

    def surviving(self, a, b):
        """Messages of every chunk that does not intersect bytes [a, b)."""
        return [m for c in self.chunks if c.end <= a or c.start >= b for m in c.messages]


def _records(segment: bytes) -> list:
    """The records of one chunk record (mcap's stream reader; it stops with EndOfFile)."""
    out = []
    try:
        for rec in StreamReader(io.BytesIO(segment), skip_magic=True).records:
            out.append(rec)
    except EndOfFile:
        pass
    return out


def _layout(path) -> Layout:
    data = path.read_bytes()
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    topic = {cid: ch.topic for cid, ch in summary.channels.items()}
    chunks = []
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        seg = data[ci.chunk_start_offset:ci.chunk_start_offset + ci.chunk_length]
        msgs = [(topic[m.channel_id], m.log_time, m.publish_time, m.sequence, bytes(m.data))
                for m in _records(seg) if isinstance(m, Message)]
        chunks.append(ChunkSpan(ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length, msgs))
    summary_start = struct.unpack_from("<Q", data, len(data) - MAGIC - FOOTER + 9)[0]
    return Layout(data, chunks, summary_start)


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = tmp_path_factory.mktemp("damage") / "s.mcap"
    scene = fake_scene(seed=3, n_objects=17, feature_dim=8, room_type="bedroom", relation_radius=3.0)
    link = LinkConfig(model="netem", rate_mbps=2.0, delay_ms=30, jitter_ms=5, loss="bernoulli", loss_rate=0.25)
    cfg = SessionConfig(link=link, perception_mode="oracle", streams=(StreamSpec("pointcloud", 320_000, 10.0),),
                        robot=RobotConfig(stress_rate_hz=30.0), chunk_size=900)
    record_session(scene, path, cfg, seed=11)
    lay = _layout(path)
    assert len(lay.chunks) >= 8 and sum(map(len, (c.messages for c in lay.chunks))) > 30
    return path, lay


def _read(path, data):
    path.write_bytes(bytes(data))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return LogReader(path)


def _got(r):
    return [(m.topic, m.log_time_ns, m.publish_time_ns, m.sequence, m.data) for m in r.messages]


def _damage_summary(lay, data):
    data[lay.summary_start + 40] ^= 0x5A  # inside the summary's first schema record


def _middle(lay):
    return len(lay.chunks) // 2


@pytest.mark.parametrize("summary_ok", [True, False])
def test_zeroed_hole_costs_exactly_the_chunks_it_touches(tmp_path, log, summary_ok):
    _, lay = log
    k = _middle(lay)
    a, b = lay.chunks[k].start + 20, lay.chunks[k + 1].start + 10  # end of chunk k and head of chunk k+1
    data = bytearray(lay.data)
    data[a:b] = bytes(b - a)
    if not summary_ok:
        _damage_summary(lay, data)
    r = _read(tmp_path / "s.mcap", data)
    assert _got(r) == lay.surviving(a, b)
    assert len(lay.surviving(a, b)) == len(lay.all_messages) - len(lay.chunks[k].messages) - len(
        lay.chunks[k + 1].messages)
    kinds = [p.kind for p in r.problem_list]
    assert kinds == (["chunk_crc"] if summary_ok else ["summary_crc", "chunk_crc"])
    hole = r.problem_list[-1]
    assert hole.offset == lay.chunks[k].start
    assert f"{lay.chunks[k + 2].start - lay.chunks[k].start} bytes at offsets {lay.chunks[k].start}.." in hole.detail
    assert r.used_chunk_index is summary_ok and r.damaged and not r.truncated


@pytest.mark.parametrize("summary_ok", [True, False])
def test_flipped_bytes_inside_a_chunk_lose_that_chunk_only(tmp_path, log, summary_ok):
    _, lay = log
    k = _middle(lay) - 1
    c = lay.chunks[k]
    data = bytearray(lay.data)
    for off in (60, 61, 75):  # in the compressed records
        data[c.start + off] ^= 0xFF
    if not summary_ok:
        _damage_summary(lay, data)
    r = _read(tmp_path / "s.mcap", data)
    assert _got(r) == lay.surviving(c.start, c.end)
    assert [p.kind for p in r.problem_list] == (["chunk_crc"] if summary_ok else ["summary_crc", "chunk_crc"])
    assert r.problem_list[-1].offset == c.start


@pytest.mark.parametrize("summary_ok", [True, False])
def test_flipped_chunk_length_resynchronises_on_the_next_chunk(tmp_path, log, summary_ok):
    _, lay = log
    k = _middle(lay) + 1
    c = lay.chunks[k]
    data = bytearray(lay.data)
    data[c.start + 6] ^= 0x01  # a high byte of the record length: the chunk now runs past the end
    if not summary_ok:
        _damage_summary(lay, data)
    r = _read(tmp_path / "s.mcap", data)
    assert _got(r) == lay.surviving(c.start, c.start + 9)
    assert [p.kind for p in r.problem_list] == (["damaged_bytes"] if summary_ok else ["summary_crc", "damaged_bytes"])
    assert r.problem_list[-1].offset == c.start and "runs past the end" in r.problem_list[-1].detail
    assert not r.truncated


@pytest.mark.parametrize("summary_ok", [True, False])
def test_damaged_data_end_record_loses_nothing(tmp_path, log, summary_ok):
    _, lay = log
    data = bytearray(lay.data)
    data[lay.summary_start - 13:lay.summary_start] = bytes(13)  # the data-end record
    if not summary_ok:
        _damage_summary(lay, data)
    r = _read(tmp_path / "s.mcap", data)
    assert _got(r) == lay.all_messages
    kinds = [p.kind for p in r.problem_list]
    if summary_ok:
        assert kinds == ["damaged_bytes"] and r.problem_list[0].offset == lay.summary_start - 13
    else:  # without a trusted summary the search runs on to the end of the file and finds nothing
        start = lay.summary_start - 13
        assert kinds == ["summary_crc", "damaged_bytes"]
        assert f"{len(data) - start} bytes at offsets {start}..{len(data) - 1} skipped" in r.problem_list[1].detail
    assert not r.truncated


def test_damaged_summary_is_detected_and_the_records_are_read(tmp_path, log):
    _, lay = log
    data = bytearray(lay.data)
    _damage_summary(lay, data)
    r = _read(tmp_path / "s.mcap", data)
    assert _got(r) == lay.all_messages
    assert [p.kind for p in r.problem_list] == ["summary_crc"]
    assert r.expected_counts is None and r.missing_counts() is None and not r.damaged


def test_summary_with_a_valid_crc_never_overrides_the_records(tmp_path, log):
    """A summary whose statistics claim 5 more messages (CRC recomputed, so it looks valid)."""
    _, lay = log
    data = bytearray(lay.data)
    pos, footer = lay.summary_start, len(data) - MAGIC - FOOTER
    while data[pos] != 0x0B:  # the Statistics record
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    count = struct.unpack_from("<Q", data, pos + 9)[0]
    assert count == len(lay.all_messages)
    struct.pack_into("<Q", data, pos + 9, count + 5)
    struct.pack_into("<I", data, footer + 25, zlib.crc32(bytes(data[lay.summary_start:footer + 25])))
    r = _read(tmp_path / "s.mcap", data)
    assert _got(r) == lay.all_messages
    assert [p.kind for p in r.problem_list] == ["summary_mismatch"]
    assert f"count {count + 5} messages" in r.problem_list[0].detail


def test_truncated_log_keeps_complete_chunks_and_reports_link_stats_missing(tmp_path, log):
    _, lay = log
    stats_chunks = [i for i, c in enumerate(lay.chunks) if any(m[0] == topics.LINK_STATS for m in c.messages)]
    k = stats_chunks[1]  # cut inside the second chunk holding link statistics
    cut = lay.chunks[k].start + 30
    path = tmp_path / "cut.mcap"
    r = _read(path, lay.data[:cut])
    expected = [m for c in lay.chunks[:k] for m in c.messages]
    assert _got(r) == expected
    assert [p.kind for p in r.problem_list] == ["truncated"] and r.truncated
    assert r.problem_list[0].offset == lay.chunks[k].start

    delivered = [m[3] for m in expected if m[0] == topics.UPDATES]
    stats_seq = {m[3] for m in expected if m[0] == topics.LINK_STATS}
    n_missing = sum(1 for s in delivered if s not in stats_seq)
    assert 0 < n_missing < len(delivered)
    with pytest.warns(UserWarning, match=f"link statistics incomplete \\({n_missing} delivered updates have none\\)"):
        ses = load_session(path)
    assert not ses.link_stats_complete and ses.link_stats_missing == n_missing and ses.sent is None
    assert ses.n_link_stats == len(stats_seq)
    assert [a.wire_bytes < 0 for a in ses.arrivals] == [a.sequence not in stats_seq for a in ses.arrivals]

    res = evaluate_session(ses, ReceivedBoxGenerator(), "place", AssetDatabase([]), config=EvalConfig(n_points=20, warmup=False))
    s = res.summary
    assert math.isnan(s["n_sent"]) and math.isnan(s["bandwidth_kbps"])  # missing, not zero
    assert s["link_stats_complete"] is False and s["n_link_stats_missing"] == n_missing
    known = [a.wire_bytes for a in ses.arrivals if a.wire_bytes >= 0]
    assert s["wire_bytes_total"] == sum(known) and s["bytes_per_update"] == sum(known) / len(known)
    assert s["n_link_lost"] == ses.n_link_lost and s["link_lost_fraction"] == ses.n_link_lost / len(stats_seq)


def test_report_link_table_leaves_incomplete_sessions_out_of_bandwidth_and_loss():
    import pandas as pd

    from teleop_sim.report.tables import link_table

    base = {"method": "incremental3d", "link": "netem", "noise": "none", "latency_ms_p50": 40.0,
            "latency_ms_p95": 60.0, "n_missing": 0, "n_objects_gt": 10, "fscore": 0.5, "pacing": "realtime",
            "noise_kind": "none", "noise_rate": 0.0}
    rows = [dict(base, session="a", n_updates=10, n_sent=12, wire_bytes_total=10_000, duration_s=2.0,
                 n_link_stats=12, n_link_lost=2, link_stats_complete=True),
            dict(base, session="b", n_updates=8, n_sent=math.nan, wire_bytes_total=900, duration_s=2.0,
                 n_link_stats=3, n_link_lost=1, link_stats_complete=False)]
    t = link_table(pd.DataFrame(rows), [])
    row = t.iloc[0]
    assert row["bytes/msg"] == 1000.0 and row["offered kbit/s"] == 40.0  # session a only
    assert row["lost %"] == pytest.approx(100.0 * 3 / 15)  # over the statistics present
    assert row["link stats"] == "incomplete in 1 of 2 sessions"


