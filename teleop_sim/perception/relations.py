"""Relations by the world's rules, applied causally to what the robot has emitted.

At each update the rules of :func:`teleop_sim.world.relations.derive_relations` run on the
estimates of every node emitted so far (this update's included), and the edges with at least
one end among this update's nodes are sent. An edge is therefore decided when its later end is
emitted, from the estimates of that time, and never revised: an edge between two old nodes that
the rules would only find later (the world's rules are not pairwise: an object's neighbours are
its k nearest) is not sent, and one that later estimates would drop is not retracted. This is
the oracle robot's ``relation_scope="seen"`` without the cluster filter (the rendered robot has
no clusters of its own).

The rules use ``same style as`` / ``same material as`` from the assets' style and material,
which the robot is assumed to recognise from the colour image: each node carries the asset id of
the object most of its pixels came from for this purpose only (stripped from the sent update
unless ``RobotConfig.send_asset_ids``).
"""

from __future__ import annotations

from inc3d.graph import Relation, SceneObject


def causal_relations(emitted: list[SceneObject], new_ids: set[int], assets=None,
                     relation_config=None) -> list[Relation]:
    """The rule edges over ``emitted`` with an end in ``new_ids``, sorted."""
    from teleop_sim.world.relations import derive_relations

    if not new_ids:
        return []
    rels = derive_relations(emitted, assets, relation_config)
    return [r for r in rels if r.subject in new_ids or r.object in new_ids]
