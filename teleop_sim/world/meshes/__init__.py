"""Parametric furniture meshes, one module per furniture family.

Each family module exposes ``FAMILIES: dict[str, Family]`` (fine class -> family). A family's
``build(rng, variant)`` returns one mesh in metres (front +x, up +z, standing on z = 0); the
discrete structure comes from ``variant`` (an index into ``Family.variants``, whose entries name
the structure in words) and the continuous proportions from ``rng``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import trimesh


@dataclass(frozen=True)
class Family:
    """A fine class's family of parametric shapes.

    Attributes:
        cls: fine class name (SG-FRONT vocabulary).
        variants: short descriptions of the structural variants, in index order.
        build: ``build(rng, variant) -> trimesh.Trimesh`` in metres; ``variant`` in
            ``range(len(variants))``.
    """

    cls: str
    variants: tuple[str, ...]
    build: Callable[[np.random.Generator, int], trimesh.Trimesh]

    def __post_init__(self):
        if len(self.variants) < 1:
            raise ValueError(f"family {self.cls!r} needs at least one variant, got none")
