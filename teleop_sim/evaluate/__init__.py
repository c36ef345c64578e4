"""Playback evaluation: logs through methods -> per-update and per-session results.

- :mod:`.session`: :class:`SessionData` and :func:`load_session` (damaged-log handling).
- :mod:`.playback`: :class:`EvalConfig`, :func:`evaluate_session` (timing, virtual clock, accuracy).
- :mod:`.sweep`: :class:`SweepConfig`, :func:`run_sweep` (parallel, atomic, resumable), :func:`read_results`.
- :mod:`.checkpoint_sets`: which checkpoints evaluate a log (the set of its perception mode).
- :mod:`.foxglove`: :func:`export_session` (foxglove.SceneUpdate / foxglove.FrameTransform MCAP).
- :mod:`.command`: ``teleop-sim evaluate``.

The names below are imported on first use (PEP 562), so that importing the command line
(``teleop-sim --help``) does not load pandas, trimesh or torch.
"""

from __future__ import annotations

from teleop_sim.lazy_exports import lazy_exports

#: Public name -> the module that defines it.
_EXPORTS = {
    "register": "command",
    "PACINGS": "playback", "EvalConfig": "playback", "UnitResult": "playback", "evaluate_session": "playback",
    "Arrival": "session", "EvaluationError": "session", "RecoveredLogWarning": "session",
    "SessionData": "session", "load_session": "session",
    "SweepConfig": "sweep", "SweepResult": "sweep", "collect_results": "sweep", "read_results": "sweep",
    "run_sweep": "sweep",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
