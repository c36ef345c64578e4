"""Every parameter of the rendered robot's perception, in one dataclass.

Each field's comment is its help text; docs/perception.md gives the sources and the choices.
Seeds are not here: :func:`teleop_sim.perception.perceive_session` takes one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from teleop_sim.perception.camera import SENSORS
from teleop_sim.perception.geometry import WALL_MODES
from teleop_sim.perception.segment import CONFUSION_GROUPS, check_groups

DEPTH_CODECS = ("zstd", "png")


def _num(name, v, lo=None, lo_open=False, hi=None, hi_open=False):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v!r}")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise ValueError(f"{name} must be {'>' if lo_open else '>='} {lo}, got {v!r}")
    if hi is not None and (v >= hi if hi_open else v > hi):
        raise ValueError(f"{name} must be {'<' if hi_open else '<='} {hi}, got {v!r}")


def _int(name, v, lo):
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")


@dataclass
class PerceptionConfig:
    """The rendered robot (issue 9; docs/perception.md). All lengths in metres, angles in degrees."""

    # -- sensor and images
    sensor: str = "kinect_v1"  # named RGB-D sensor (teleop_sim.perception.camera.SENSORS): FOV, range
    estimation_width: int = 160  # pixels of the frames the pipeline processes (same FOV as the sensor)
    estimation_height: int = 120  # rows of the processed frames
    stream_width: int = 640  # pixels of the comparison-stream frames (the sensor's stream)
    stream_height: int = 480  # rows of the comparison-stream frames
    stream_rate_hz: float = 30.0  # rate of the comparison streams, frames per second
    stream_keyframe_interval_s: float = 10.0  # a stream frame is rendered and encoded every this many s and held in between; 0 = no stream measurement
    frame_rate_hz: float = 2.0  # frames processed per second of the walk
    # -- motion (speed: RobotConfig.speed_mps)
    camera_height_m: float = 1.3  # camera above the floor
    camera_tilt_down_deg: float = 20.0  # camera pitched down by this
    pan_half_angle_deg: float = 35.0  # at each stop the camera sweeps +- this about the cluster direction
    turn_rate_dps: float = 60.0  # turning and panning speed, degrees per second
    standoff_m: float = 1.0  # viewpoint distance beyond the cluster's radius
    wall_clearance_m: float = 0.35  # viewpoints keep this from the walls
    object_clearance_m: float = 0.25  # viewpoints keep this from object footprints
    far_side_min_radius_m: float | None = 1.0  # clusters at least this large (centre to farthest footprint corner) get a second stop on the far side; None = one stop per cluster
    far_side_min_objects: int = 4  # ... and have at least this many objects standing below the camera (not hanging lamps)
    far_side_min_separation_deg: float = 90.0  # the far-side stop must lie at least this angle about the cluster centre from the first stop, else none is added
    # -- depth sensor model (Nguyen et al. 2012, Kinect v1)
    min_range_m: float | None = None  # valid depth from this (None: the sensor's)
    max_range_m: float | None = None  # valid depth up to this (None: the sensor's)
    max_incidence_deg: float = 70.0  # depth invalid beyond this angle between ray and surface normal
    depth_noise_a_m: float = 0.0012  # sigma(z) = a + b (z - z0)^2: constant term
    depth_noise_b_per_m: float = 0.0019  # quadratic coefficient, 1/m
    depth_noise_z0_m: float = 0.4  # depth of the minimum
    depth_noise_scale: float = 1.0  # multiplies sigma; 0 = noise-free depth
    # -- odometry drift, random walk per metre travelled
    drift_xy_m_per_sqrt_m: float = 0.01  # translation noise per axis, metres per sqrt(metre) walked
    drift_yaw_deg_per_sqrt_m: float = 0.5  # heading noise, degrees per sqrt(metre) walked
    # -- segmentation and classification
    min_instance_pixels: int = 30  # instances with fewer valid pixels are dropped (at the estimation resolution)
    confusion_error_full: float = 0.05  # label error rate of a well seen object (visible fraction >= confusion_full_visibility)
    confusion_error_none: float = 0.5  # label error rate as the visible fraction tends to 0
    confusion_full_visibility: float = 0.2  # visible fraction in one frame above which the error is confusion_error_full
    confusion_groups: tuple = CONFUSION_GROUPS  # groups of classes confused with one another
    visibility_samples: int = 256  # surface samples per object for the visible fraction
    visibility_tolerance_m: float = 0.03  # a sample is seen when the rendered depth agrees within this
    # -- fusion and estimation
    voxel_size_m: float = 0.03  # points of a node are kept on a voxel grid of this size
    association_margin_m: float = 0.10  # boxes grown by this for the 3D overlap test
    association_min_overlap: float = 0.3  # overlap (intersection / smaller volume) needed to associate
    confirm_min_frames: int = 4  # a node is confirmed when seen in this many frames ...
    confirm_min_points: int = 3000  # ... or when it holds this many voxels
    floor_snap_m: float = 0.10  # box bottoms within this of the floor are moved to it (0 = off)
    # -- room geometry
    walls: str = "auto"  # where the walls go: auto, floor (the floor rectangle) or footprints (around the objects)
    wall_margin_m: float = 0.6  # walls around the footprints (SG-FRONT rooms) are this far out
    ceiling_height_m: float = 2.8  # ceiling height (raised above the tallest object if needed)
    door_width_m: float = 0.9  # door opening in the wall nearest to the first viewpoint
    door_height_m: float = 2.1  # door height
    # -- stream codecs
    jpeg_quality: int = 90  # Pillow JPEG quality of the colour stream
    depth_codec: str = "zstd"  # lossless depth codec: zstd (16-bit millimetres) or png (16-bit PNG)
    zstd_level: int = 1  # zstd level for depth
    pointcloud_voxel_m: float = 0.02  # the point-cloud stream is the frame's points on a voxel grid of this size
    pointcloud_point_bytes: int = 16  # bytes per point: float32 xyz + packed RGB (PCL PointXYZRGB)

    def __post_init__(self):
        if self.sensor not in SENSORS:
            raise ValueError(f"unknown sensor {self.sensor!r}; expected one of: {', '.join(SENSORS)}")
        for name in ("estimation_width", "estimation_height", "stream_width", "stream_height"):
            _int(name, getattr(self, name), 8)
        _num("stream_rate_hz", self.stream_rate_hz, 0, lo_open=True)
        _num("stream_keyframe_interval_s", self.stream_keyframe_interval_s, 0)
        _num("frame_rate_hz", self.frame_rate_hz, 0, lo_open=True, hi=120)
        _num("camera_height_m", self.camera_height_m, 0.1, hi=5)
        _num("camera_tilt_down_deg", self.camera_tilt_down_deg, -60, hi=80)
        _num("pan_half_angle_deg", self.pan_half_angle_deg, 0, hi=180)
        _num("turn_rate_dps", self.turn_rate_dps, 0, lo_open=True)
        for name in ("standoff_m", "wall_clearance_m", "object_clearance_m", "floor_snap_m",
                     "depth_noise_a_m", "depth_noise_b_per_m", "depth_noise_z0_m", "depth_noise_scale",
                     "drift_xy_m_per_sqrt_m", "drift_yaw_deg_per_sqrt_m", "association_margin_m",
                     "visibility_tolerance_m", "wall_margin_m"):
            _num(name, getattr(self, name), 0)
        if self.far_side_min_radius_m is not None:
            _num("far_side_min_radius_m", self.far_side_min_radius_m, 0)
        _int("far_side_min_objects", self.far_side_min_objects, 1)
        _num("far_side_min_separation_deg", self.far_side_min_separation_deg, 0, hi=180)
        for name in ("min_range_m", "max_range_m"):
            if getattr(self, name) is not None:
                _num(name, getattr(self, name), 0, lo_open=True)
        lo, hi = self.ranges()
        if not lo < hi:
            raise ValueError(f"min_range_m must be < max_range_m, got {lo} and {hi}")
        _num("max_incidence_deg", self.max_incidence_deg, 0, lo_open=True, hi=90)
        _int("min_instance_pixels", self.min_instance_pixels, 1)
        _num("confusion_error_full", self.confusion_error_full, 0, hi=1)
        _num("confusion_error_none", self.confusion_error_none, 0, hi=1)
        if self.confusion_error_none < self.confusion_error_full:
            raise ValueError(f"confusion_error_none must be >= confusion_error_full, got "
                             f"{self.confusion_error_none} < {self.confusion_error_full}")
        _num("confusion_full_visibility", self.confusion_full_visibility, 0, lo_open=True, hi=1)
        self.confusion_groups = tuple(tuple(g) for g in self.confusion_groups)
        check_groups(self.confusion_groups)
        _int("visibility_samples", self.visibility_samples, 1)
        _num("voxel_size_m", self.voxel_size_m, 0.001)
        _num("association_min_overlap", self.association_min_overlap, 0, lo_open=True, hi=1)
        _int("confirm_min_frames", self.confirm_min_frames, 1)
        _int("confirm_min_points", self.confirm_min_points, 1)
        if self.walls not in WALL_MODES:
            raise ValueError(f"walls must be one of: {', '.join(WALL_MODES)}; got {self.walls!r}")
        _num("ceiling_height_m", self.ceiling_height_m, 0.5)
        _num("door_width_m", self.door_width_m, 0)
        _num("door_height_m", self.door_height_m, 0)
        _int("jpeg_quality", self.jpeg_quality, 1)
        if self.jpeg_quality > 100:
            raise ValueError(f"jpeg_quality must be <= 100, got {self.jpeg_quality}")
        if self.depth_codec not in DEPTH_CODECS:
            raise ValueError(f"depth_codec must be one of: {', '.join(DEPTH_CODECS)}; got {self.depth_codec!r}")
        _int("zstd_level", self.zstd_level, 1)
        _num("pointcloud_voxel_m", self.pointcloud_voxel_m, 0.001)
        _int("pointcloud_point_bytes", self.pointcloud_point_bytes, 16)

    def ranges(self) -> tuple[float, float]:
        """(min, max) valid depth in metres: the fields, or the sensor's where they are None."""
        s = SENSORS[self.sensor]
        return (s.min_range_m if self.min_range_m is None else float(self.min_range_m),
                s.max_range_m if self.max_range_m is None else float(self.max_range_m))

    @classmethod
    def ideal(cls, **overrides) -> "PerceptionConfig":
        """No depth noise, no drift, no confusion (the analytic reference); other fields default."""
        base = dict(depth_noise_scale=0.0, drift_xy_m_per_sqrt_m=0.0, drift_yaw_deg_per_sqrt_m=0.0,
                    confusion_error_full=0.0, confusion_error_none=0.0)
        base.update(overrides)
        return cls(**base)

    def to_dict(self) -> dict:
        """JSON-able copy (tuples become lists)."""
        d = asdict(self)
        d["confusion_groups"] = [list(g) for g in self.confusion_groups]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "PerceptionConfig":
        d = dict(d)
        if "confusion_groups" in d:
            d["confusion_groups"] = tuple(tuple(g) for g in d["confusion_groups"])
        return cls(**d)
