"""Accuracy of a generator on test rooms: layout errors and retrieval accuracy.

For each room: ``reset``, then ``apply`` every (noisy) update in order; the final ``scene()`` is
compared object by object (same id) with the ground truth:

- E_pos: L2 distance of box centres (cm); E_size: L2 distance of sizes (cm);
- E_ang: absolute wrapped yaw difference (degrees);
- retrieval accuracy: fraction of objects whose placed asset id equals the ground-truth asset id.

A ground-truth object the generator never placed counts as missing (reported, excluded from the
means). The means are over all objects of all rooms.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from inc3d.graph import IncrementalUpdate, Scene, wrap_angle


@dataclass
class AccuracyReport:
    """Mean errors over all objects of the evaluated rooms."""

    method: str
    objects: int
    missing: int
    pos_cm: float
    size_cm: float
    ang_deg: float
    retrieval: float

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_generator(generator, name: str, truths: Sequence[Scene],
                       inputs: Sequence[Sequence[IncrementalUpdate]]) -> AccuracyReport:
    """Run ``generator`` over ``inputs[i]`` and compare its scene with ``truths[i]``."""
    if len(truths) != len(inputs):
        raise ValueError(f"need one input sequence per room, got {len(inputs)} sequences for {len(truths)} rooms")
    pos, size, ang, hit = [], [], [], []
    missing = 0
    for scene, seq in zip(truths, inputs):
        generator.reset(scene.scene_id)
        for u in seq:
            generator.apply(u)
        placed = generator.scene()
        for o in scene.objects:
            p = placed.get(o.id)
            if p is None:
                missing += 1
                continue
            pos.append(100.0 * float(np.linalg.norm(p.box.centre - o.box.centre)))
            size.append(100.0 * float(np.linalg.norm(p.box.size - o.box.size)))
            ang.append(math.degrees(abs(wrap_angle(p.box.yaw - o.box.yaw))))
            hit.append(o.asset_id is not None and p.asset_id == o.asset_id)
    n = len(pos)
    mean = (lambda v: float(np.mean(v)) if v else float("nan"))
    return AccuracyReport(name, n, missing, mean(pos), mean(size), mean(ang), mean(hit))
