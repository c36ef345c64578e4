"""Rooms whose ids sanitise to the same text get different log files, or are refused."""

import dataclasses

import pytest

from inc3d.datasets.fake import fake_scene
from teleop_sim.record import SessionConfig, record_sessions, scene_file_name, session_paths


def _scene(scene_id, seed=0):
    s = fake_scene(seed=seed, n_objects=4, feature_dim=8, room_type="bedroom", relation_radius=3.0)
    return dataclasses.replace(s, scene_id=scene_id)


def test_plain_ids_are_kept_and_others_get_a_hash():
    assert scene_file_name("Bedroom-1234_a.b") == "Bedroom-1234_a.b"
    hashed = [scene_file_name(i) for i in ("a/b", "a b", "a:b", "a//b", "a\u00e9b", "..", ".", "", "x" * 121)]
    assert all(n.rsplit("-", 1)[1].isalnum() and len(n.rsplit("-", 1)[1]) == 10 for n in hashed)
    assert scene_file_name("a/b").startswith("a-b-") and scene_file_name("a//b").startswith("a-b-")
    # a plain id that looks like a hashed name is hashed too, so no plain id equals a hashed one
    looks_hashed = scene_file_name("a/b")
    assert scene_file_name(looks_hashed) != looks_hashed
    ids = ["a/b", "a_b", "a-b", "a b", "a:b", "a//b", "a\u00e9b", "a?b", looks_hashed, ".", "..", "", "-"]
    names = [scene_file_name(i) for i in ids]
    assert len(set(names)) == len(ids)
    assert all("/" not in n and n not in (".", "..", "") for n in names)


def test_colliding_ids_write_separate_files(tmp_path):
    config = SessionConfig(perception_mode="oracle", streams=())
    scenes = [_scene("room/1", 0), _scene("room-1", 1), _scene("room 1", 2)]
    results = record_sessions(scenes, tmp_path, config, seed=3, progress=False)
    files = sorted(p.name for p in tmp_path.glob("*.mcap"))
    assert len(files) == 3 and len({r.path for r in results}) == 3
    assert "room-1__ideal__s3.mcap" in files


def test_same_id_or_case_only_difference_is_refused_before_writing(tmp_path):
    config = SessionConfig(perception_mode="oracle", streams=())
    with pytest.raises(ValueError, match="rooms 'r1' and 'r1' have the same id: both would be written to r1__"):
        record_sessions([_scene("r1"), _scene("r1", 1)], tmp_path, config, progress=False)
    with pytest.raises(ValueError, match="'Room' and 'room' have ids whose file names differ only in letter case"):
        session_paths([_scene("Room"), _scene("room")], tmp_path, config, 0)
    assert not list(tmp_path.iterdir())
