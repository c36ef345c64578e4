"""Input-noise augmentation: turn ground-truth nodes into what a robot would send.

The robot's perception is noisy, so the generator's inputs are perturbed copies of the ground
truth and its targets are the ground truth itself. Per object, independently:

- centre: ``c + N(0, position_sigma^2)`` on each of x, y, z (metres);
- size: ``s * (1 + N(0, size_sigma^2))`` on each axis (relative), clipped to at least
  ``min_size_fraction * s`` so that sizes stay positive;
- yaw: ``a + N(0, yaw_sigma_deg^2)`` (degrees converted to radians), wrapped to [-pi, pi);
- shape descriptor: ``f + N(0, descriptor_sigma^2)`` on each dimension (absolute, in feature units).

The defaults match the recorder's perception noise (position 0.05 m, relative size 0.05, yaw 5 deg,
descriptor 0.05). With every sigma at 0 the inputs equal the targets and training reduces to the
paper's graph autoencoder. The robot sends no asset id, so the perturbed copies have none.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Sequence

import numpy as np

from inc3d.graph import Box, IncrementalUpdate, SceneObject, wrap_angle


@dataclass
class InputNoiseConfig:
    """Perception noise of the robot's estimates (defaults = the recorder's defaults)."""

    position_sigma: float = 0.05  # metres, std of the additive centre noise per axis
    size_sigma: float = 0.05  # relative std of the size noise per axis
    yaw_sigma_deg: float = 5.0  # degrees, std of the yaw noise
    descriptor_sigma: float = 0.05  # std of the additive shape-descriptor noise per dimension
    min_size_fraction: float = 0.2  # a noisy size is at least this fraction of the true size

    def __post_init__(self):
        for name in ("position_sigma", "size_sigma", "yaw_sigma_deg", "descriptor_sigma"):
            v = getattr(self, name)
            if not v >= 0:
                raise ValueError(f"{name} must be >= 0, got {v}")
        if not 0 < self.min_size_fraction <= 1:
            raise ValueError(f"min_size_fraction must be in (0, 1], got {self.min_size_fraction}")

    def scaled(self, factor: float) -> "InputNoiseConfig":
        """The same noise with every standard deviation multiplied by ``factor`` (>= 0);
        ``min_size_fraction`` unchanged."""
        return replace(self, position_sigma=self.position_sigma * factor, size_sigma=self.size_sigma * factor,
                       yaw_sigma_deg=self.yaw_sigma_deg * factor, descriptor_sigma=self.descriptor_sigma * factor)

    @property
    def is_zero(self) -> bool:
        return self.position_sigma == self.size_sigma == self.yaw_sigma_deg == self.descriptor_sigma == 0

    def to_dict(self) -> dict:
        return asdict(self)


def perturb_object(obj: SceneObject, config: InputNoiseConfig, rng: np.random.Generator) -> SceneObject:
    """A noisy copy of ``obj`` (same id and class, no asset id)."""
    c = obj.box.centre + rng.normal(0.0, config.position_sigma, 3) if config.position_sigma else obj.box.centre.copy()
    s = obj.box.size * (1.0 + rng.normal(0.0, config.size_sigma, 3)) if config.size_sigma else obj.box.size.copy()
    s = np.maximum(s, config.min_size_fraction * obj.box.size)
    a = obj.box.yaw + (rng.normal(0.0, math.radians(config.yaw_sigma_deg)) if config.yaw_sigma_deg else 0.0)
    f = obj.shape_feature
    if f is not None:
        f = f + rng.normal(0.0, config.descriptor_sigma, f.shape).astype(np.float32) if config.descriptor_sigma \
            else f.copy()
    return replace(obj, box=Box(c, s, wrap_angle(a)), shape_feature=f, asset_id=None)


def perturb_update(update: IncrementalUpdate, config: InputNoiseConfig, rng: np.random.Generator) -> IncrementalUpdate:
    """The update as the robot would send it: noisy objects, the same relations."""
    return IncrementalUpdate(update.scene_id, update.step, [perturb_object(o, config, rng) for o in update.new_objects],
                             list(update.new_relations))


def perturb_sequence(updates: Sequence[IncrementalUpdate], config: InputNoiseConfig, seed: int
                     ) -> list[IncrementalUpdate]:
    """Noisy copy of a whole sequence, reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    return [perturb_update(u, config, rng) for u in updates]
