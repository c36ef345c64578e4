"""Odometry drift: the robot's estimated pose as integrated, noisy odometry.

Between consecutive frames the base moves by ``(dx, dy, dyaw)`` in its own frame (from the true
poses) over a walked distance ``ds`` (metres). The odometry measures that increment plus noise,
a random walk per metre travelled::

    dx' = dx + N(0, sigma_xy^2 ds),   dy' = dy + N(0, sigma_xy^2 ds),   dyaw' = dyaw + N(0, sigma_yaw^2 ds)

and the estimated pose is the composition of the measured increments from the true start pose
(the robot knows where it enters). Because each increment is applied in the *estimated*
heading, a yaw error turns later translations: position errors grow faster than sqrt(distance)
and the objects seen later carry correlated errors (PERCEPTION.md: yaw drift dominates position
drift over long walks). Turning in place (panning) adds no drift: the noise is per metre.

Defaults (:class:`~teleop_sim.perception.config.PerceptionConfig`): ``sigma_xy = 0.01 m/sqrt(m)``
and ``sigma_yaw = 0.5 deg/sqrt(m)``; over a 10 m walk that is about 3 cm of direct translation
error and 1.6 deg of heading, i.e. a few cm at the range objects are seen from: about 1 % of the
distance travelled, inside the 0.5-2 % PERCEPTION.md gives for visual(-inertial) odometry. Zero
sigmas give the perfect pose, bit for bit (no draw is added).
"""

from __future__ import annotations

import math

import numpy as np

from inc3d.graph import wrap_angle


def drifted_poses(true_poses: np.ndarray, travelled_m: np.ndarray, sigma_xy: float, sigma_yaw_rad: float,
                  rng: np.random.Generator) -> np.ndarray:
    """Estimated poses from the true ones.

    Args:
        true_poses: (F, 3) float ``x, y, yaw`` (metres, radians).
        travelled_m: (F,) float cumulative walked distance, metres (non-decreasing).
        sigma_xy: translation noise, metres per sqrt(metre).
        sigma_yaw_rad: heading noise, radians per sqrt(metre).
        rng: draws 3 normals per frame increment, in frame order.

    Returns:
        (F, 3) float estimated poses; frame 0 equals the true start pose.
    """
    true_poses = np.asarray(true_poses, dtype=np.float64).reshape(-1, 3)
    n = len(true_poses)
    est = true_poses.copy()
    if n < 2 or (sigma_xy == 0 and sigma_yaw_rad == 0):
        return est
    ds = np.maximum(np.diff(np.asarray(travelled_m, dtype=np.float64)), 0.0)
    noise = rng.standard_normal((n - 1, 3)) * np.sqrt(ds)[:, None] * np.array([sigma_xy, sigma_xy, sigma_yaw_rad])
    x, y, yaw = est[0]
    for k in range(1, n):
        px, py, pyaw = true_poses[k - 1]
        qx, qy, qyaw = true_poses[k]
        c, s = math.cos(pyaw), math.sin(pyaw)
        dx = c * (qx - px) + s * (qy - py)
        dy = -s * (qx - px) + c * (qy - py)
        dyaw = float(wrap_angle(qyaw - pyaw))
        dx, dy, dyaw = dx + noise[k - 1, 0], dy + noise[k - 1, 1], dyaw + noise[k - 1, 2]
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = x + c * dx - s * dy, y + s * dx + c * dy
        yaw = float(wrap_angle(yaw + dyaw))
        est[k] = (x, y, yaw)
    return est
