"""Shared small data for the bring-your-own tests (plug-ins, predictions, robot logs, 3DSSG).

Not a test module: imported by tests/test_plugins.py, test_predictions.py and test_robot_logs.py.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import trimesh

from inc3d.assets import AssetDatabase, AssetRecord, normalise_to_unit_box

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def tiny_assets() -> AssetDatabase:
    """Two assets of each class of the demo robot log (dining table and chair, pendant lamp)."""
    recs, meshes = [], {}
    shapes = {"dining_table": [trimesh.creation.box(extents=(1.6, 0.9, 0.75)), trimesh.creation.cone(0.6, 0.75)],
              "dining_chair": [trimesh.creation.box(extents=(0.5, 0.5, 0.9)), trimesh.creation.cylinder(0.3, 0.9)],
              "pendant_lamp": [trimesh.creation.icosphere(1, 0.2), trimesh.creation.box(extents=(0.4, 0.4, 0.5))]}
    for cls, ms in shapes.items():
        for k, m in enumerate(ms):
            unit, ext = normalise_to_unit_box(m)
            aid = f"{cls}-{k + 3}"  # ids not equal to positions
            recs.append(AssetRecord(aid, cls, k, 0, ext, np.array([k, len(recs), 0.5, 1], dtype=np.float32)))
            meshes[aid] = unit
    return AssetDatabase(recs, meshes)


def load_example(relpath: str, name: str):
    """Import an example script by path (examples/ is not a package)."""
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / relpath)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def robot_log_writer():
    """examples/robot_log/write_robot_log.py as a module."""
    return load_example("robot_log/write_robot_log.py", "write_robot_log")
