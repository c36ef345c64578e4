"""Comparison streams: what sending sensor data instead of scene-graph updates would cost.

Each stream is a sequence of equal-sized frames at a fixed rate over the session's duration,
simulated over an identical, independent copy of the session's link (:meth:`Link.transmit` starts
from an empty link).

Default frame sizes (bytes), for a 640 x 480 RGB-D camera at 30 Hz:

- ``rgbd_raw``: RGB8 colour 640*480*3 = 921,600 plus 16-bit depth 640*480*2 = 614,400,
  total **1,536,000** (368.6 Mbit/s at 30 Hz).
- ``rgbd_compressed``: JPEG colour at about 12:1 (quality ~90 on indoor scenes: 76,800) plus
  lossless depth at about 3:1 (PNG-16 or RVL on Kinect-style depth: 204,800), total **281,600**
  (67.6 Mbit/s). The ratios are assumptions, configurable through :class:`StreamSpec`.
- ``pointcloud``: the depth image back-projected and voxel-downsampled to 20,000 points of
  float32 xyz plus RGB8 padded to 16 bytes (PCL ``PointXYZRGB`` packing), total **320,000**
  (76.8 Mbit/s).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from teleop_sim.link.links import Delivery, Link

RGBD_WIDTH, RGBD_HEIGHT = 640, 480
RGBD_RAW_BYTES = RGBD_WIDTH * RGBD_HEIGHT * 3 + RGBD_WIDTH * RGBD_HEIGHT * 2  # 1,536,000
JPEG_RATIO, DEPTH_RATIO = 12.0, 3.0
RGBD_COMPRESSED_BYTES = int(RGBD_WIDTH * RGBD_HEIGHT * 3 / JPEG_RATIO + RGBD_WIDTH * RGBD_HEIGHT * 2 / DEPTH_RATIO)
POINTCLOUD_POINTS, POINT_BYTES = 20_000, 16
POINTCLOUD_BYTES = POINTCLOUD_POINTS * POINT_BYTES


@dataclass(frozen=True)
class StreamSpec:
    """A comparison stream.

    Attributes:
        name: stream name in the log.
        frame_bytes: payload bytes per frame (> 0).
        rate_hz: frames per second (> 0).
        description: what the size stands for.
    """

    name: str
    frame_bytes: int
    rate_hz: float = 30.0
    description: str = ""

    def __post_init__(self):
        if not isinstance(self.frame_bytes, int) or self.frame_bytes <= 0:
            raise ValueError(f"stream {self.name!r}: frame_bytes must be an integer > 0, got {self.frame_bytes!r}")
        if not self.rate_hz > 0:
            raise ValueError(f"stream {self.name!r}: rate_hz must be > 0, got {self.rate_hz!r}")

    def to_dict(self) -> dict:
        return asdict(self)

    def frame_times_ns(self, duration_ns: int, start_ns: int = 0) -> np.ndarray:
        """(m,) int64 send times of the frames in ``[start, start + duration)``."""
        m = max(1, math.ceil(duration_ns * self.rate_hz / 1e9))
        return start_ns + np.round(np.arange(m) * (1e9 / self.rate_hz)).astype(np.int64)


DEFAULT_STREAMS: tuple[StreamSpec, ...] = (
    StreamSpec("rgbd_raw", RGBD_RAW_BYTES, 30.0, "640x480 RGB8 + 16-bit depth, uncompressed"),
    StreamSpec("rgbd_compressed", RGBD_COMPRESSED_BYTES, 30.0, "JPEG colour (12:1) + lossless depth (3:1)"),
    StreamSpec("pointcloud", POINTCLOUD_BYTES, 30.0, "20k points, float32 xyz + rgb, 16 B/point"),
)


def simulate_streams(link: Link, duration_ns: int, specs=DEFAULT_STREAMS, seed: int = 0,
                     start_ns: int = 0) -> dict[str, Delivery]:
    """Each stream over its own fresh copy of ``link``; stream i's draws use seed ``(seed, i)``."""
    out = {}
    for i, spec in enumerate(specs):
        times = spec.frame_times_ns(duration_ns, start_ns)
        out[spec.name] = link.transmit(times, np.full(times.size, spec.frame_bytes), seed=hash_seed(seed, i + 1))
    return out


def hash_seed(seed: int, stream: int) -> int:
    """A deterministic 63-bit seed for (session seed, stream index)."""
    return int(np.random.SeedSequence([int(seed), int(stream)]).generate_state(1, dtype=np.uint64)[0] >> 1)
