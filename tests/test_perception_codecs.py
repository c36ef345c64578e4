"""The stream codecs encode real, decodable frames."""

import io

import numpy as np
import zstandard
from PIL import Image

from perception_fixtures import box_assets, obj, room
from teleop_sim.perception import PerceptionConfig, perceive_session
from teleop_sim.perception.codecs import (depth_to_mm, encode_depth, encode_jpeg, encode_pointcloud,
                                          stream_frame_bytes)


def test_depth_codecs_are_lossless_and_jpeg_decodes():
    rng = np.random.default_rng(0)
    depth = 1.0 + rng.random((48, 64)).astype(np.float32)
    depth[3, 5] = np.nan
    mm = depth_to_mm(depth)
    assert mm[3, 5] == 0 and mm.dtype == np.uint16 and mm[0, 0] == round(depth[0, 0] * 1000)
    back = np.frombuffer(zstandard.ZstdDecompressor().decompress(encode_depth(mm, "zstd")), np.uint16)
    assert np.array_equal(back.reshape(mm.shape), mm)
    png = np.asarray(Image.open(io.BytesIO(encode_depth(mm, "png"))))
    assert np.array_equal(png.astype(np.uint16), mm)
    colour = (rng.random((48, 64, 3)) * 255).astype(np.uint8)
    assert Image.open(io.BytesIO(encode_jpeg(colour, 90))).size == (64, 48)


def test_pointcloud_is_one_16_byte_point_per_voxel():
    pts = np.array([[0.001, 0.001, 0.001], [0.005, 0.002, 0.003], [0.5, 0.5, 0.5], [0.031, 0.0, 0.0]])
    buf = encode_pointcloud(pts, np.array([[255, 0, 0]] * 4), voxel=0.02)
    assert len(buf) == 3 * 16
    rec = np.frombuffer(buf, np.float32).reshape(3, 4)
    assert np.allclose(rec[0, :3], pts[0]) and rec[0, 3:].view(np.uint32)[0] == 0xFF0000
    depth = np.full((2, 3), np.nan)
    depth[0, 0] = 1.0
    rays = np.tile([1.0, 0.0, 0.0], (6, 1))
    sizes = stream_frame_bytes(np.zeros((2, 3, 3), np.uint8), depth, rays, 90, "zstd", 1, 0.02, 16)
    assert sizes["rgbd_raw"] == 2 * 3 * 5 and sizes["pointcloud"] == 16 and sizes["rgbd_compressed"] > 0


def test_room_without_walls_gets_them_around_the_footprints():
    scene = room([obj(1, "cabinet", [10.0, 4.0, 0.4], [0.5, 1.0, 0.8]), obj(2, "sofa", [12.0, 4.5, 0.4],
                  [0.9, 1.8, 0.8])], floor=(0, 0, 0, 0))
    cfg = PerceptionConfig(stream_keyframe_interval_s=0, visibility_samples=32, estimation_width=80,
                           estimation_height=60, stream_width=80, stream_height=60, min_instance_pixels=10,
                           confirm_min_frames=2)
    s = perceive_session(scene, box_assets(), cfg, seed=0)
    assert any("footprints" in w for w in s.warnings)
    assert s.counters["frames_rendered"] > 0
