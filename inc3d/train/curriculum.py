"""Curriculum by number of incremental steps (few -> many), and its ablation.

A sequence of K updates can be shown to the model in fewer steps by merging consecutive updates
(:func:`merge_steps`): with 1 step the whole room arrives at once (the full-graph autoencoder),
with K steps it arrives cluster by cluster as at test time.

- **Curriculum** (Incremental3D): at epoch e every training sequence is merged to at most
  ``cap(e)`` steps, where ``cap`` grows linearly from ``start_steps`` at the first epoch to the
  longest sequence at ``ramp_fraction`` of the epochs (and stays there); within an epoch the
  batches go from the sequences with the fewest steps to those with the most.
- **No curriculum** (the ablation): batches are random, and each batch gets a step count drawn
  uniformly from 1..(longest sequence); its sequences are merged to that many steps.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Sequence

import numpy as np

from inc3d.graph import IncrementalUpdate


@dataclass
class CurriculumConfig:
    """Step-count curriculum settings."""

    enabled: bool = True  # False: the ablation (step counts random per batch, random batch order)
    start_steps: int = 1  # step cap at the first epoch
    ramp_fraction: float = 0.5  # fraction of the epochs after which sequences have all their steps

    def __post_init__(self):
        if self.start_steps < 1:
            raise ValueError(f"start_steps must be >= 1, got {self.start_steps}")
        if not 0 <= self.ramp_fraction <= 1:
            raise ValueError(f"ramp_fraction must be in [0, 1], got {self.ramp_fraction}")

    def to_dict(self) -> dict:
        return asdict(self)


def merge_steps(updates: Sequence[IncrementalUpdate], n_steps: int) -> list[IncrementalUpdate]:
    """Merge consecutive updates into ``min(n_steps, len(updates))`` updates of near-equal length.

    Objects and relations keep their order; steps are renumbered from 0.
    """
    if n_steps < 1:
        raise ValueError(f"n_steps must be >= 1, got {n_steps}")
    k = len(updates)
    if n_steps >= k:
        return list(updates)
    bounds = np.linspace(0, k, n_steps + 1).round().astype(int)
    out = []
    for s in range(n_steps):
        group = updates[bounds[s]:bounds[s + 1]]
        out.append(IncrementalUpdate(group[0].scene_id, s, [o for u in group for o in u.new_objects],
                                     [r for u in group for r in u.new_relations]))
    return out


def step_cap(epoch: int, epochs: int, max_steps: int, config: CurriculumConfig) -> int:
    """The curriculum's step cap at 0-based ``epoch`` of ``epochs``."""
    if max_steps <= config.start_steps:
        return max_steps
    ramp_epochs = config.ramp_fraction * max(epochs - 1, 0)
    t = 1.0 if ramp_epochs <= 0 else min(1.0, epoch / ramp_epochs)
    return int(min(max_steps, math.floor(config.start_steps + t * (max_steps - config.start_steps) + 1e-9)))


def plan_epoch(lengths: Sequence[int], epoch: int, epochs: int, batch_size: int, config: CurriculumConfig,
               rng: np.random.Generator) -> list[tuple[list[int], int]]:
    """Batches of one epoch: a list of (sequence indices, step count to merge them to).

    Args:
        lengths: number of steps of each training sequence.
        epoch, epochs: 0-based epoch and total epochs.
        batch_size: sequences per batch.
        config: curriculum settings.
        rng: the epoch's random generator.
    """
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    lengths = np.asarray(lengths, dtype=int)
    if len(lengths) == 0:
        return []
    max_steps = int(lengths.max())
    order = rng.permutation(len(lengths))
    batches = []
    if config.enabled:
        cap = step_cap(epoch, epochs, max_steps, config)
        eff = np.minimum(lengths, cap)
        order = order[np.argsort(eff[order], kind="stable")]  # few -> many, random within ties
        for i in range(0, len(order), batch_size):
            idx = [int(j) for j in order[i:i + batch_size]]
            batches.append((idx, cap))
    else:
        for i in range(0, len(order), batch_size):
            idx = [int(j) for j in order[i:i + batch_size]]
            batches.append((idx, int(rng.integers(1, max_steps + 1))))
    return batches
