"""Incremental3D: encode only the update and its 1-hop neighbourhood, with a persistent CLS node.

Per update (see :mod:`inc3d.nn.encoder`): the new nodes, the old nodes directly linked to them
(cached per-layer embeddings, never recomputed) and the scene's CLS node, whose state from the
previous step is the input and whose output is the new scene embedding E_g. The Box and Shape
heads decode the new nodes only; each new node's shape code retrieves the nearest asset of its
class, placed with ``transform = box.transform()``. The cache is a dict id -> (L+1, H) tensor:
nothing in ``apply`` scans the whole scene.

Inference runs under ``torch.inference_mode``; it is meant for one CPU thread (the caller sets
``torch.set_num_threads``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from inc3d.graph import Box, IncrementalUpdate, PlacedObject, wrap_angle
from inc3d.methods.base import Generator, MethodSpec, checkpoint_path, register_method
from inc3d.nn import GraphPart, SceneGraphNet, build_local_graph, objects_to_arrays


def place(obj_id: int, cls: str, box_row: np.ndarray, feature: np.ndarray, assets) -> PlacedObject:
    """A :class:`PlacedObject` from a predicted (7,) box and (D,) shape code (asset by retrieval)."""
    box = Box(box_row[:3], np.maximum(box_row[3:6], 1e-4), wrap_angle(float(box_row[6])))
    rec = assets.retrieve(cls, feature) if assets is not None else None
    return PlacedObject(obj_id, cls, box, None if rec is None else rec.asset_id)


def forward_step(net: SceneGraphNet, objs, relations, cache: dict, cls_state):
    """One inference pass: encode ``objs`` (the active nodes) with the cached old nodes that
    ``relations`` link to them (and the CLS node when the network has one), then decode.

    Args:
        net: the trained network.
        objs: the N objects to predict.
        relations: edges among them and to cached old nodes; edges to unknown ids are skipped.
        cache: id -> (L+1, H) embeddings of old nodes (read only).
        cls_state: (1, H) CLS state of the previous step, or None without CLS.

    Returns:
        (states (N, L+1, H), new CLS state or None, boxes (N, 7) ndarray, shape codes (N, D) ndarray).
    """
    c, b, f = objects_to_arrays(objs, net.vocab, net.feature_dim)
    classes, boxes, feats = torch.from_numpy(c), torch.from_numpy(b), torch.from_numpy(f)
    graph = build_local_graph([GraphPart([o.id for o in objs], relations, cache)],
                              net.encoder.cls_predicate, net.uses_cls)
    states, eg, cls_out = net.encode(graph, classes, boxes, feats, cls_state)
    p_boxes, p_feats = net.decode(states[:, -1], eg, classes, boxes, feats)
    return states, cls_out, p_boxes.numpy(), p_feats.numpy()


class IncrementalGenerator(Generator):
    """Step-by-step generator over a trained :class:`SceneGraphNet` (context ``cls`` or ``none``).

    Args:
        net: the trained network.
        assets: asset database for retrieval (None: asset ids stay None).
        name: registry name reported by this generator.
    """

    def __init__(self, net: SceneGraphNet, assets=None, name: str = "incremental3d"):
        if net.config.context == "mean":
            raise ValueError("IncrementalGenerator needs a network with context 'cls' or 'none', got 'mean' "
                             "(a full-regeneration network: use baseline1)")
        if assets is not None and assets.feature_dim != net.feature_dim:
            raise ValueError(f"network uses shape features of length {net.feature_dim}, "
                             f"asset database has {assets.feature_dim}")
        self.net, self.assets, self.name = net.eval(), assets, name
        self.reset()

    def reset(self, scene_id: str | None = None) -> None:
        self.scene_id = scene_id
        self._cache: dict[int, torch.Tensor] = {}
        self._cls = self.net.encoder.cls_init.detach().clone()[None] if self.net.uses_cls else None
        self._placed: dict[int, PlacedObject] = {}

    @property
    def scene_embedding(self) -> torch.Tensor | None:
        """(H,) current E_g (None without CLS)."""
        return None if self._cls is None else self._cls[0]

    def apply(self, update: IncrementalUpdate) -> list[PlacedObject]:
        objs = update.new_objects
        if not objs:
            return []
        with torch.inference_mode():
            states, cls_out, pb, pf = forward_step(self.net, objs, update.new_relations, self._cache, self._cls)
            if self.net.uses_cls:
                self._cls = cls_out
            for i, o in enumerate(objs):
                self._cache[o.id] = states[i]
        return self._keep([place(o.id, o.cls, pb[i], pf[i], self.assets) for i, o in enumerate(objs)])

#: Loaded networks, shared by the generators of one process: (resolved path, mtime_ns, size,
#: vocabulary, feature_dim) -> (network, metadata). Generators only run them under inference_mode.
_NETS: dict[tuple, tuple] = {}
_MAX_NETS = 32


def resolve_checkpoint(checkpoint_dir, method: str, category: str) -> tuple[Path, str]:
    """The checkpoint a trained method uses for ``category`` and the category it is loaded as.

    ``{checkpoint_dir}/{method}-{category}.pt`` when it exists; else ``{method}-all.pt`` (the
    all-categories model, loaded as category ``"all"``) when that exists; else the per-category
    path (missing: the caller reports it).
    """
    path = checkpoint_path(checkpoint_dir, method, category)
    if category != "all" and not path.is_file() and checkpoint_path(checkpoint_dir, method, "all").is_file():
        return checkpoint_path(checkpoint_dir, method, "all"), "all"
    return path, category


def load_generator(method: str, checkpoint_dir, category: str, assets=None, vocab=None, cls=IncrementalGenerator,
                   perception: str | None = None):
    """Load ``{checkpoint_dir}/{method}-{category}.pt`` (else ``{method}-all.pt``) into a generator class.

    The checkpoint's stored method and category must be ``method`` and the category it is loaded
    as (:func:`inc3d.train.checkpoint.load_checkpoint` refuses a mismatch). The generator's
    ``checkpoint`` attribute says which file was used: ``{"path", "category", "fallback",
    "perception"}`` (``fallback`` True when ``{method}-all.pt`` stands in for a missing
    per-category file; ``perception``: the robot it was trained for). With ``perception`` given, a
    checkpoint trained for the other robot is refused (:class:`CheckpointError` naming both). A
    network read once is shared by later generators of this process (keyed by the file's path,
    modification time and size, so a rewritten file is read again).
    """
    from inc3d.train.checkpoint import CheckpointError, check_perception, load_checkpoint

    path, loaded_as = resolve_checkpoint(checkpoint_dir, method, category)
    if not path.is_file():
        raise CheckpointError(
            f"no checkpoint for method {method!r}, category {category!r}: expected {path}; train one with "
            f"`inc3d train --data DIR --category {category} --method {method} --out {checkpoint_dir}`")
    st = path.stat()
    feature_dim = None if assets is None else assets.feature_dim
    key = (str(path.resolve()), st.st_mtime_ns, st.st_size, None if vocab is None else repr(vocab.to_dict()),
           feature_dim, method, loaded_as)
    if key not in _NETS:
        while len(_NETS) >= _MAX_NETS:  # drop the oldest (5 methods x 3 categories fit)
            del _NETS[next(iter(_NETS))]
        _NETS[key] = load_checkpoint(path, vocab=vocab, feature_dim=feature_dim, method=method, category=loaded_as)
    net, meta = _NETS[key]
    trained_for = check_perception(meta, perception, path)
    gen = cls(net, assets, name=method)
    gen.checkpoint = {"path": str(path), "category": loaded_as, "fallback": loaded_as != category,
                      "perception": trained_for}
    return gen


def register_trained(name: str, description: str, cls=IncrementalGenerator, **spec) -> MethodSpec:
    """Register a method made from its checkpoint ``{name}-{category}.pt`` by :func:`load_generator`.

    ``spec`` holds the training settings of :class:`MethodSpec` (context, regime, curriculum).
    """
    def factory(checkpoint_dir="checkpoints", category="all", assets=None, vocab=None, perception=None):
        return load_generator(name, checkpoint_dir, category, assets, vocab, cls=cls, perception=perception)

    return register_method(MethodSpec(name=name, description=description, factory=factory, **spec))


register_trained("incremental3d", "Incremental3D: CLS context, cached old-node embeddings, curriculum training",
                 context="cls", regime="incremental", curriculum=True)
register_trained("incremental3d_nocurriculum",
                 "Incremental3D trained without curriculum (step counts random per batch), the ablation",
                 context="cls", regime="incremental", curriculum=False)
