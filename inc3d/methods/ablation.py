"""Graph ablations at test time: does a method use the edges and the scene context?

:class:`GraphAblation` wraps a built generator and changes what it sees or how its network runs,
nothing else (same checkpoint, same updates, same retrieval):

- ``"full"``: unchanged (the reference the other modes are compared with).
- ``"no_edges"``: every relation is dropped from every update before the wrapped generator sees
  it (``new_relations = []``); the nodes are unchanged. An update that brought relations only
  becomes empty and is not handed over (the evaluator never hands over an empty update either).
  Works for any generator, plug-ins included.
- ``"no_context"``: the network runs without its global context E_g, exactly the way Baseline 2
  runs a network: the CLS node is not built (no ``cls`` edges, no CLS state carried between
  updates) and E_g = 0 in both decoders. For Incremental3D and its ablation (context ``cls``)
  that removes the CLS node; for Baseline 1 (context ``mean``) the mean of the node embeddings is
  replaced by 0. Implemented without touching :mod:`inc3d.nn`: the wrapped generator is copied
  onto a *view* of its network (:func:`context_free_net`: the same parameters and modules, the
  config's ``context`` set to ``"none"``). Baseline 2 has no context (E_g = 0 already) and a
  plug-in has no known network: both raise :class:`AblationNotApplicable`.
- ``"no_graph"``: ``no_edges`` and, for a network with relation pooling over the same-class
  nodes of an update (``ModelConfig.pool_same_class``, docs/model.md), that pooling switched off
  too (a view of the network, as for ``no_context``): no node sees another except through the
  context. For a network without relation pooling it is the same as ``no_edges``; for a plug-in
  (no known network) it raises :class:`AblationNotApplicable`.

Build one with :func:`make_ablated` (a registered method name and a mode), or wrap a generator
you have: ``GraphAblation(make_method("incremental3d", ...), "no_edges")``. The evaluator reaches
them as plug-ins too: ``--methods inc3d.methods.ablation:incremental3d__no_edges`` (one factory
``{method}__{mode}`` per learned method and applicable mode, see :data:`FACTORIES`).
"""

from __future__ import annotations

import copy
import dataclasses
import os

from inc3d.graph import IncrementalUpdate, PlacedObject
from inc3d.methods.base import METHODS, Generator, make_method

#: ablation modes, the reference first
MODES = ("full", "no_edges", "no_context", "no_graph")


class AblationNotApplicable(ValueError):
    """The ablation does not exist for this generator (e.g. ``no_context`` of Baseline 2)."""


def learned_methods() -> list[str]:
    """The registered methods made from a checkpoint (the ones with a network to ablate)."""
    return [m for m, spec in METHODS.items() if spec.trainable]


def context_free_net(net):
    """A view of ``net`` that runs with context ``"none"`` (no CLS node, E_g = 0).

    A shallow copy: parameters, buffers and sub-modules are the very objects of ``net`` (nothing
    is copied or retrained); only the view's ``config.context`` differs, which is what
    :meth:`inc3d.nn.SceneGraphNet.encode`, ``uses_cls`` and :func:`inc3d.nn.build_local_graph`
    (through the generators) read. ``net`` itself is not modified.
    """
    view = copy.copy(net)
    view.config = dataclasses.replace(net.config, context="none")
    return view


def pool_free_net(net):
    """A view of ``net`` without relation pooling over the same-class nodes of an update
    (``config.pool_same_class`` False; pooling over edges stays, and with no edges pools nothing).
    Same parameters and modules as ``net``, which is not modified (see :func:`context_free_net`)."""
    view = copy.copy(net)
    view.config = dataclasses.replace(net.config, pool_same_class=False)
    return view


def _network_of(generator, field: str, mode: str, what: str):
    """The generator's name and network config, or AblationNotApplicable when it has no
    :class:`inc3d.nn.SceneGraphNet` whose config has ``field``."""
    name = getattr(generator, "name", type(generator).__name__)
    config = getattr(getattr(generator, "net", None), "config", None)
    if config is None or not hasattr(config, field):
        raise AblationNotApplicable(f"method {name!r}: no network {what} "
                                    f"({mode} needs a generator over an inc3d.nn.SceneGraphNet)")
    return name, config


