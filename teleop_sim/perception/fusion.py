"""Fusion: per-frame instances -> persistent tracks -> nodes, emitted once at confirmation.

A *track* accumulates the points of what the robot believes is one object, in the estimated
world frame, voxel-downsampled (the mean point and the summed normal of each occupied voxel of
``voxel_size_m``). Each frame's instance is associated with the best track that

- has a class in the same confusion group as the instance's label (class compatibility: a
  classifier that says ``stool`` for a chair it called ``chair`` before still means the same
  object), and
- overlaps it in 3D: the axis-aligned boxes of the instance's points and of the track's points,
  each grown by ``margin_m``, intersect by at least ``min_overlap`` of the smaller one's volume;

greedily by overlap, one instance per track and frame. An instance matching no track starts a
new one. A track is *confirmed* when it has been seen in ``confirm_min_frames`` frames or holds
``confirm_min_points`` voxels; it is then emitted as a node (robot ids 0, 1, 2 ... in emission
order) with its estimate at that time, and never re-sent (refinements are not built). Later
instances keep being associated with it, so the same object is not emitted twice unless drift
moved it beyond the overlap test; such a duplicate is reported as a false node.

The track's class is the vote of its frames' labels weighted by their pixel counts (ties: the
alphabetically first class).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from teleop_sim.perception.segment import group_of

_OFFSET = 1 << 20


def voxel_keys(points: np.ndarray, size: float) -> np.ndarray:
    """(N,) int64 key of the voxel of each (N, 3) point (voxels of ``size`` metres; +-10 km)."""
    q = np.floor(points / size).astype(np.int64) + _OFFSET
    return (q[:, 0] << 42) | (q[:, 1] << 21) | q[:, 2]


@dataclass
class Track:
    """What the robot knows of one object (see the module docstring).

    Attributes:
        index: creation order.
        keys: (M,) sorted voxel keys; sums: (M, 3) point sums; normal_sums: (M, 3); counts: (M,).
        frames_seen: frames with an instance associated.
        votes: label -> pixel weight.
        truth: true object id -> pixel count (diagnostics only, never used by the robot).
        viewer_sum: (2,) summed estimated camera positions of its frames.
        lo, hi: (3,) axis-aligned bounds of its points.
        node_id: robot node id once emitted, else None.
    """

    index: int
    keys: np.ndarray
    sums: np.ndarray
    normal_sums: np.ndarray
    counts: np.ndarray
    frames_seen: int = 0
    votes: dict = field(default_factory=dict)
    truth: dict = field(default_factory=dict)
    viewer_sum: np.ndarray = field(default_factory=lambda: np.zeros(2))
    lo: np.ndarray = field(default_factory=lambda: np.full(3, np.inf))
    hi: np.ndarray = field(default_factory=lambda: np.full(3, -np.inf))
    node_id: int | None = None
    emit_frame: int | None = None

    @property
    def n_points(self) -> int:
        return int(len(self.keys))

    def cls(self) -> str:
        """The voted class."""
        return min(self.votes.items(), key=lambda kv: (-kv[1], kv[0]))[0]

    def points(self) -> np.ndarray:
        """(M, 3) voxel mean points."""
        return self.sums / self.counts[:, None]

    def normals(self) -> np.ndarray:
        """(M, 3) unit voxel normals (the camera-facing +z where the sum vanishes)."""
        n = np.linalg.norm(self.normal_sums, axis=1, keepdims=True)
        return np.where(n > 1e-9, self.normal_sums / np.maximum(n, 1e-300), np.array([0.0, 0.0, 1.0]))

    def viewer(self) -> np.ndarray:
        return self.viewer_sum / max(self.frames_seen, 1)

    def add(self, points: np.ndarray, normals: np.ndarray, voxel: float) -> None:
        """Merge (N, 3) points and their normals into the voxel grid."""
        keys = voxel_keys(points, voxel)
        uniq, inv = np.unique(np.concatenate([self.keys, keys]), return_inverse=True)
        m = len(uniq)
        sums = np.concatenate([self.sums, points])
        nsum = np.concatenate([self.normal_sums, normals])
        self.sums = np.stack([np.bincount(inv, weights=sums[:, a], minlength=m) for a in range(3)], axis=1)
        self.normal_sums = np.stack([np.bincount(inv, weights=nsum[:, a], minlength=m) for a in range(3)], axis=1)
        self.counts = np.bincount(inv, weights=np.concatenate([self.counts, np.ones(len(keys))]), minlength=m)
        self.keys = uniq
        self.lo = np.minimum(self.lo, points.min(axis=0))
        self.hi = np.maximum(self.hi, points.max(axis=0))


def box_overlap(lo_a, hi_a, lo_b, hi_b, margin: float) -> float:
    """Intersection volume of two axis-aligned boxes grown by ``margin`` over the smaller volume."""
    la, ha, lb, hb = lo_a - margin, hi_a + margin, lo_b - margin, hi_b + margin
    inter = np.prod(np.maximum(np.minimum(ha, hb) - np.maximum(la, lb), 0.0))
    return float(inter / max(min(np.prod(ha - la), np.prod(hb - lb)), 1e-12))


class Fusion:
    """The set of tracks and the association rule.

    Args:
        voxel_size_m, margin_m, min_overlap, confirm_min_frames, confirm_min_points: see the
            module docstring; groups: the confusion groups (class compatibility).
    """

    def __init__(self, voxel_size_m: float, margin_m: float, min_overlap: float, confirm_min_frames: int,
                 confirm_min_points: int, groups):
        self.voxel = voxel_size_m
        self.margin = margin_m
        self.min_overlap = min_overlap
        self.confirm_frames = confirm_min_frames
        self.confirm_points = confirm_min_points
        self.groups = groups
        self.tracks: list[Track] = []
        self.next_node = 0

    def integrate(self, observations: list[dict], viewer_xy: np.ndarray, frame_index: int) -> tuple[list[Track], int]:
        """Associate one frame's observations and return the tracks confirmed at this frame
        (in creation order) and the number of observations that joined an existing track.

        Each observation is a dict with ``label``, ``points`` (N, 3), ``normals`` (N, 3),
        ``pixels`` (int) and ``true_id``.
        """
        pairs = []
        for i, ob in enumerate(observations):
            lo, hi = ob["points"].min(axis=0), ob["points"].max(axis=0)
            ob["lo"], ob["hi"] = lo, hi
            group = group_of(ob["label"], self.groups)
            for t in self.tracks:
                if t.cls() not in group:
                    continue
                ov = box_overlap(lo, hi, t.lo, t.hi, self.margin)
                if ov >= self.min_overlap:
                    pairs.append((-ov, i, t.index))
        pairs.sort()
        used_obs, used_tracks, match = set(), set(), {}
        for _, i, ti in pairs:
            if i in used_obs or ti in used_tracks:
                continue
            used_obs.add(i)
            used_tracks.add(ti)
            match[i] = ti
        for i, ob in enumerate(observations):
            if i in match:
                t = self.tracks[match[i]]
            else:
                t = Track(len(self.tracks), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
                self.tracks.append(t)
            t.add(ob["points"], ob["normals"], self.voxel)
            t.frames_seen += 1
            t.votes[ob["label"]] = t.votes.get(ob["label"], 0) + int(ob["pixels"])
            t.truth[ob["true_id"]] = t.truth.get(ob["true_id"], 0) + int(ob["pixels"])
            t.viewer_sum = t.viewer_sum + viewer_xy
        confirmed = []
        for t in self.tracks:
            if t.node_id is None and (t.frames_seen >= self.confirm_frames or t.n_points >= self.confirm_points):
                t.node_id = self.next_node
                t.emit_frame = frame_index
                self.next_node += 1
                confirmed.append(t)
        return confirmed, len(match)
