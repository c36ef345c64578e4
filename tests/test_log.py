"""Tests of the session log format: round trip, ordering, atomicity, CRCs, truncation, versions."""

import json

import jsonschema
import numpy as np
import pytest

from inc3d.graph import Box, IncrementalUpdate, Relation, Scene, SceneObject
from teleop_sim.log import (FORMAT_NAME, FORMAT_VERSION, SCHEMAS, LogCorruptError, LogError, LogReader,
                            LogRecoveryWarning, LogUsageError, LogVersionError, SessionWriter,
                            decode_update, encode_scene, encode_update, topics)


def _scene(n=6, seed=0):
    rng = np.random.default_rng(seed)
    objs = [SceneObject(i, ["chair", "table", "sofa"][i % 3],
                        Box(rng.uniform(0, 4, 3), rng.uniform(0.3, 1.5, 3), rng.uniform(-3, 3)),
                        rng.normal(size=8).astype(np.float32), f"a-{i}") for i in range(n)]
    rels = [Relation(i, i % 15, i + 1) for i in range(n - 1)]
    return Scene("room-1", "livingroom", objs, rels, [0, 0, 4, 4])


def _updates(scene):
    objs, ups = scene.objects, []
    for k in range(3):
        new = objs[2 * k:2 * k + 2]
        ids = {o.id for o in new}
        rels = [r for r in scene.relations if r.subject in ids or r.object in ids]
        ups.append(IncrementalUpdate(scene.scene_id, k, new, rels))
    return ups


def _metadata(version=FORMAT_VERSION, fmt=FORMAT_NAME):
    return {"format": fmt, "format_version": str(version), "scene_id": "room-1", "room_type": "livingroom",
            "source": "test", "seed": "7", "link": json.dumps({"model": "ideal"}), "noise": "{}", "robot": "{}",
            "streams": "[]", "versions": "{}"}


def _write(path, scene, chunk_size=256 * 1024, version=FORMAT_VERSION, n_stats=0):
    ups = _updates(scene)
    sends = [10, 20, 30]
    arrivals = [50, 25, 40]  # out of order on purpose
    with SessionWriter(path, chunk_size=chunk_size) as w:
        w.write_metadata(_metadata(version))
        w.write(topics.GROUND_TRUTH, encode_scene(scene), 0, 0)
        for seq, (u, s, a) in enumerate(zip(ups, sends, arrivals)):
            w.write(topics.UPDATES, encode_update(u, seq, s), log_time_ns=a, publish_time_ns=s, sequence=seq)
        rng = np.random.default_rng(1)
        for i in range(n_stats):  # incompressible padding so that the chunks are many and large
            pad = rng.integers(0, 2**62, 12).tolist()
            w.write(topics.LINK_STATS, json.dumps({"sequence": i, "pad": pad}).encode(), i, i, i)
    return ups


def test_round_trip_arrival_order_and_config(tmp_path):
    scene = _scene()
    ups = _write(tmp_path / "s.mcap", scene)
    r = LogReader(tmp_path / "s.mcap", validate_schema=True)
    assert r.problems == 0 and not r.truncated
    got = list(r.iter_updates())
    assert [g.sequence for g in got] == [1, 2, 0]
    assert [g.arrival_time_ns for g in got] == [25, 40, 50]
    assert [g.send_time_ns for g in got] == [20, 30, 10]
    u = got[2].update
    assert u.step == 0 and [o.id for o in u.new_objects] == [0, 1]
    np.testing.assert_allclose(u.new_objects[0].box.centre, ups[0].new_objects[0].box.centre, atol=1e-4)
    np.testing.assert_allclose(u.new_objects[0].shape_feature, ups[0].new_objects[0].shape_feature, atol=1e-4)
    assert u.new_relations == ups[0].new_relations
    assert r.config["seed"] == 7 and r.config["link"] == {"model": "ideal"} and r.config["format_version"] == FORMAT_VERSION == 2
    gt = r.ground_truth
    assert gt.scene_id == "room-1" and len(gt) == 6 and gt.objects[3].asset_id == "a-3"
    assert r.schemas[topics.UPDATES] == ("teleop_sim.RobotUpdate", "jsonschema")
    assert r.encodings[topics.UPDATES] == "json"