def _on_view(generator, view):
    """A copy of ``generator`` over ``view(generator.net)``; the wrapped generator is left as it was."""
    gen = copy.copy(generator)
    gen.net = view(generator.net)
    gen.reset()
    return gen


def _without_pooling(generator):
    _network_of(generator, "pool_same_class", "no_graph", "whose relations could be removed")
    return _on_view(generator, pool_free_net)


def _without_context(generator):
    name, config = _network_of(generator, "context", "no_context", "with a context to remove")
    if config.context == "none":
        raise AblationNotApplicable(f"method {name!r}: its network has no context (context 'none', E_g = 0 "
                                    f"already), so no_context does not apply")
    return _on_view(generator, context_free_net)


class GraphAblation(Generator):
    """A generator that sees no edges (``no_edges``), runs without context (``no_context``) or
    sees no other node except through the context (``no_graph``).

    Args:
        generator: a built generator (:func:`inc3d.methods.make_method`, or any object with
            ``reset``, ``apply`` and ``scene``; ``no_context`` needs one over a network).
        mode: one of :data:`MODES`.

    Attributes:
        inner: the generator that does the work (for ``no_context`` a copy of ``generator`` on
            the context-free view of its network).
        mode: the ablation.
        n_relations_dropped: relations removed since the last ``reset`` (``no_edges``).

    Raises:
        ValueError: unknown mode. AblationNotApplicable: ``no_context`` of a generator without a
            context (Baseline 2, passthrough, plug-ins).
    """

    def __init__(self, generator, mode: str = "full"):
        if mode not in MODES:
            raise ValueError(f"unknown graph ablation {mode!r}; expected one of: {', '.join(MODES)}")
        self.mode = mode
        self.inner = {"no_context": _without_context, "no_graph": _without_pooling}.get(mode, lambda g: g)(generator)
        self.name = getattr(generator, "name", type(generator).__name__)
        self.checkpoint = getattr(generator, "checkpoint", None)
        self.reset()

    def reset(self, scene_id: str | None = None) -> None:
        self.n_relations_dropped = 0
        self.inner.reset(scene_id)

    def apply(self, update: IncrementalUpdate) -> list[PlacedObject]:
        if self.mode in ("no_edges", "no_graph") and update.new_relations:
            self.n_relations_dropped += len(update.new_relations)
            update = dataclasses.replace(update, new_relations=[])  # a new update: the caller's stays intact
            if not update.new_objects:
                return []
        return list(self.inner.apply(update))

    def scene(self) -> dict[int, PlacedObject]:
        return dict(self.inner.scene())


def applicable_modes(method: str) -> list[str]:
    """The modes of :data:`MODES` that exist for a registered method (``no_context`` needs a context)."""
    spec = METHODS.get(method)
    if spec is None or not spec.trainable:
        return ["full", "no_edges"]
    return list(MODES) if spec.context != "none" else ["full", "no_edges", "no_graph"]


def make_ablated(name: str, mode: str, checkpoint_dir: str | os.PathLike = "checkpoints", category: str = "all",
                 assets=None, vocab=None) -> GraphAblation:
    """:func:`inc3d.methods.make_method` wrapped in :class:`GraphAblation` of ``mode``."""
    if mode not in MODES:
        raise ValueError(f"unknown graph ablation {mode!r}; expected one of: {', '.join(MODES)}")
    return GraphAblation(make_method(name, checkpoint_dir=checkpoint_dir, category=category, assets=assets,
                                     vocab=vocab), mode)


def _factory(method: str, mode: str):
    def factory(*, assets=None, checkpoint_dir="checkpoints", category="all"):
        return make_ablated(method, mode, checkpoint_dir=checkpoint_dir, category=category, assets=assets)

    factory.__name__ = factory.__qualname__ = f"{method}__{mode}"
    factory.__doc__ = f"Plug-in factory: {method} with the graph ablation {mode!r} (:class:`GraphAblation`)."
    return factory


#: plug-in factories ``{method}__{mode}`` (also module attributes), for every learned method and
#: every ablation that applies to it: ``--methods inc3d.methods.ablation:baseline1__no_context``
FACTORIES = {f"{m}__{mode}": _factory(m, mode) for m in learned_methods() for mode in applicable_modes(m)
             if mode != "full"}
globals().update(FACTORIES)
