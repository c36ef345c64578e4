"""Playback evaluation: logs through methods -> per-update and per-session results.

- :mod:`.session`: :class:`SessionData` and :func:`load_session` (damaged-log handling).
- :mod:`.playback`: :class:`EvalConfig`, :func:`evaluate_session` (timing, virtual clock, accuracy).
- :mod:`.sweep`: :class:`SweepConfig`, :func:`run_sweep` (parallel, atomic, resumable), :func:`read_results`.
- :mod:`.foxglove`: :func:`export_session` (foxglove.SceneUpdate / foxglove.FrameTransform MCAP).
- :mod:`.command`: ``teleop-sim evaluate``.
"""

from teleop_sim.evaluate.command import register
from teleop_sim.evaluate.playback import PACINGS, EvalConfig, UnitResult, evaluate_session
from teleop_sim.evaluate.session import (Arrival, EvaluationError, RecoveredLogWarning, SessionData,
                                         load_session)
from teleop_sim.evaluate.sweep import SweepConfig, SweepResult, collect_results, read_results, run_sweep

__all__ = ["register", "PACINGS", "EvalConfig", "UnitResult", "evaluate_session", "Arrival", "EvaluationError",
           "RecoveredLogWarning", "SessionData", "load_session", "SweepConfig", "SweepResult", "collect_results",
           "read_results", "run_sweep"]
