"""teleop_sim: the robot side (world, perception, link, logs) plus evaluation and reports."""

__version__ = "0.1.0"
