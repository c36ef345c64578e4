"""The rendered robot's perception (issue 9; the paper's Algorithm 2 on rendered RGB-D frames).

One module per concept: :mod:`.geometry` (the room's triangles), :mod:`.camera` (sensors,
intrinsics, poses), :mod:`.trajectory` (the walk), :mod:`.render` (Embree depth, instance and
colour; the depth-noise model), :mod:`.pose` (odometry drift), :mod:`.segment` (instances,
confusion model, visibility), :mod:`.estimate` (a box from points), :mod:`.fusion` (tracks and
confirmation), :mod:`.relations` (causal rule edges), :mod:`.codecs` (stream byte counts), and
:mod:`.session`, which runs them all: :func:`perceive_session`. Parameters:
:class:`PerceptionConfig`; sources and choices: docs/perception.md.
"""

from teleop_sim.lazy_exports import lazy_exports

#: Public name -> the module that defines it. Imported on first use (PEP 562), so that importing
#: the package, or :class:`PerceptionConfig` for the command line's options, does not load
#: trimesh, embreex or scipy (``teleop-sim --help`` stays fast, tests/test_cli_startup.py).
_EXPORTS = {"PerceptionConfig": "config", "GeometryError": "geometry", "FrameRecord": "session",
            "NodeDiagnostic": "session", "PerceivedSession": "session", "STREAM_NAMES": "session",
            "perceive_session": "session"}

__all__ = ["PerceptionConfig", "NodeDiagnostic", "FrameRecord", "PerceivedSession", "perceive_session",
           "GeometryError", "STREAM_NAMES"]

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