def test_messages_match_their_json_schemas():
    scene = _scene()
    for schema in SCHEMAS.values():
        jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(json.loads(encode_scene(scene)), SCHEMAS["teleop_sim.GroundTruth"])
    msg = json.loads(encode_update(_updates(scene)[0], 3, 99))
    jsonschema.validate(msg, SCHEMAS["teleop_sim.RobotUpdate"])
    msg["new_relations"] = [[1, 2]]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(msg, SCHEMAS["teleop_sim.RobotUpdate"])


def test_same_input_gives_identical_bytes(tmp_path):
    scene = _scene()
    _write(tmp_path / "a.mcap", scene)
    _write(tmp_path / "b.mcap", scene)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_interrupted_write_leaves_no_file(tmp_path):
    path = tmp_path / "s.mcap"
    with pytest.raises(KeyboardInterrupt):
        with SessionWriter(path) as w:
            w.write_metadata(_metadata())
            w.write(topics.GROUND_TRUTH, b"{}", 0, 0)
            assert (tmp_path / "s.mcap.partial").exists()
            raise KeyboardInterrupt
    assert not path.exists() and not (tmp_path / "s.mcap.partial").exists()


def test_writer_usage_errors(tmp_path):
    w = SessionWriter(tmp_path / "s.mcap")
    with pytest.raises(LogUsageError, match="unknown topic '/nope'.*/robot/updates"):
        w.write("/nope", b"{}", 0, 0)
    with pytest.raises(LogUsageError, match="metadata values must be strings.*'seed': 'int'"):
        w.write_metadata({"seed": 3})
    with pytest.raises(LogUsageError, match="needs its session metadata"):
        w.close()
    assert not (tmp_path / "s.mcap").exists()
    with pytest.raises(ValueError, match="unknown compression 'lzma'; expected one of: zstd, none"):
        SessionWriter(tmp_path / "t.mcap", compression="lzma")


def test_version_and_format_checks(tmp_path):
    _write(tmp_path / "v9.mcap", _scene(), version=9)
    with pytest.raises(LogVersionError, match="log format version 9 is not supported.*reads versions 1"):
        LogReader(tmp_path / "v9.mcap")
    p = tmp_path / "other.mcap"
    with SessionWriter(p) as w:
        w.write_metadata(_metadata(fmt="someone-else"))
    with pytest.raises(LogVersionError, match="not a teleop-inc3d session log"):
        LogReader(p)


def test_garbage_and_missing_files(tmp_path):
    p = tmp_path / "junk.mcap"
    p.write_bytes(b"this is not an mcap file at all" * 10)
    with pytest.raises(LogCorruptError, match="no usable data.*not an MCAP file"):
        LogReader(p)
    with pytest.raises(LogError, match="no log file at"):
        LogReader(tmp_path / "absent.mcap")
    short = tmp_path / "short.mcap"
    short.write_bytes(b"hello\n")  # shorter than the MCAP magic
    with pytest.raises(LogCorruptError, match=r"not an MCAP file: expected .*MCAP0.*got b'hello\\n' \(6 bytes"):
        LogReader(short)


def test_truncated_file_yields_complete_chunks(tmp_path):
    path = tmp_path / "s.mcap"
    _write(path, _scene(), chunk_size=512, n_stats=40)
    full = path.read_bytes()
    path.write_bytes(full[: int(len(full) * 0.4)])
    with pytest.warns(LogRecoveryWarning, match=r"recovered \d+ messages"):
        r = LogReader(path)
    assert r.truncated and r.problems >= 1
    assert r.config["seed"] == 7
    assert len(r.updates()) == 3 and r.ground_truth.scene_id == "room-1"
    assert 0 < r.topic_counts()[topics.LINK_STATS] < 40


