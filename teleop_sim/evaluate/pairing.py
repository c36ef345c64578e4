"""Pairing the robot's nodes with the true objects they came from.

A rendered robot numbers its nodes itself, so a node id says nothing about the true object. The
simulator knows where each node came from and writes it on the diagnostics channel
(``/perception/nodes``, ``true_id``), which the operator side never sees; the evaluator pairs
through that channel only, never through the updates.

Rule (:func:`pair_nodes`), over the diagnostics in emission order (emission time, then node id):

- a node whose ``true_id`` is a ground-truth object not matched yet is **matched** to it;
- a node whose ``true_id`` is null, or is not an object of the ground truth, is a **false node**
  (false positive);
- a node whose ``true_id`` is already matched to an earlier node is a **duplicate**: the first
  node emitted for an object is the one scored (it is what the operator got first), later ones
  count as false nodes too (``n_false_nodes`` = false positives + duplicates);
- a ground-truth object no node is matched to is **missed**: it follows the missing-object rule
  of the shape metrics (one point at its GT centre for CD, F-score 0) and has no layout error.

An oracle log (no diagnostics) keeps the identity pairing: node id = true object id
(:meth:`NodePairing.identity`), nothing false, nothing missed by perception.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable


@dataclass
class NodePairing:
    """Robot node id -> true object id, and what did not pair.

    Attributes:
        node_to_truth: matched node id -> ground-truth object id (one node per object).
        false_positives: node ids that came from no true object (sorted).
        duplicates: node ids of an already matched true object (sorted).
        missed: ground-truth ids no node was matched to (sorted).
        identity: True for an oracle session (no diagnostics): every node id is its true id.
    """

    node_to_truth: dict[int, int] = field(default_factory=dict)
    false_positives: list[int] = field(default_factory=list)
    duplicates: list[int] = field(default_factory=list)
    missed: list[int] = field(default_factory=list)
    identity: bool = False

    @classmethod
    def for_identity(cls, gt_ids: Iterable[int]) -> "NodePairing":
        ids = sorted(int(i) for i in gt_ids)
        return cls({i: i for i in ids}, identity=True)

    @property
    def truth_to_node(self) -> dict[int, int]:
        return {t: n for n, t in self.node_to_truth.items()}

    @property
    def false_nodes(self) -> list[int]:
        """False positives and duplicates together (sorted)."""
        return sorted(self.false_positives + self.duplicates)

    def truth_of(self, node_id: int) -> int | None:
        """The true object a node is paired with, or None (false node, or unknown to the diagnostics)."""
        return self.node_to_truth.get(int(node_id))

    def counts(self) -> dict[str, int]:
        return {"n_nodes_matched": len(self.node_to_truth), "n_false_positive": len(self.false_positives),
                "n_duplicate": len(self.duplicates), "n_false_nodes": len(self.false_nodes),
                "n_missed_perception": len(self.missed)}


def pair_nodes(diagnostics: list[dict], gt_ids: Iterable[int]) -> NodePairing:
    """Pair emitted nodes with true objects by the rule of the module docstring.

    Args:
        diagnostics: ``teleop_sim.NodeDiagnostic`` dicts (``node_id``, ``true_id``, ``emit_time_ns``).
        gt_ids: the ground truth's object ids.

    Raises:
        ValueError: two diagnostics name the same node id (the robot's ids are unique).
    """
    gt = {int(i) for i in gt_ids}
    seen_nodes: set[int] = set()
    out = NodePairing()
    taken: set[int] = set()
    for d in sorted(diagnostics, key=lambda d: (int(d.get("emit_time_ns", 0)), int(d["node_id"]))):
        node = int(d["node_id"])
        if node in seen_nodes:
            raise ValueError(f"node id {node} has two diagnostics; a robot's node ids must be unique")
        seen_nodes.add(node)
        t = d.get("true_id")
        if t is None or int(t) not in gt:
            out.false_positives.append(node)
        elif int(t) in taken:
            out.duplicates.append(node)
        else:
            taken.add(int(t))
            out.node_to_truth[node] = int(t)
    out.false_positives.sort()
    out.duplicates.sort()
    out.missed = sorted(gt - taken)
    return out
