"""Real encodings of the comparison streams' frames; only their byte counts are used.

- ``rgbd_raw``: RGB8 colour plus 16-bit depth in millimetres, uncompressed
  (``W * H * 3 + W * H * 2`` bytes: what the raw buffers hold).
- ``rgbd_compressed``: the colour as a Pillow JPEG (``jpeg_quality``) plus the depth in
  16-bit millimetres compressed losslessly, by zstd (``zstd_level``; default) or as a 16-bit PNG
  (Pillow, ``I;16``).
- ``pointcloud``: the frame's valid depth pixels back-projected (camera frame) and reduced to one
  point per occupied voxel of ``pointcloud_voxel_m``, at ``point_bytes`` per point (16: float32
  xyz plus packed RGB, PCL's ``PointXYZRGB``); the buffer is built and measured.

Invalid depth is written as 0 (the convention of Kinect and RealSense drivers).
"""

from __future__ import annotations

import io

import numpy as np


def depth_to_mm(depth: np.ndarray) -> np.ndarray:
    """(H, W) uint16 millimetres of a float depth image in metres (NaN -> 0, clipped to 65535)."""
    d = np.where(np.isfinite(depth), np.round(depth * 1000.0), 0.0)
    return np.clip(d, 0, 65535).astype(np.uint16)


def encode_jpeg(colour: np.ndarray, quality: int) -> bytes:
    """JPEG bytes of an (H, W, 3) uint8 image."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(colour, dtype=np.uint8), "RGB").save(buf, "JPEG", quality=int(quality))
    return buf.getvalue()


def encode_depth(depth_mm: np.ndarray, codec: str, zstd_level: int = 1) -> bytes:
    """Lossless bytes of an (H, W) uint16 depth image: ``zstd`` or ``png`` (16-bit)."""
    if codec == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=int(zstd_level)).compress(np.ascontiguousarray(depth_mm).tobytes())
    if codec == "png":
        from PIL import Image

        buf = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(depth_mm, dtype=np.uint16)).save(buf, "PNG", compress_level=1)
        return buf.getvalue()
    raise ValueError(f"unknown depth codec {codec!r}; expected zstd or png")


def encode_pointcloud(points: np.ndarray, colours: np.ndarray, voxel: float, point_bytes: int = 16) -> bytes:
    """Voxel-downsampled cloud buffer: per voxel the first point's float32 xyz and its RGB packed
    into a 4-byte word, zero-padded to ``point_bytes`` per point (at least 16)."""
    from teleop_sim.perception.fusion import voxel_keys

    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if not len(pts):
        return b""
    _, first = np.unique(voxel_keys(pts, voxel), return_index=True)
    xyzrgb = np.zeros((len(first), 4), dtype=np.float32)
    xyzrgb[:, :3] = pts[first]
    rgb = np.asarray(colours, dtype=np.uint32).reshape(-1, 3)[first]
    xyzrgb[:, 3] = ((rgb[:, 0] << 16) | (rgb[:, 1] << 8) | rgb[:, 2]).view(np.float32)
    buf = np.zeros((len(first), max(int(point_bytes), 16)), dtype=np.uint8)
    buf[:, :16] = xyzrgb.view(np.uint8).reshape(len(first), 16)
    return buf.tobytes()


def stream_frame_bytes(colour: np.ndarray, depth: np.ndarray, rays: np.ndarray, jpeg_quality: int,
                       depth_codec: str, zstd_level: int, cloud_voxel: float, point_bytes: int) -> dict[str, int]:
    """Byte counts of one RGB-D frame in each stream.

    Args:
        colour: (H, W, 3) uint8; depth: (H, W) float metres, NaN invalid.
        rays: (H*W, 3) camera-frame rays with x = 1 (point = depth * ray).
    """
    mm = depth_to_mm(depth)
    raw = colour.size + mm.nbytes
    compressed = len(encode_jpeg(colour, jpeg_quality)) + len(encode_depth(mm, depth_codec, zstd_level))
    flat = depth.reshape(-1)
    ok = np.flatnonzero(np.isfinite(flat))
    cloud = encode_pointcloud(rays[ok] * flat[ok, None], colour.reshape(-1, 3)[ok], cloud_voxel, point_bytes)
    return {"rgbd_raw": int(raw), "rgbd_compressed": int(compressed), "pointcloud": len(cloud)}
