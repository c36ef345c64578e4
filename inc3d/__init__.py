"""inc3d: incremental 3D scene generation from scene-graph updates (operator side).

This package never imports :mod:`teleop_sim`.
"""

__version__ = "0.1.0"
