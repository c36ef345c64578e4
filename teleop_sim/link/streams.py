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

These nominal sizes are what an **oracle** session carries. A **rendered** session
(``--perception rendered``) carries the byte counts the robot's renderer *measured*: every stream
frame encoded with a real codec at the perception pipeline's stream resolution and rate
(:class:`teleop_sim.perception.PerceivedSession` ``stream_frame_bytes`` and
``stream_frame_times_ns``), passed to :func:`simulate_streams` as ``measured`` (one byte count per
frame, so the frames are no longer equal-sized).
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


@dataclass(frozen=True)
class MeasuredFrames:
    """Measured stream frames of a rendered session.

    Attributes:
        send_times_ns: (F,) int64 send time of each frame, integer nanoseconds (non-decreasing).
        frame_bytes: stream name -> (F,) int64 encoded bytes of each frame (>= 0: a point cloud
            with no valid point is an empty payload, still one packet of headers on the link).
    """

    send_times_ns: np.ndarray
    frame_bytes: dict

    def __post_init__(self):
        t = np.asarray(self.send_times_ns)
        if t.ndim != 1 or (t.size and (t.dtype.kind not in "iu" or np.any(np.diff(t) < 0) or t[0] < 0)):
            raise ValueError(f"measured send_times_ns must be a (F,) non-decreasing array of integer ns >= 0, "
                             f"got shape {t.shape} dtype {t.dtype}")
        for name, b in self.frame_bytes.items():
            b = np.asarray(b)
            if b.shape != t.shape or (b.size and (b.dtype.kind not in "iu" or b.min() < 0)):
                raise ValueError(f"measured frame_bytes[{name!r}] must be ({t.size},) integers >= 0, got shape "
                                 f"{b.shape} dtype {b.dtype}" + (f", min {b.min()}" if b.size else ""))

    def rate_hz(self) -> float:
        """Frames per second (1 / median frame interval); 0 with fewer than two frames."""
        d = np.diff(np.asarray(self.send_times_ns, dtype=np.int64))
        return float(1e9 / np.median(d)) if d.size and np.median(d) > 0 else 0.0


def simulate_streams(link: Link, duration_ns: int, specs=DEFAULT_STREAMS, seed: int = 0,
                     start_ns: int = 0, measured: MeasuredFrames | None = None) -> dict[str, Delivery]:
    """Each stream over its own fresh copy of ``link``; stream i's draws use seed ``(seed, i)``.

    A stream named in ``measured.frame_bytes`` sends its measured frames at their measured times
    (``duration_ns`` and the spec's size and rate are then not used); any other stream sends
    equal frames of ``spec.frame_bytes`` at ``spec.rate_hz`` over ``[start, start + duration)``.
    """
    out = {}
    for i, spec in enumerate(specs):
        if measured is not None and spec.name in measured.frame_bytes:
            times = np.asarray(measured.send_times_ns, dtype=np.int64)
            sizes = np.asarray(measured.frame_bytes[spec.name], dtype=np.int64)
        else:
            times = spec.frame_times_ns(duration_ns, start_ns)
            sizes = np.full(times.size, spec.frame_bytes)
        out[spec.name] = link.transmit(times, sizes, seed=hash_seed(seed, i + 1))
    return out


def hash_seed(seed: int, stream: int) -> int:
    """A deterministic 63-bit seed for (session seed, stream index)."""
    return int(np.random.SeedSequence([int(seed), int(stream)]).generate_state(1, dtype=np.uint64)[0] >> 1)
