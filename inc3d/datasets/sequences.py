"""Incremental sequence construction: turn one whole room into a stream of scene-graph updates.

SG-FRONT has no sequences; Incremental3D builds them per room like this (and so does this module):

1. **Clusters.** DBSCAN (scikit-learn) on the objects' floor-plane centres ``(x, y)`` with
   ``eps`` and ``min_samples`` from :class:`SequenceConfig`. With ``min_samples = 1`` (the
   default) DBSCAN is single-linkage at distance ``eps`` and every object belongs to a cluster;
   with ``min_samples > 1`` DBSCAN may label objects as noise, and each noise object becomes its
   own singleton cluster. Objects are fed to DBSCAN sorted by id and clusters are numbered by
   their smallest object id, so the result never depends on the order of ``scene.objects``.
2. **Cluster adjacency.** Two clusters are adjacent when the minimum distance between one
   object of each is below ``adjacency_distance`` metres. The object distance is chosen by name
   (``adjacency_metric``): ``"footprint"`` (default) is the distance between the two oriented
   floor footprints (0 when they overlap), ``"centre"`` the distance between floor-plane centres.
   If the adjacency graph is not connected, its components are joined greedily (Kruskal on
   components): the closest pair of clusters lying in different components, by the same cluster
   distance, gets a *bridge* edge, until one component remains. Bridges are part of
   :attr:`SequencePlan.adjacency` (so they count as "directly connected" below) and are also
   listed in :attr:`SequencePlan.bridges`.
3. **Entry.** The cluster whose centre (mean of its objects' floor centres) is farthest from the
   global centroid (mean of all objects' floor centres); ties go to the lower cluster index.
4. **Order.** A nearest-neighbour greedy tour from the entry over cluster centres, where each
   step goes to the nearest unvisited cluster *adjacent to the current one* when there is one,
   else to the nearest unvisited cluster. Then one 2-opt pass over the open path: for every
   ``1 <= i < j < K`` (the entry stays first) the segment ``order[i..j]`` is reversed when that
   strictly shortens the path (sum of Euclidean distances between consecutive cluster centres)
   *and* the new order keeps the adjacency property: a step never goes to a cluster that is not
   adjacent to the previous one while an unvisited adjacent one exists. Moves are applied
   immediately (first improvement), so the pass is O(K^2) candidate moves.
5. **Steps.** Step ``k`` inserts the objects of cluster ``order[k]`` as the new nodes. A relation
   is kept when both ends lie in the same cluster, or when its ends lie in two adjacent clusters
   (it then arrives with the later of the two); every other relation is dropped.

Relations refer to object ids, so updates need no index remapping on the wire;
:func:`local_indices` gives the per-step local node indexing that models use.

Everything here is deterministic: no randomness is involved.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Iterable, Sequence

import numpy as np

from inc3d.graph import Box, IncrementalUpdate, Relation, Scene, SceneObject

#: Tolerance under which a 2-opt move does not count as shortening the path (metres).
TWO_OPT_TOLERANCE = 1e-9


# ---------------------------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------------------------

def footprint_distances(boxes_a: Sequence[Box], boxes_b: Sequence[Box]) -> np.ndarray:
    """Pairwise distances between oriented floor footprints, in metres.

    Args:
        boxes_a: M boxes; boxes_b: N boxes.

    Returns:
        (M, N) float: the minimum planar distance between the two footprints, 0 when they
        overlap or touch (separating-axis test).
    """
    fa = np.stack([b.footprint() for b in boxes_a]) if len(boxes_a) else np.zeros((0, 4, 2))
    fb = np.stack([b.footprint() for b in boxes_b]) if len(boxes_b) else np.zeros((0, 4, 2))
    return _footprint_pair_distance(fa[:, None], fb[None, :])


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p (..., 2) to segments a-b (..., 2); broadcasting."""
    ab = b - a
    denom = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)
    t = np.clip(np.sum((p - a) * ab, axis=-1) / denom, 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def _footprint_pair_distance(fa: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """Distance between convex quads fa (..., 4, 2) and fb (..., 4, 2), broadcast over ``...``."""
    fa, fb = np.broadcast_arrays(fa, fb)
    # vertex of one to edge of the other, both ways
    ea0, ea1 = fa, np.roll(fa, -1, axis=-2)
    eb0, eb1 = fb, np.roll(fb, -1, axis=-2)
    d_ab = _point_segment_distance(fa[..., :, None, :], eb0[..., None, :, :], eb1[..., None, :, :])
    d_ba = _point_segment_distance(fb[..., :, None, :], ea0[..., None, :, :], ea1[..., None, :, :])
    dist = np.minimum(d_ab.min(axis=(-1, -2)), d_ba.min(axis=(-1, -2)))
    # separating-axis test: the quads overlap when no edge normal separates them
    overlap = np.ones(dist.shape, dtype=bool)
    for quad in (fa, fb):
        for k in (0, 1):
            edge = quad[..., k + 1, :] - quad[..., k, :]
            axis = np.stack([-edge[..., 1], edge[..., 0]], axis=-1)[..., None, :]
            pa = np.sum(fa * axis, axis=-1)
            pb = np.sum(fb * axis, axis=-1)
            overlap &= (pa.max(-1) >= pb.min(-1)) & (pb.max(-1) >= pa.min(-1))
    return np.where(overlap, 0.0, dist)


def _centre_pair_distance(ca: np.ndarray, cb: np.ndarray) -> np.ndarray:
    return np.linalg.norm(ca - cb, axis=-1)


# ---------------------------------------------------------------------------------------------
# configuration
# ---------------------------------------------------------------------------------------------

#: Object-to-object planar distance used for cluster adjacency, by name.
ADJACENCY_METRICS: tuple[str, ...] = ("footprint", "centre")


@dataclass
class SequenceConfig:
    """How a room is cut into incremental steps.

    Attributes:
        eps: DBSCAN neighbourhood radius on floor-plane object centres, metres (> 0).
        min_samples: DBSCAN core-point count (>= 1); 1 puts every object in a cluster, larger
            values turn DBSCAN noise objects into singleton clusters.
        adjacency_distance: two clusters are adjacent when some pair of their objects is closer
            than this, metres (>= 0; strict "<").
        adjacency_metric: object distance for adjacency: ``"footprint"`` (oriented floor
            footprints, 0 when overlapping) or ``"centre"`` (floor-plane centres).
        two_opt: run the single 2-opt pass after the greedy tour.
    """

    eps: float = 1.0
    min_samples: int = 1
    adjacency_distance: float = 1.0
    adjacency_metric: str = "footprint"
    two_opt: bool = True

    def __post_init__(self):
        if not (isinstance(self.eps, (int, float)) and np.isfinite(self.eps) and self.eps > 0):
            raise ValueError(f"eps must be a finite number > 0 (metres), got {self.eps!r}")
        if isinstance(self.min_samples, bool) or not isinstance(self.min_samples, (int, np.integer)) \
                or self.min_samples < 1:
            raise ValueError(f"min_samples must be an integer >= 1, got {self.min_samples!r}")
        if not (isinstance(self.adjacency_distance, (int, float)) and np.isfinite(self.adjacency_distance)
                and self.adjacency_distance >= 0):
            raise ValueError(f"adjacency_distance must be a finite number >= 0 (metres), "
                             f"got {self.adjacency_distance!r}")
        if self.adjacency_metric not in ADJACENCY_METRICS:
            raise ValueError(f"unknown adjacency_metric {self.adjacency_metric!r}; "
                             f"expected one of: {', '.join(ADJACENCY_METRICS)}")
        self.eps = float(self.eps)
        self.min_samples = int(self.min_samples)
        self.adjacency_distance = float(self.adjacency_distance)


# ---------------------------------------------------------------------------------------------
# the plan
# ---------------------------------------------------------------------------------------------

@dataclass
class SequencePlan:
    """The clusters of a room and the order in which they are inserted.

    Attributes:
        clusters: K lists of object ids (each sorted ascending); cluster ``c`` is ``clusters[c]``.
        adjacency: (K, K) bool, symmetric, False on the diagonal; spatial adjacency plus bridges.
        bridges: (a, b) cluster pairs (a < b) added only to make the adjacency graph connected.
        entry: index of the entry cluster (farthest from the centroid).
        order: (K,) int, cluster indices in visiting order; ``order[0] == entry``.
        greedy_order: (K,) int, the order before the 2-opt pass.
        centroid: (2,) float, mean floor-plane centre of all objects, metres.
        cluster_centres: (K, 2) float, mean floor-plane centre of each cluster, metres.
    """

    clusters: list[list[int]]
    adjacency: np.ndarray
    bridges: list[tuple[int, int]]
    entry: int
    order: np.ndarray
    greedy_order: np.ndarray
    centroid: np.ndarray
    cluster_centres: np.ndarray
    _cluster_of: dict = field(default=None, init=False, repr=False, compare=False)  # type: ignore[assignment]

    def __post_init__(self):
        self._cluster_of = {oid: c for c, ids in enumerate(self.clusters) for oid in ids}

    @property
    def num_clusters(self) -> int:
        return len(self.clusters)

    def cluster_of(self, object_id: int) -> int:
        """Cluster index of an object id; KeyError naming the id when it is not in the plan."""
        try:
            return self._cluster_of[int(object_id)]
        except KeyError:
            raise KeyError(f"object id {object_id} is not in this plan") from None

    def step_of_cluster(self) -> np.ndarray:
        """(K,) int: the step at which each cluster is inserted."""
        pos = np.empty(len(self.order), dtype=np.int64)
        pos[self.order] = np.arange(len(self.order))
        return pos

    def path_length(self, order: Sequence[int] | None = None) -> float:
        """Length in metres of a visiting order (default: :attr:`order`) over cluster centres."""
        return path_length(self.cluster_centres, self.order if order is None else order)


def path_length(centres: np.ndarray, order: Sequence[int]) -> float:
    """Sum of Euclidean distances between consecutive centres of an open path.

    Args:
        centres: (K, 2) float, metres.
        order: (K,) int, a visiting order.
    """
    order = np.asarray(order, dtype=np.int64)
    if len(order) < 2:
        return 0.0
    pts = centres[order]
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def respects_adjacency(order: Sequence[int], adjacency: np.ndarray) -> bool:
    """True when no step of ``order`` goes to a cluster not adjacent to the previous one while an
    unvisited cluster adjacent to the previous one exists."""
    order = np.asarray(order, dtype=np.int64)
    pos = np.empty(len(order), dtype=np.int64)
    pos[order] = np.arange(len(order))
    return _violations(order, pos, adjacency, range(1, len(order))) == 0


def _violations(order: np.ndarray, pos: np.ndarray, adjacency: np.ndarray, ks: Iterable[int]) -> int:
    """Number of positions k in ``ks`` where the adjacency property fails."""
    bad = 0
    for k in ks:
        prev, cur = order[k - 1], order[k]
        if adjacency[prev, cur]:
            continue
        nbrs = np.flatnonzero(adjacency[prev])
        if nbrs.size and pos[nbrs].max() > k - 1:  # some neighbour of prev is still unvisited at k
            bad += 1
    return bad


def _floor_centres(objects: Sequence[SceneObject]) -> np.ndarray:
    return np.array([o.box.centre[:2] for o in objects], dtype=np.float64).reshape(-1, 2)


def _cluster_objects(centres: np.ndarray, config: SequenceConfig) -> np.ndarray:
    """(N,) int cluster label per object (objects already sorted by id), renumbered 0..K-1 by
    first appearance; DBSCAN noise becomes singleton clusters."""
    # a k-d tree gives the same (exact) neighbourhoods as brute force, without the OpenMP
    # start-up of sklearn's brute-force path, which costs tens of ms on a busy machine
    if config.min_samples == 1:
        raw = _single_linkage_labels(centres, config.eps)
    else:
        from sklearn.cluster import DBSCAN  # imported here: sklearn is slow to import

        raw = DBSCAN(eps=config.eps, min_samples=config.min_samples, algorithm="kd_tree").fit(centres).labels_
    labels = np.empty(len(raw), dtype=np.int64)
    mapping: dict[int, int] = {}
    for i, lab in enumerate(raw):
        key = int(lab) if lab >= 0 else -1 - i  # each noise point is its own key
        if key not in mapping:
            mapping[key] = len(mapping)
        labels[i] = mapping[key]
    return labels


def _single_linkage_labels(centres: np.ndarray, eps: float) -> np.ndarray:
    """DBSCAN's clusters for ``min_samples = 1`` without the estimator's overhead (~0.5 ms a call).

    Every point is then a core point, and a DBSCAN cluster is the set of points reachable from
    its seed through eps-neighbourhoods, whatever the visiting order. The neighbourhoods are the
    ones ``DBSCAN(eps, algorithm="kd_tree")`` computes: ``NearestNeighbors`` builds
    ``KDTree(X, leaf_size=30, metric="euclidean")`` and calls ``query_radius(X, eps)``, as here.
    Labels are numbered by seed (lowest unlabelled index first), as DBSCAN numbers them.
    """
    from sklearn.neighbors import KDTree  # imported here: sklearn is slow to import

    x = np.ascontiguousarray(centres, dtype=np.float64)
    neighbourhoods = KDTree(x, leaf_size=30, metric="euclidean").query_radius(x, eps)
    labels = np.full(len(x), -1, dtype=np.int64)
    label = 0
    for seed in range(len(x)):
        if labels[seed] != -1:
            continue
        labels[seed] = label
        stack = [seed]
        while stack:
            for v in neighbourhoods[stack.pop()].tolist():
                if labels[v] == -1:
                    labels[v] = label
                    stack.append(v)
        label += 1
    return labels


def _object_distance_fn(objects: Sequence[SceneObject], metric: str) -> tuple[Callable, np.ndarray, np.ndarray]:
    """(pairwise distance function on index arrays, floor centres, bounding radii)."""
    centres = _floor_centres(objects)
    if metric == "centre":
        def fn(i, j):
            return _centre_pair_distance(centres[i], centres[j])
        return fn, centres, np.zeros(len(objects))
    quads = np.stack([o.box.footprint() for o in objects]) if objects else np.zeros((0, 4, 2))
    radii = np.array([0.5 * float(np.hypot(o.box.size[0], o.box.size[1])) for o in objects])

    def fn(i, j):
        return _footprint_pair_distance(quads[i], quads[j])
    return fn, centres, radii


def _cluster_distances(labels: np.ndarray, dist_fn: Callable, centres: np.ndarray, radii: np.ndarray,
                       k: int, cutoff: float | None, chunk: int = 200_000) -> np.ndarray:
    """(K, K) minimum object distance between clusters (inf on the diagonal).

    With ``cutoff``, only pairs whose lower bound (centre distance minus both bounding radii) is
    below ``cutoff`` are evaluated exactly; other entries stay inf (or the exact value if a
    closer pair was found), which is enough to decide ``distance < cutoff``.
    """
    n = len(labels)
    out = np.full((k, k), np.inf)
    if n < 2:
        return out
    iu, ju = np.triu_indices(n, 1)
    cross = labels[iu] != labels[ju]
    iu, ju = iu[cross], ju[cross]
    if cutoff is not None:
        lower = np.linalg.norm(centres[iu] - centres[ju], axis=1) - radii[iu] - radii[ju]
        keep = lower < cutoff
        iu, ju = iu[keep], ju[keep]
    for s in range(0, len(iu), chunk):
        i, j = iu[s:s + chunk], ju[s:s + chunk]
        d = dist_fn(i, j)
        a, b = labels[i], labels[j]
        np.minimum.at(out, (a, b), d)
        np.minimum.at(out, (b, a), d)
    return out


def _connect(adjacency: np.ndarray, cluster_dist: Callable[[float | None], np.ndarray],
             start_cutoff: float) -> list[tuple[int, int]]:
    """Add bridge edges in place until the graph is connected; returns the bridges (a < b).

    ``cluster_dist(cutoff)`` gives cluster distances that are exact wherever they are below
    ``cutoff``; the cutoff doubles until the closest cross-component pair is provably found.
    """
    k = len(adjacency)
    comp = _components(adjacency)
    if k == 0 or comp.max() == 0:
        return []
    cutoff = max(start_cutoff, 1e-3)
    dist = cluster_dist(cutoff)
    bridges = []
    while comp.max() != comp.min():
        while True:
            masked = np.where(comp[:, None] != comp[None, :], dist, np.inf)
            # closest pair across components; argmin is row-major, so ties go to the lowest pair
            flat = int(np.argmin(masked))
            if cutoff is None or masked.flat[flat] < cutoff:
                break
            cutoff = cutoff * 2.0
            if not np.isfinite(masked.flat[flat]) and cutoff > 1e4:
                cutoff = None  # give up bounding: evaluate every pair
            dist = cluster_dist(cutoff)
        a, b = divmod(flat, k)
        a, b = min(a, b), max(a, b)
        adjacency[a, b] = adjacency[b, a] = True
        bridges.append((a, b))
        comp[comp == comp[b]] = comp[a]
    return bridges


def _components(adjacency: np.ndarray) -> np.ndarray:
    """(K,) component label per node, numbered from 0 by lowest node."""
    k = len(adjacency)
    comp = np.full(k, -1, dtype=np.int64)
    c = 0
    for start in range(k):
        if comp[start] >= 0:
            continue
        stack = [start]
        comp[start] = c
        while stack:
            u = stack.pop()
            for v in np.flatnonzero(adjacency[u] & (comp < 0)):
                comp[v] = c
                stack.append(int(v))
        c += 1
    return comp


def greedy_tour(centres: np.ndarray, adjacency: np.ndarray, entry: int) -> np.ndarray:
    """Nearest-neighbour tour from ``entry`` that prefers clusters adjacent to the current one.

    Args:
        centres: (K, 2) float cluster centres, metres.
        adjacency: (K, K) bool.
        entry: first cluster.

    Returns:
        (K,) int64 visiting order (ties go to the lowest index).
    """
    k = len(centres)
    visited = np.zeros(k, dtype=bool)
    order = [entry]
    visited[entry] = True
    dmat = np.linalg.norm(centres[:, None] - centres[None, :], axis=-1)
    for _ in range(k - 1):
        cur = order[-1]
        cand = adjacency[cur] & ~visited
        if not cand.any():
            cand = ~visited
        d = np.where(cand, dmat[cur], np.inf)
        nxt = int(np.argmin(d))  # ties: lowest index
        order.append(nxt)
        visited[nxt] = True
    return np.asarray(order, dtype=np.int64)


def two_opt_pass(order: np.ndarray, centres: np.ndarray, adjacency: np.ndarray) -> np.ndarray:
    """One first-improvement 2-opt pass over an open path (see the module docstring).

    Args:
        order: (K,) int visiting order; ``order[0]`` is kept first.
        centres: (K, 2) float cluster centres, metres.
        adjacency: (K, K) bool; a move is only taken when the result still satisfies
            :func:`respects_adjacency`.

    Returns:
        (K,) int64 new order, never longer than ``order``.
    """
    order = order.copy()
    k = len(order)
    if k < 3:
        return order
    dmat = np.linalg.norm(centres[:, None] - centres[None, :], axis=-1)
    pos = np.empty(k, dtype=np.int64)
    pos[order] = np.arange(k)
    for i in range(1, k - 1):
        j_from = i + 1
        while j_from < k:
            # deltas of every move (i, j), j >= j_from, vectorised over j
            js = np.arange(j_from, k)
            a, b, c = order[i - 1], order[i], order[js]
            delta = dmat[a, c] - dmat[a, b]
            has_next = js + 1 < k
            d = order[np.minimum(js + 1, k - 1)]
            delta = delta + np.where(has_next, dmat[b, d] - dmat[c, d], 0.0)
            accepted = False
            for j in js[delta < -TWO_OPT_TOLERANCE]:
                j = int(j)
                trial = order.copy()
                trial[i:j + 1] = order[i:j + 1][::-1]
                tpos = pos.copy()
                tpos[trial[i:j + 1]] = np.arange(i, j + 1)
                # only positions i..j+1 change their (previous, current, unvisited) situation
                if _violations(trial, tpos, adjacency, range(i, min(j + 2, k))) == 0:
                    order, pos = trial, tpos
                    j_from = j + 1
                    accepted = True
                    break
            if not accepted:
                break
    return order


def plan_sequence(scene: Scene, config: SequenceConfig | None = None) -> SequencePlan:
    """Cluster a room, build the cluster graph and choose the visiting order.

    Args:
        scene: any :class:`inc3d.graph.Scene` (synthetic or imported); may be empty.
        config: :class:`SequenceConfig`; defaults when None.

    Returns:
        the :class:`SequencePlan` (see the module docstring for every rule).
    """
    config = config or SequenceConfig()
    if not isinstance(config, SequenceConfig):
        raise TypeError(f"config must be a SequenceConfig, got {type(config).__name__}")
    objects = sorted(scene.objects, key=lambda o: o.id)
    n = len(objects)
    if n == 0:
        empty = np.zeros(0, dtype=np.int64)
        return SequencePlan([], np.zeros((0, 0), dtype=bool), [], -1, empty, empty.copy(),
                            np.zeros(2), np.zeros((0, 2)))
    dist_fn, centres, radii = _object_distance_fn(objects, config.adjacency_metric)
    labels = _cluster_objects(centres, config)
    k = int(labels.max()) + 1
    ids = np.array([o.id for o in objects], dtype=np.int64)
    clusters = [sorted(int(v) for v in ids[labels == c]) for c in range(k)]
    cluster_centres = np.stack([centres[labels == c].mean(axis=0) for c in range(k)])
    centroid = centres.mean(axis=0)

    near = _cluster_distances(labels, dist_fn, centres, radii, k, cutoff=config.adjacency_distance)
    adjacency = near < config.adjacency_distance
    np.fill_diagonal(adjacency, False)
    bridges = _connect(adjacency, lambda cut: _cluster_distances(labels, dist_fn, centres, radii, k, cutoff=cut),
                       start_cutoff=2.0 * config.adjacency_distance)

    far = np.linalg.norm(cluster_centres - centroid[None, :], axis=1)
    entry = int(np.argmax(far))  # ties: lowest index
    greedy = greedy_tour(cluster_centres, adjacency, entry)
    order = two_opt_pass(greedy, cluster_centres, adjacency) if config.two_opt else greedy.copy()
    return SequencePlan(clusters, adjacency, bridges, entry, order, greedy, centroid, cluster_centres)


def assign_relations(scene: Scene, plan: SequencePlan) -> tuple[list[list[Relation]], list[Relation]]:
    """Split a scene's relations into the steps that carry them, by the edge rule.

    A relation is kept when both ends lie in the same cluster or in two adjacent clusters; it is
    carried by the step that inserts the later of its two ends. Scene order is preserved.

    Returns:
        (per-step relation lists of length K, dropped relations).
    """
    step = plan.step_of_cluster()
    per_step: list[list[Relation]] = [[] for _ in range(plan.num_clusters)]
    dropped: list[Relation] = []
    for r in scene.relations:
        cs, co = plan.cluster_of(r.subject), plan.cluster_of(r.object)
        if cs == co or plan.adjacency[cs, co]:
            per_step[max(step[cs], step[co])].append(r)
        else:
            dropped.append(r)
    return per_step, dropped


def _copy_object(o: SceneObject) -> SceneObject:
    return replace(o, box=Box(o.box.centre.copy(), o.box.size.copy(), o.box.yaw),
                   shape_feature=None if o.shape_feature is None else o.shape_feature.copy())


def build_sequence(scene: Scene, config: SequenceConfig | None = None,
                   plan: SequencePlan | None = None) -> list[IncrementalUpdate]:
    """The incremental updates of a room: step k inserts cluster ``plan.order[k]``.

    Args:
        scene: the whole room.
        config: :class:`SequenceConfig` used to plan when ``plan`` is None.
        plan: a ready plan from :func:`plan_sequence` for this scene (skips re-planning).

    Returns:
        K :class:`IncrementalUpdate` (``step`` = 0..K-1); new objects are copies of the scene's,
        sorted by id; each relation appears at most once, in the step of its later end.
    """
    plan = plan if plan is not None else plan_sequence(scene, config)
    by_id = scene.object_by_id()
    missing = set(by_id) ^ set(plan._cluster_of)
    if missing:
        raise ValueError(f"scene {scene.scene_id}: the plan does not match the scene "
                         f"(object ids {sorted(missing)[:10]} are in one but not the other)")
    per_step, _ = assign_relations(scene, plan)
    updates = []
    for k, c in enumerate(plan.order):
        objs = [_copy_object(by_id[i]) for i in plan.clusters[int(c)]]
        updates.append(IncrementalUpdate(scene.scene_id, k, objs, per_step[k]))
    return updates


# ---------------------------------------------------------------------------------------------
# local indexing for models
# ---------------------------------------------------------------------------------------------

@dataclass
class StepIndex:
    """Local node indexing of the cumulative graph after one update.

    Nodes are numbered in insertion order: the old nodes (all earlier steps) take local indices
    ``0 .. n_old-1`` in the order they arrived, the new nodes of this step follow. So
    ``old_index = arange(n_old)`` and ``new_index = arange(n_old, n_old + n_new)``; they are given
    explicitly so that models need not rely on the convention.

    Attributes:
        step: the update's step.
        node_ids: (n,) int64, object id of each local index (n = n_old + n_new).
        old_index: (n_old,) int64 local indices of the nodes of earlier steps.
        new_index: (n_new,) int64 local indices of this step's new nodes.
        edge_index: (2, E) int64 local (subject, object) indices of all relations so far.
        predicates: (E,) int64 0-based predicate of each relation.
        new_edge: (E,) bool, True for the relations this update added.
    """

    step: int
    node_ids: np.ndarray
    old_index: np.ndarray
    new_index: np.ndarray
    edge_index: np.ndarray
    predicates: np.ndarray
    new_edge: np.ndarray


def local_indices(updates: Sequence[IncrementalUpdate]) -> list[StepIndex]:
    """Per-step local index remapping (old/new node index arrays and edges) of an update stream.

    Raises:
        ValueError: an update repeats an id seen before, or a relation names an object that has
            not arrived yet (naming the step).
    """
    ids: list[int] = []
    index: dict[int, int] = {}
    subj: list[int] = []
    obj: list[int] = []
    pred: list[int] = []
    out = []
    for u in updates:
        n_old = len(ids)
        for o in u.new_objects:
            if o.id in index:
                raise ValueError(f"update step {u.step}: object id {o.id} was already inserted")
            index[o.id] = len(ids)
            ids.append(o.id)
        e_old = len(pred)
        for r in u.new_relations:
            if r.subject not in index or r.object not in index:
                raise ValueError(f"update step {u.step}: relation {r.to_list()} names an object "
                                 f"that has not been inserted")
            subj.append(index[r.subject])
            obj.append(index[r.object])
            pred.append(r.predicate)
        new_edge = np.zeros(len(pred), dtype=bool)
        new_edge[e_old:] = True
        out.append(StepIndex(
            step=int(u.step),
            node_ids=np.asarray(ids, dtype=np.int64),
            old_index=np.arange(n_old, dtype=np.int64),
            new_index=np.arange(n_old, len(ids), dtype=np.int64),
            edge_index=np.array([subj, obj], dtype=np.int64).reshape(2, -1),
            predicates=np.asarray(pred, dtype=np.int64),
            new_edge=new_edge,
        ))
    return out
