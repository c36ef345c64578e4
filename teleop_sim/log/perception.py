"""Codecs of the perception channels and the sample-frame attachments (log format v2).

- :func:`encode_node_diagnostic`: one ``teleop_sim.NodeDiagnostic`` message per emitted node, from
  a :class:`teleop_sim.perception.NodeDiagnostic` (duck-typed: any object with its attributes) and
  the robot's estimate of that node as it was emitted.
- :func:`encode_frame_batches`: the robot's processed frames (true and estimated pose, skip
  reason) as ``teleop_sim.PerceptionFrames`` messages of ``batch`` frames.
- :func:`encode_sample_frame` / :func:`decode_depth_png` / :func:`decode_png`: one camera frame as
  PNG attachments: colour RGB8, depth 16-bit millimetres (0 = invalid; depths beyond 65.535 m are
  invalid too), instance 16-bit ``id + 1`` (0 = background).

Floats are rounded to :data:`teleop_sim.log.schemas.FLOAT_DECIMALS` like every other channel.
"""

from __future__ import annotations

import io
import math
from typing import Sequence

import numpy as np

from teleop_sim.log import topics
from teleop_sim.log.schemas import FLOAT_DECIMALS, dumps

#: Frames per ``/perception/frames`` message.
FRAME_BATCH = 100
PNG = "image/png"


def _r(x: float) -> float:
    return round(float(x), FLOAT_DECIMALS)


def node_diagnostic_dict(diag, est_object=None, step: int | None = None) -> dict:
    """The ``teleop_sim.NodeDiagnostic`` message of one node.

    Args:
        diag: a :class:`teleop_sim.perception.NodeDiagnostic` (``node_id``, ``true_id``,
            ``true_class``, ``est_class``, ``visible_fraction``, ``frames_seen``, ``n_points``,
            ``emit_frame``, ``emit_time_ns``).
        est_object: the :class:`inc3d.graph.SceneObject` the robot sent for this node (its estimate),
            or None when the node was never put in an update.
        step: the update step that carried it, or None.
    """
    vis = float(diag.visible_fraction)
    if not (math.isfinite(vis) and 0.0 <= vis <= 1.0):
        raise ValueError(f"node {diag.node_id}: visible_fraction must be in [0, 1], got {vis!r}")
    d = {"node_id": int(diag.node_id), "true_id": None if diag.true_id is None else int(diag.true_id),
         "true_class": None if diag.true_class is None else str(diag.true_class), "est_class": str(diag.est_class),
         "visible_fraction": _r(vis), "frames_seen": int(diag.frames_seen), "n_points": int(diag.n_points),
         "emit_frame": int(diag.emit_frame), "emit_time_ns": int(diag.emit_time_ns),
         "step": None if step is None else int(step)}
    if est_object is not None:
        b = est_object.box
        d["est_box"] = {"centre": [_r(v) for v in b.centre], "size": [_r(v) for v in b.size], "yaw": _r(b.yaw)}
    return d


def encode_node_diagnostic(diag, est_object=None, step: int | None = None) -> bytes:
    """JSON bytes of :func:`node_diagnostic_dict`."""
    return dumps(node_diagnostic_dict(diag, est_object, step))


def encode_frame_batches(frames: Sequence, batch: int = FRAME_BATCH) -> list[tuple[bytes, int, int]]:
    """``teleop_sim.PerceptionFrames`` messages of ``frames`` (:class:`teleop_sim.perception.FrameRecord`:
    ``index``, ``time_ns``, ``true_pose``, ``est_pose`` (x, y m, yaw rad), ``skipped``).

    Returns:
        ``[(message bytes, first frame position, first frame time ns), ...]``.
    """
    if batch < 1:
        raise ValueError(f"batch must be >= 1 frames, got {batch}")
    out = []
    for j in range(0, len(frames), batch):
        part = frames[j:j + batch]
        msg = {"first_frame": j, "index": [int(f.index) for f in part], "time_ns": [int(f.time_ns) for f in part],
               "true_pose": [[_r(v) for v in f.true_pose] for f in part],
               "est_pose": [[_r(v) for v in f.est_pose] for f in part],
               "skipped": [None if f.skipped is None else str(f.skipped) for f in part]}
        out.append((dumps(msg), j, int(part[0].time_ns)))
    return out


def _png(array: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG", optimize=False, compress_level=6)
    return buf.getvalue()


def encode_sample_frame(sample: dict) -> dict[str, bytes]:
    """PNG attachments of one camera frame.

    Args:
        sample: ``{"depth": (H, W) float32 metres, NaN invalid, "colour": (H, W, 3) uint8,
            "instance": (H, W) int32 object id, < 0 background}``; any key may be absent.

    Returns:
        attachment name (:data:`teleop_sim.log.topics.SAMPLE_ATTACHMENTS`) -> PNG bytes.
    """
    out = {}
    if sample.get("colour") is not None:
        c = np.asarray(sample["colour"])
        if c.ndim != 3 or c.shape[2] != 3 or c.dtype != np.uint8:
            raise ValueError(f"sample colour must be (H, W, 3) uint8, got {c.shape} {c.dtype}")
        out[topics.SAMPLE_COLOUR_ATTACHMENT] = _png(np.ascontiguousarray(c))
    if sample.get("depth") is not None:
        d = np.asarray(sample["depth"], dtype=np.float64)
        if d.ndim != 2:
            raise ValueError(f"sample depth must be (H, W) metres, got shape {d.shape}")
        mm = np.where(np.isfinite(d) & (d > 0), np.round(d * 1000.0), 0.0)
        mm[mm > 65535] = 0
        out[topics.SAMPLE_DEPTH_ATTACHMENT] = _png(mm.astype(np.uint16))
    if sample.get("instance") is not None:
        ins = np.asarray(sample["instance"], dtype=np.int64)
        if ins.ndim != 2:
            raise ValueError(f"sample instance must be (H, W) int, got shape {ins.shape}")
        if ins.max(initial=-1) < 65535:  # ids that fit a 16-bit PNG (else the attachment is left out)
            out[topics.SAMPLE_INSTANCE_ATTACHMENT] = _png(np.where(ins >= 0, ins + 1, 0).astype(np.uint16))
    return out


def decode_png(data: bytes) -> np.ndarray:
    """The pixel array of PNG bytes (uint8 colour (H, W, 3) or uint16 (H, W))."""
    from PIL import Image

    img = Image.open(io.BytesIO(data))
    a = np.asarray(img)
    if img.mode in ("I;16", "I;16B", "I"):
        a = a.astype(np.uint16)
    return a


def decode_depth_png(data: bytes) -> np.ndarray:
    """(H, W) float32 depth in metres (NaN invalid) from the 16-bit millimetre PNG."""
    mm = decode_png(data).astype(np.float32)
    return np.where(mm > 0, mm / 1000.0, np.nan).astype(np.float32)
