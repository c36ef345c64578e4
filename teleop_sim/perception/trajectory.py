"""The robot's walk: one viewpoint per cluster, straight walks between them, a pan at each stop.

The clusters and their order come from :func:`inc3d.datasets.sequences.plan_sequence` (the same
plan the oracle robot follows). The oracle walks through the cluster centres, which lie inside
furniture; a camera must stand off, so each cluster gets a *viewpoint*:

- candidates on circles around the cluster centre at radius ``R + standoff * f`` for
  ``f = 1, 0.75, 1.5, 0.5, 2`` (tried in that order), 24 directions each, where ``R`` is the
  largest distance from the centre to a corner of one of the cluster's footprints;
- a candidate is free when it lies ``wall_clearance_m`` inside the walls and
  ``object_clearance_m`` away from every object footprint whose bottom is below the camera
  (pendant and ceiling lamps hang above the robot);
- of the free candidates of the first radius that has any, the one nearest to the previous
  viewpoint is taken (for the first cluster: nearest to the walls' centre, so the robot enters
  looking into the room); when no candidate is free anywhere, the one with the most clearance.

Motion, all at constant rates, piecewise linear: at a stop the robot turns to the nearer end of
the pan (the direction to the cluster centre +- ``pan_half_angle_deg``) and sweeps to the other
end at ``turn_rate_dps``; it then turns to face the next viewpoint and walks there in a straight
line at ``speed_mps``, the camera looking along the path. A straight walk may cross furniture:
frames whose camera lies inside an object are skipped by the pipeline and counted. Frames are
sampled every ``1 / frame_rate_hz`` seconds from t = 0 to the end of the last pan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from inc3d.graph import Scene, wrap_angle
from inc3d.datasets.sequences import SequencePlan

#: Radius factors of the viewpoint candidates, tried in order.
STANDOFF_FACTORS = (1.0, 0.75, 1.5, 0.5, 2.0)
N_DIRECTIONS = 24


@dataclass
class Trajectory:
    """Sampled base poses.

    Attributes:
        times_s: (F,) float seconds from the start.
        poses: (F, 3) float ``x, y, yaw`` of the base (metres, radians in [-pi, pi)).
        travelled_m: (F,) float distance walked up to each frame, metres.
        viewpoints: (K, 2) the stop of each step's cluster, in plan order.
        duration_s: time of the end of the last pan.
    """

    times_s: np.ndarray
    poses: np.ndarray
    travelled_m: np.ndarray
    viewpoints: np.ndarray
    duration_s: float


def _footprint_clearance(points: np.ndarray, scene: Scene, max_bottom: float) -> np.ndarray:
    """(N,) signed distance (metres) from points (N, 2) to the nearest footprint of an object whose
    bottom is below ``max_bottom`` (negative inside); inf when there is none."""
    out = np.full(len(points), np.inf)
    for o in scene.objects:
        if o.box.bottom >= max_bottom:
            continue
        c, s = math.cos(o.box.yaw), math.sin(o.box.yaw)
        d = points - o.box.centre[:2]
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
        q = np.abs(local) - o.box.size[:2] / 2
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        inside = np.minimum(q.max(axis=1), 0.0)
        out = np.minimum(out, outside + inside)
    return out


def _cluster_candidates(scene: Scene, objs: dict, ids, centre: np.ndarray, walls_rect, standoff_m: float,
                        wall_clearance_m: float, object_clearance_m: float, camera_height_m: float):
    """Candidates of one cluster: ``(cand (24, 2), free (24,) bool, radius_m)`` of the first radius
    factor with a free candidate, or ``(best (1, 2), [True], radius_m)`` (the candidate with the most
    clearance over all radii) when none is free."""
    x0, y0, x1, y1 = (float(v) for v in walls_rect)
    angles = np.arange(N_DIRECTIONS) * (2 * math.pi / N_DIRECTIONS)
    unit = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    corners = np.concatenate([objs[i].box.footprint() for i in ids])
    radius = float(np.max(np.linalg.norm(corners - centre, axis=1)))
    best, best_clear = None, -np.inf
    for f in STANDOFF_FACTORS:
        cand = centre + unit * (radius + standoff_m * f)
        wall = np.minimum.reduce([cand[:, 0] - x0, x1 - cand[:, 0], cand[:, 1] - y0, y1 - cand[:, 1]])
        clear = np.minimum(wall - wall_clearance_m, _footprint_clearance(cand, scene, camera_height_m)
                           - object_clearance_m)
        free = clear >= 0
        if free.any():
            return cand, free, radius
        k = int(np.argmax(clear))
        if clear[k] > best_clear:
            best, best_clear = cand[k], clear[k]
    return best[None, :], np.array([True]), radius


#: Far-side stops: candidate rings from this distance to the cluster centre (metres) ...
FAR_SIDE_MIN_DISTANCE_M = 0.5
#: ... outwards in steps of this (metres), up to radius + 2 standoff.
FAR_SIDE_RING_STEP_M = 0.25


def _far_side_stop(scene: Scene, centre: np.ndarray, first: np.ndarray, radius: float, walls_rect,
                   standoff_m: float, wall_clearance_m: float, object_clearance_m: float, camera_height_m: float,
                   min_separation: float) -> np.ndarray | None:
    """The second stop of a large cluster, or None.

    Candidates lie on rings around ``centre`` at ``FAR_SIDE_MIN_DISTANCE_M`` to ``radius + 2
    standoff_m`` (step ``FAR_SIDE_RING_STEP_M``), 24 directions each; rings inside the cluster's
    radius are allowed (in a small dining room the circle beyond the chairs hits the walls, while
    there is room beside the table's long side). Of the free candidates (same clearances as the
    viewpoints) at least ``min_separation`` (radians) about the centre from ``first``, the one
    nearest to ``first`` (the shortest walk; ties: the lowest ring, then direction index).
    """
    x0, y0, x1, y1 = (float(v) for v in walls_rect)
    angles = np.arange(N_DIRECTIONS) * (2 * math.pi / N_DIRECTIONS)
    unit = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    dists = np.arange(FAR_SIDE_MIN_DISTANCE_M, radius + 2 * standoff_m + 1e-9, FAR_SIDE_RING_STEP_M)
    cand = (centre + dists[:, None, None] * unit[None]).reshape(-1, 2)
    wall = np.minimum.reduce([cand[:, 0] - x0, x1 - cand[:, 0], cand[:, 1] - y0, y1 - cand[:, 1]])
    clear = np.minimum(wall - wall_clearance_m, _footprint_clearance(cand, scene, camera_height_m)
                       - object_clearance_m)
    a0 = math.atan2(first[1] - centre[1], first[0] - centre[0])
    ang = np.arctan2(cand[:, 1] - centre[1], cand[:, 0] - centre[0])
    sep = np.abs(np.asarray(wrap_angle(ang - a0), dtype=np.float64).reshape(-1))
    ok = (clear >= 0) & (sep >= min_separation - 1e-9)
    if not ok.any():
        return None
    d = np.linalg.norm(cand - first, axis=1)
    return cand[int(np.argmin(np.where(ok, d, np.inf)))]


def plan_stops(scene: Scene, plan: SequencePlan, walls_rect: np.ndarray, standoff_m: float,
               wall_clearance_m: float, object_clearance_m: float, camera_height_m: float,
               far_side_min_radius_m: float | None = None,
               far_side_min_separation_deg: float = 90.0,
               far_side_min_objects: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Stops of the walk: ``(stops (S, 2) metres, cluster (S,) int index into plan.clusters)``.

    Each cluster gets its viewpoint (module docstring). A cluster whose radius (centre to the
    farthest footprint corner, metres) is at least ``far_side_min_radius_m`` gets a second stop
    on its far side (:func:`_far_side_stop`): the free candidate nearest to the first stop of
    those at least ``far_side_min_separation_deg`` about the centre from it (none: no stop), and if at least ``far_side_min_objects`` of its objects stand below the
    camera (bottom < ``camera_height_m``; hanging lamps do not count: a single bed or sofa has no
    far side worth the walk, a table with chairs does). ``None`` disables far-side stops (one stop per cluster). Deterministic: no
    randomness, ties go to the lowest direction index.
    """
    objs = scene.object_by_id()
    x0, y0, x1, y1 = (float(v) for v in walls_rect)
    prev = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    stops, cluster = [], []
    for c in plan.order:
        ids = plan.clusters[int(c)]
        centre = plan.cluster_centres[int(c)]
        cand, free, radius = _cluster_candidates(scene, objs, ids, centre, walls_rect, standoff_m,
                                                 wall_clearance_m, object_clearance_m, camera_height_m)
        d = np.linalg.norm(cand - prev, axis=1)
        first = cand[int(np.argmin(np.where(free, d, np.inf)))]
        stops.append(first)
        cluster.append(int(c))
        prev = first
        n_standing = sum(1 for i in ids if objs[i].box.bottom < camera_height_m)
        if (far_side_min_radius_m is not None and radius >= far_side_min_radius_m
                and n_standing >= far_side_min_objects):
            far = _far_side_stop(scene, centre, first, radius, walls_rect, standoff_m, wall_clearance_m,
                                 object_clearance_m, camera_height_m, math.radians(far_side_min_separation_deg))
            if far is not None:
                stops.append(far)
                cluster.append(int(c))
                prev = far
    return np.asarray(stops, dtype=np.float64).reshape(-1, 2), np.asarray(cluster, dtype=np.int64)


