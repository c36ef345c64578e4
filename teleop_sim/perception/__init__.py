"""The rendered robot's perception (issue 9; the paper's Algorithm 2 on rendered RGB-D frames).

One module per concept: :mod:`.geometry` (the room's triangles), :mod:`.camera` (sensors,
intrinsics, poses), :mod:`.trajectory` (the walk), :mod:`.render` (Embree depth, instance and
colour; the depth-noise model), :mod:`.pose` (odometry drift), :mod:`.segment` (instances,
confusion model, visibility), :mod:`.estimate` (a box from points), :mod:`.fusion` (tracks and
confirmation), :mod:`.relations` (causal rule edges), :mod:`.codecs` (stream byte counts), and
:mod:`.session`, which runs them all: :func:`perceive_session`. Parameters:
:class:`PerceptionConfig`; sources and choices: docs/perception.md.
"""

from teleop_sim.perception.config import PerceptionConfig
from teleop_sim.perception.geometry import GeometryError
from teleop_sim.perception.session import (FrameRecord, NodeDiagnostic, PerceivedSession, STREAM_NAMES,
                                           perceive_session)

__all__ = ["PerceptionConfig", "NodeDiagnostic", "FrameRecord", "PerceivedSession", "perceive_session",
           "GeometryError", "STREAM_NAMES"]
