"""Baseline 2: local only. No CLS node; each new node sees only its directly linked old nodes.

The same incremental encoder as Incremental3D with the CLS node removed (network context
``none``: E_g = 0), trained the same way (curriculum). Linked old nodes enter with their cached
embeddings, so the only difference to Incremental3D is the global context.
"""

from __future__ import annotations

from inc3d.methods.base import MethodSpec, register_method
from inc3d.methods.incremental3d import load_generator

register_method(MethodSpec(
    name="baseline2",
    description="Baseline 2: local only, no CLS; new nodes see only their directly linked old nodes",
    factory=lambda checkpoint_dir="checkpoints", category="all", assets=None, vocab=None:
        load_generator("baseline2", checkpoint_dir, category, assets, vocab),
    context="none", regime="incremental", curriculum=True,
))
