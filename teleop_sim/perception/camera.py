"""RGB-D sensors, pinhole intrinsics and camera poses.

Sensors (:data:`SENSORS`, figures from ../shared/PERCEPTION.md, its sources named there):

- ``kinect_v1`` (default): structured light, depth 640x480 at 30 Hz, field of view about
  57 x 43 deg, range about 0.8-4 m. The depth-noise model of the pipeline (Nguyen, Izadi,
  Lovell 2012) was fitted on this sensor.
- ``realsense_d435``: active stereo, streams here at 640x480 (848x480 is typical; the field of
  view is kept), 87 x 58 deg, 0.3-10 m.

Frames. The camera frame follows REP-103 like everything else: x forward along the optical
axis, y left, z up. Pixel ``(u, v)`` (column from the left, row from the top, centres at
``+0.5``) looks along ``(1, -(u + 0.5 - cx) / fx, -(v + 0.5 - cy) / fy)``; the depth of a pixel
is the x coordinate of the point in the camera frame (distance along the optical axis), as a
depth camera reports it. The camera sits ``height`` metres above the robot base, tilted down by
``tilt_down`` radians about its y axis, with the base's yaw about +z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorSpec:
    """A named RGB-D sensor.

    Attributes:
        name: registry key.
        width, height: native depth stream resolution, pixels.
        hfov_deg, vfov_deg: depth field of view, degrees.
        min_range_m, max_range_m: valid depth range, metres.
        rate_hz: native frame rate.
        source: where the figures come from.
    """

    name: str
    width: int
    height: int
    hfov_deg: float
    vfov_deg: float
    min_range_m: float
    max_range_m: float
    rate_hz: float
    source: str


SENSORS: dict[str, SensorSpec] = {
    "kinect_v1": SensorSpec("kinect_v1", 640, 480, 57.0, 43.0, 0.8, 4.0, 30.0,
                            "Kinect v1 (PERCEPTION.md: 640x480 30 Hz, 57x43 deg, 0.8-4 m)"),
    "realsense_d435": SensorSpec("realsense_d435", 640, 480, 87.0, 58.0, 0.3, 10.0, 30.0,
                                 "Intel RealSense D435 (PERCEPTION.md: 87x58 deg depth, 0.3-10 m)"),
}


def sensor(name: str) -> SensorSpec:
    """The sensor of a name; ValueError listing the choices."""
    try:
        return SENSORS[name]
    except KeyError:
        raise ValueError(f"unknown sensor {name!r}; expected one of: {', '.join(SENSORS)}") from None


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics at one resolution (pixels).

    Attributes:
        width, height: image size.
        fx, fy: focal lengths, pixels.
        cx, cy: principal point, pixels (image centre).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, vfov_deg: float) -> "Intrinsics":
        """Intrinsics whose image spans ``hfov_deg`` x ``vfov_deg`` at ``width`` x ``height``."""
        fx = width / 2 / math.tan(math.radians(hfov_deg) / 2)
        fy = height / 2 / math.tan(math.radians(vfov_deg) / 2)
        return cls(int(width), int(height), fx, fy, width / 2, height / 2)

    def rays(self) -> np.ndarray:
        """(H*W, 3) float64 ray directions in the camera frame, row-major, with x = 1 (so a point
        at depth z along a ray is ``z * ray``)."""
        u, v = np.meshgrid(np.arange(self.width) + 0.5, np.arange(self.height) + 0.5)
        d = np.stack([np.ones_like(u), -(u - self.cx) / self.fx, -(v - self.cy) / self.fy], axis=-1)
        return d.reshape(-1, 3)

    def project(self, points_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel column, row (int64) and depth of (N, 3) camera-frame points; points behind the
        camera get depth <= 0 (callers mask them)."""
        z = points_cam[:, 0]
        zs = np.where(z > 1e-9, z, 1.0)
        u = np.floor(self.cx - points_cam[:, 1] / zs * self.fx).astype(np.int64)
        v = np.floor(self.cy - points_cam[:, 2] / zs * self.fy).astype(np.int64)
        return u, v, z


def camera_rotation(yaw: float, tilt_down: float) -> np.ndarray:
    """(3, 3) world-from-camera rotation: yaw about +z after a downward tilt about the camera's y."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    ct, st = math.cos(tilt_down), math.sin(tilt_down)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ct, 0.0, st], [0.0, 1.0, 0.0], [-st, 0.0, ct]])  # +tilt turns x towards -z
    return rz @ ry


def camera_pose(base: tuple[float, float, float], height: float, tilt_down: float) -> tuple[np.ndarray, np.ndarray]:
    """(R (3, 3), t (3,)) world-from-camera of a camera on a base pose ``(x, y, yaw)``."""
    x, y, yaw = base
    return camera_rotation(float(yaw), tilt_down), np.array([float(x), float(y), float(height)])