def test_malformed_message_is_counted_and_skipped(tmp_path):
    path = tmp_path / "s.mcap"
    scene = _scene()
    with SessionWriter(path) as w:
        w.write_metadata(_metadata())
        w.write(topics.UPDATES, b"{not json", 5, 5, 0)
        w.write(topics.UPDATES, encode_update(_updates(scene)[1], 1, 6), 7, 6, 1)
        w.write(topics.UPDATES, json.dumps({"scene_id": "x"}).encode(), 9, 9, 2)
    r = LogReader(path)
    got = r.updates()
    assert [g.sequence for g in got] == [1]
    assert r.problems == 2
    with pytest.raises(LogError, match="no readable ground truth"):
        r.ground_truth


def test_decode_update_rejects_bad_relation():
    d = json.loads(encode_update(_updates(_scene())[0], 0, 0))
    d["new_relations"] = [[0, 99, 1]]
    with pytest.raises(ValueError, match="predicate index must be in"):
        decode_update(d)


def test_docs_embed_the_schemas_exactly():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "log_format.md").read_text()
    blocks = dict(re.findall(r"### (teleop_sim\.\w+)\n\n```json\n(.*?)\n```", text, flags=re.S))
    assert set(blocks) == set(SCHEMAS)
    for name, schema in SCHEMAS.items():
        assert json.loads(blocks[name]) == schema, f"docs/log_format.md is out of date for {name}"
    for topic in topics.TOPICS:
        assert f"`{topic}`" in text


def test_batch_encoding_equals_one_by_one():
    from teleop_sim.log.schemas import encode_updates

    ups = _updates(_scene())
    ups[1].new_objects[0].shape_feature = None  # mixed: falls back to per-object rounding
    batch = encode_updates(ups, [0, 1, 2], [5, 6, 7])
    assert batch == [encode_update(u, i, 5 + i) for i, u in enumerate(ups)]
    bad = _updates(_scene())[0]
    bad.new_objects[0].box.centre[0] = float("nan")
    with pytest.raises(ValueError, match=r"objects \[0\] have non-finite"):
        encode_update(bad, 0, 0)


def test_file_cut_before_any_record_is_unusable(tmp_path):
    path = tmp_path / "s.mcap"
    _write(path, _scene())
    path.write_bytes(path.read_bytes()[:30])  # magic and part of the header only
    with pytest.raises(LogCorruptError, match="no usable data in log"):
        LogReader(path)