def plan_viewpoints(scene: Scene, plan: SequencePlan, walls_rect: np.ndarray, standoff_m: float,
                    wall_clearance_m: float, object_clearance_m: float, camera_height_m: float) -> np.ndarray:
    """(K, 2) viewpoint of each cluster in plan order (see the module docstring; one stop per
    cluster, :func:`plan_stops` without far-side stops)."""
    return plan_stops(scene, plan, walls_rect, standoff_m, wall_clearance_m, object_clearance_m,
                      camera_height_m)[0]


def build_trajectory(viewpoints: np.ndarray, targets: np.ndarray, speed_mps: float, turn_rate_dps: float,
                     pan_half_angle_deg: float, frame_rate_hz: float) -> Trajectory:
    """Sampled poses of the walk over ``viewpoints`` (K, 2), panning towards ``targets`` (K, 2)."""
    turn = math.radians(turn_rate_dps)
    pan = math.radians(pan_half_angle_deg)
    # key poses: (time, x, y, unwrapped yaw, travelled)
    keys = []
    t, dist = 0.0, 0.0
    yaw = None
    for k in range(len(viewpoints)):
        p = viewpoints[k]
        if k > 0:
            q = viewpoints[k - 1]
            seg = float(np.linalg.norm(p - q))
            if seg > 1e-9:
                heading = math.atan2(p[1] - q[1], p[0] - q[0])
                yaw = yaw + float(wrap_angle(heading - yaw))
                t += abs(keys[-1][3] - yaw) / turn
                keys.append((t, q[0], q[1], yaw, dist))
                t += seg / speed_mps
                dist += seg
                keys.append((t, p[0], p[1], yaw, dist))
        look = math.atan2(targets[k][1] - p[1], targets[k][0] - p[0])
        ends = (look - pan, look + pan)
        if yaw is None:
            first, second = ends
            yaw = first
            keys.append((t, p[0], p[1], yaw, dist))
        else:
            d0, d1 = (abs(float(wrap_angle(e - yaw))) for e in ends)
            first, second = ends if d0 <= d1 else ends[::-1]
            new = yaw + float(wrap_angle(first - yaw))
            t += abs(new - yaw) / turn
            yaw = new
            keys.append((t, p[0], p[1], yaw, dist))
        new = yaw + (second - first)
        t += abs(new - yaw) / turn
        yaw = new
        keys.append((t, p[0], p[1], yaw, dist))
    key = np.asarray(keys, dtype=np.float64)
    duration = float(key[-1, 0])
    times = np.arange(0.0, duration + 1e-9, 1.0 / frame_rate_hz)
    kt = key[:, 0]
    # np.interp needs strictly increasing x for a unique answer at equal times: take the last key
    x = np.interp(times, kt, key[:, 1])
    y = np.interp(times, kt, key[:, 2])
    yaw_i = np.interp(times, kt, key[:, 3])
    trav = np.interp(times, kt, key[:, 4])
    poses = np.stack([x, y, np.asarray(wrap_angle(yaw_i)).reshape(-1)], axis=1)
    return Trajectory(times, poses, trav, np.asarray(viewpoints, float), duration)
