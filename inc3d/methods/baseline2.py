"""Baseline 2: local only. No CLS node; each new node sees only its directly linked old nodes.

The same incremental encoder as Incremental3D with the CLS node removed (network context
``none``: E_g = 0), trained the same way (curriculum). Linked old nodes enter with their cached
embeddings, so the only difference to Incremental3D is the global context.
"""

from __future__ import annotations

from inc3d.methods.incremental3d import register_trained

register_trained("baseline2", "Baseline 2: local only, no CLS; new nodes see only their directly linked old nodes",
                 context="none", regime="incremental", curriculum=True)