def test_lost_channel_records_are_recovered_by_fixed_ids(tmp_path):
    import io

    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    path = tmp_path / "s.mcap"
    _write(path, _scene(), chunk_size=512, n_stats=40)
    data = bytearray(path.read_bytes())
    # find the first chunk (it holds the schema and channel records) and damage its payload
    for rec in StreamReader(io.BytesIO(bytes(data)), emit_chunks=True).records:
        if isinstance(rec, Chunk):
            break
    first_chunk_len = len(rec.data)
    i = bytes(data).find(rec.data)
    assert i > 8 and first_chunk_len > 16  # after the magic
    data[i + first_chunk_len // 2] ^= 0xFF
    cut = bytes(data[: int(len(data) * 0.7)])  # and lose the summary (which repeats the channels)
    path.write_bytes(cut)
    with pytest.warns(LogRecoveryWarning, match=r"chunk_crc \(offset 314\)"):
        r = LogReader(path)
    stats = [json.loads(m.data) for m in r.iter_raw(topics.LINK_STATS)]
    assert [d["sequence"] for d in stats] == list(range(40))
    assert topics.LINK_STATS in r.topic_counts()


def _random_objects(rng, n, dim):
    """Objects whose values hit the float formats JSON has: -0.0, 1e-4 steps, large, negative."""
    objs = []
    for i in rng.permutation(1000)[:n]:
        scale = 10.0 ** rng.integers(-6, 5)
        feat = (rng.normal(size=dim) * scale).astype(rng.choice([np.float32, np.float64]))
        if rng.random() < 0.2:
            feat = -np.zeros(dim, np.float32)  # rounds to -0.0
        objs.append(SceneObject(int(i), ["chair", "sofa", "lamp"][i % 3],
                                Box(rng.normal(size=3) * scale, rng.uniform(0.01, 3, 3), rng.normal() * 4), feat,
                                None if rng.random() < 0.3 else f"a-\u00e9\"{rng.integers(4)}"))
    if n > 2:  # a repeated feature (objects of one asset), once shared and once copied
        objs[1].shape_feature = objs[0].shape_feature
        objs[2].shape_feature = objs[0].shape_feature.copy()
    return objs


def test_fast_encoders_give_the_reference_bytes():
    """encode_update/encode_updates/encode_scene assemble the JSON text from pieces; it must be
    byte for byte what orjson gives for the documented message dicts."""
    from teleop_sim.log.schemas import _scene_dict, _update_dict, dumps, encode_updates

    rng = np.random.default_rng(3)
    for trial in range(150):
        dim = int(rng.choice([0, 1, 8]))
        objs = _random_objects(rng, int(rng.integers(0, 8)), dim)
        if objs and trial % 5 == 0:
            objs[0].shape_feature = None  # missing feature: the reference path
        if len(objs) > 1 and trial % 7 == 0:
            objs[-1].shape_feature = np.zeros(dim + 1, np.float32)  # ragged features
        ids = [o.id for o in objs]
        rels = [Relation(a, int(rng.integers(15)), b) for a in ids for b in ids if a != b and rng.random() < 0.3]
        up = IncrementalUpdate(f"room-{trial}", int(rng.integers(50)), objs, rels)
        assert encode_update(up, trial, 10 ** 15 + trial) == dumps(_update_dict(up, trial, 10 ** 15 + trial))
        scene = Scene(f"room-{trial}", "bedroom", objs, rels, rng.normal(size=4) * 5)
        assert encode_scene(scene) == dumps(_scene_dict(scene))
    ups = [IncrementalUpdate("r", k, _random_objects(rng, int(rng.integers(0, 4)), 8), []) for k in range(20)]
    assert encode_updates(ups, range(20), range(20)) == [dumps(_update_dict(u, k, k)) for k, u in enumerate(ups)]


def test_fast_mcap_writer_gives_the_stock_writer_bytes():
    """SessionWriter's mcap writer packs Message records itself; the file must be byte for byte
    what mcap's own Writer writes (chunk boundaries, message indexes, statistics, CRCs)."""
    import io
    import random

    from mcap.writer import CompressionType, Writer

    from teleop_sim.log.writer import _FastWriter

    assert _FastWriter(io.BytesIO())._fast  # the installed mcap has the state the fast path expects
    rnd = random.Random(5)
    for trial in range(60):
        chunk = rnd.choice([40, 300, 4096, 256 * 1024])
        comp = rnd.choice([CompressionType.ZSTD, CompressionType.NONE])
        msgs = [(rnd.randint(1, 4), rnd.randint(0, 10 ** 12), rnd.randbytes(rnd.randint(0, 300)),
                 rnd.randint(0, 10 ** 12), rnd.randint(0, 2 ** 32 - 1)) for _ in range(rnd.randint(0, 50))]
        files = []
        for cls in (Writer, _FastWriter):
            f = io.BytesIO()
            w = cls(f, chunk_size=chunk, compression=comp, enable_crcs=True, enable_data_crcs=True)
            w.start(profile=topics.PROFILE, library="teleop_sim")
            for k in range(4):
                w.register_channel(f"/t{k}", "json", w.register_schema(f"s{k}", "jsonschema", b"{}"))
            w.add_metadata("m", {"a": "b"})
            for m in msgs:
                w.add_message(*m)
            w.finish()
            files.append(f.getvalue())
        assert files[0] == files[1], f"trial {trial}: chunk {chunk}, {comp}, {len(msgs)} messages"
