"""Scene-graph noise of the Incremental3D paper, Appendix A.2, applied to a whole session.

Four kinds, chosen by name from :data:`NOISE_TYPES` (plus ``"none"``):

- ``node_label`` (Alg. 3): a node's class is replaced by a class drawn uniformly from the label
  set *without* its true class.
- ``edge_predicate`` (Alg. 4): an edge's predicate is replaced by one drawn uniformly from the 15
  predicates without the true one.
- ``missing_edge``: an edge is removed.
- ``missing_node``: a node is removed together with every edge incident to it, in every update of
  the session (edges sent later that name it are dropped too).

Counting (per scene, i.e. per session): the items are all nodes (for ``node_label`` and
``missing_node``) or all edges (for the edge kinds) of the session's updates, N of them; exactly
``floor(p * N)`` distinct items are corrupted, chosen uniformly without replacement with
``numpy.random.default_rng(seed)``. ``floor`` is taken with a 1e-9 guard so that 0.29 * 100 gives
29, not 28 from float rounding. Because corruption is decided on the whole session at once, a
node's wrong label or removal is consistent across all the updates that mention it.

The label set for ``node_label`` defaults to the fine SG-FRONT classes
(:data:`inc3d.vocab.FINE_CLASSES`); an evaluator may pass the classes its asset database knows,
so that a wrong label still retrieves a (wrong) asset.

Inputs are never modified; the returned updates are new objects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from inc3d.graph import IncrementalUpdate, Relation
from inc3d.vocab import FINE_CLASSES, NUM_PREDICATES

NO_NOISE = "none"
#: The noise rates of the paper's Table 5 / Figure 5 (0 is the noise-free reference).
PAPER_NOISE_RATES: tuple[float, ...] = (0.02, 0.05, 0.1, 0.2, 0.3)


@dataclass
class NoiseConfig:
    """One noise setting.

    Attributes:
        kind: ``none`` or one of :data:`NOISE_TYPES`.
        rate: fraction of items to corrupt, in [0, 1].
        seed: seed of the item choice and of the drawn labels.
    """

    kind: str = NO_NOISE  # which corruption (none, node_label, edge_predicate, missing_edge, missing_node)
    rate: float = 0.0  # fraction p of the session's nodes or edges corrupted: floor(p * N) items
    seed: int = 0  # seed for numpy.random.default_rng

    def __post_init__(self):
        choices = (NO_NOISE, *NOISE_TYPES)
        if self.kind not in choices:
            raise ValueError(f"unknown noise kind {self.kind!r}; expected one of: {', '.join(choices)}")
        self.rate = float(self.rate)
        if not 0.0 <= self.rate <= 1.0:
            raise ValueError(f"noise rate must be in [0, 1], got {self.rate}")
        if self.kind == NO_NOISE and self.rate != 0.0:
            raise ValueError(f"noise kind 'none' needs rate 0, got {self.rate}")
        self.seed = int(self.seed)

    @property
    def label(self) -> str:
        """Short name for file names and tables, e.g. ``node_label-0.10`` or ``none``."""
        return NO_NOISE if self.kind == NO_NOISE or self.rate == 0 else f"{self.kind}-{self.rate:.2f}"


@dataclass
class NoiseResult:
    """The corrupted session and what was changed.

    Attributes:
        updates: the corrupted updates, one per input update (an update may become empty).
        n_items: N, the number of nodes or edges the kind draws from.
        n_corrupted: floor(p * N).
        removed_nodes: ids of nodes removed (``missing_node``).
        relabelled: node id -> (true class, drawn class) (``node_label``).
        changed_edges: (update index, edge index, true predicate, drawn predicate) (``edge_predicate``).
        removed_edges: (update index, edge index) of edges removed by ``missing_edge`` (not those
            removed as incident to a missing node).
    """

    updates: list[IncrementalUpdate]
    n_items: int = 0
    n_corrupted: int = 0
    removed_nodes: set[int] = field(default_factory=set)
    relabelled: dict[int, tuple[str, str]] = field(default_factory=dict)
    changed_edges: list[tuple[int, int, int, int]] = field(default_factory=list)
    removed_edges: list[tuple[int, int]] = field(default_factory=list)


def parse_noise(spec: str, seed: int = 0) -> NoiseConfig:
    """``"none"`` or ``"KIND:RATE"`` (e.g. ``"missing_node:0.1"``) -> :class:`NoiseConfig`."""
    if spec.strip() == NO_NOISE:
        return NoiseConfig(seed=seed)
    kind, sep, rate = spec.partition(":")
    if not sep:
        raise ValueError(f"noise must be 'none' or KIND:RATE (e.g. missing_node:0.1), got {spec!r}")
    try:
        value = float(rate)
    except ValueError:
        raise ValueError(f"noise rate in {spec!r} must be a number, got {rate!r}") from None
    return NoiseConfig(kind.strip(), value, seed)


def paper_noise_grid(seed: int = 0, rates=PAPER_NOISE_RATES) -> list[NoiseConfig]:
    """Every noise kind at every rate (the paper's Table 5), without the noise-free reference."""
    return [NoiseConfig(kind, r, seed) for kind in NOISE_TYPES for r in rates]


def corrupted_count(rate: float, n: int) -> int:
    """floor(rate * n), guarded against float rounding just below an integer."""
    return int(math.floor(rate * n + 1e-9))


def _copy(updates: Sequence[IncrementalUpdate]) -> list[IncrementalUpdate]:
    return [IncrementalUpdate(u.scene_id, u.step, [replace(o) for o in u.new_objects], list(u.new_relations))
            for u in updates]


def _edge_index(updates) -> list[tuple[int, int]]:
    return [(i, j) for i, u in enumerate(updates) for j in range(len(u.new_relations))]


def _node_label(updates, rate, rng, classes) -> NoiseResult:
    nodes = [(i, j) for i, u in enumerate(updates) for j in range(len(u.new_objects))]
    k = corrupted_count(rate, len(nodes))
    out = NoiseResult(updates, len(nodes), k)
    for pick in sorted(rng.choice(len(nodes), size=k, replace=False)) if k else []:
        i, j = nodes[pick]
        obj = updates[i].new_objects[j]
        others = [c for c in classes if c != obj.cls]
        if not others:
            raise ValueError(f"node_label noise needs at least 2 classes in the label set, got {list(classes)}")
        new_cls = others[int(rng.integers(len(others)))]
        out.relabelled[obj.id] = (obj.cls, new_cls)
        updates[i].new_objects[j] = replace(obj, cls=new_cls)
    return out


def _edge_predicate(updates, rate, rng, classes) -> NoiseResult:
    edges = _edge_index(updates)
    k = corrupted_count(rate, len(edges))
    out = NoiseResult(updates, len(edges), k)
    for pick in sorted(rng.choice(len(edges), size=k, replace=False)) if k else []:
        i, j = edges[pick]
        r = updates[i].new_relations[j]
        others = [p for p in range(NUM_PREDICATES) if p != r.predicate]
        new_p = others[int(rng.integers(len(others)))]
        out.changed_edges.append((i, j, r.predicate, new_p))
        updates[i].new_relations[j] = Relation(r.subject, new_p, r.object)
    return out


def _missing_edge(updates, rate, rng, classes) -> NoiseResult:
    edges = _edge_index(updates)
    k = corrupted_count(rate, len(edges))
    out = NoiseResult(updates, len(edges), k)
    drop = {edges[p] for p in (rng.choice(len(edges), size=k, replace=False) if k else [])}
    out.removed_edges = sorted(drop)
    for i, u in enumerate(updates):
        u.new_relations = [r for j, r in enumerate(u.new_relations) if (i, j) not in drop]
    return out


def _missing_node(updates, rate, rng, classes) -> NoiseResult:
    ids = [o.id for u in updates for o in u.new_objects]
    k = corrupted_count(rate, len(ids))
    out = NoiseResult(updates, len(ids), k)
    gone = {ids[p] for p in (rng.choice(len(ids), size=k, replace=False) if k else [])}
    out.removed_nodes = gone
    for u in updates:
        u.new_objects = [o for o in u.new_objects if o.id not in gone]
        u.new_relations = [r for r in u.new_relations if r.subject not in gone and r.object not in gone]
    return out


#: name -> corruption function (updates copy, rate, rng, label set) -> NoiseResult.
NOISE_TYPES: dict[str, Callable] = {
    "node_label": _node_label,
    "edge_predicate": _edge_predicate,
    "missing_edge": _missing_edge,
    "missing_node": _missing_node,
}


def apply_noise(updates: Sequence[IncrementalUpdate], config: NoiseConfig | str = NO_NOISE,
                rate: float | None = None, seed: int | None = None,
                classes: Sequence[str] | None = None) -> NoiseResult:
    """Corrupt one session's updates.

    Args:
        updates: the session's updates in order (all of one scene).
        config: a :class:`NoiseConfig`, or a kind name (then ``rate`` and ``seed`` apply).
        rate: fraction in [0, 1] when ``config`` is a name.
        seed: seed when ``config`` is a name (default 0).
        classes: label set for ``node_label`` (default: the fine SG-FRONT classes).

    Returns:
        :class:`NoiseResult` with new update objects (the input is left untouched).
    """
    if isinstance(config, str):
        config = NoiseConfig(config, 0.0 if rate is None else rate, 0 if seed is None else seed)
    elif rate is not None or seed is not None:
        raise ValueError("give rate and seed inside the NoiseConfig, not next to it")
    copied = _copy(updates)
    if config.kind == NO_NOISE or config.rate == 0.0:
        return NoiseResult(copied)
    rng = np.random.default_rng(config.seed)
    label_set = tuple(FINE_CLASSES if classes is None else classes)
    return NOISE_TYPES[config.kind](copied, config.rate, rng, label_set)
