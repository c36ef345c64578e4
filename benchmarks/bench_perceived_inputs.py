"""How far are the robot's estimates from the truth, on perceived training/validation sequences?

The reference for the checkpoints' validation errors (``val_pos_cm`` / ``val_size_cm`` /
``val_ang_deg`` in ``{method}-{category}.log.csv``): the same per-node mean, over every node of every
update that stands for a true object (false nodes left out, as the trainer leaves them out of the
loss), of the robot's own box against its true object's box. Position and size: L2 in cm; yaw:
absolute wrapped difference in degrees (also its median, since a few objects are 90 or 180 deg off).

    python benchmarks/bench_perceived_inputs.py --data data/world_big --perceived data/world_big/perceived/rendered \
        --split val --rooms 100

``--siblings`` instead: for the pairs of identical siblings (same class and asset in the truth),
how often the robot sent both, in the same update, and joined by an edge (and by which predicates):
what relation pooling can see of them (docs/model.md, "Does the network use the graph?").
"""

from __future__ import annotations

import argparse

import numpy as np


def input_errors(data: str, perceived: str, category: str, split: str, rooms: int) -> dict:
    from inc3d.assets import AssetDatabase
    from inc3d.datasets.perceived import read_perceived, training_pairs
    from inc3d.datasets.sgfront import load_split

    assets = AssetDatabase.load(f"{data}/assets")
    sp = read_perceived(perceived, category, split)
    chosen = sp.rooms[:rooms] if rooms else sp.rooms
    pairs, problems = training_pairs(chosen, load_split(data, category, split, assets))
    pos, size, ang, false_nodes = [], [], [], 0
    for pair in pairs.values():
        for u, t in zip(pair.inputs, pair.targets):
            for o, g in zip(u.new_objects, t.new_objects):
                if o.id in pair.ignore_ids:
                    false_nodes += 1
                    continue
                a, b = o.box.as_array(), g.box.as_array()
                pos.append(np.linalg.norm(a[:3] - b[:3]))
                size.append(np.linalg.norm(a[3:6] - b[3:6]))
                ang.append(abs(np.angle(np.exp(1j * (a[6] - b[6])))))
    ang_deg = np.degrees(ang)
    return {"category": category, "rooms": len(pairs), "nodes": len(pos), "false nodes": false_nodes,
            "E_pos cm": 100 * float(np.mean(pos)), "E_size cm": 100 * float(np.mean(size)),
            "E_ang deg": float(np.mean(ang_deg)), "median E_ang deg": float(np.median(ang_deg)),
            "problems": len(problems) + len(sp.problems)}


def sibling_pairs(data: str, perceived: str, category: str, split: str, rooms: int) -> dict:
    import collections
    import itertools

    from inc3d.assets import AssetDatabase
    from inc3d.datasets.perceived import read_perceived
    from inc3d.datasets.sgfront import load_split
    from inc3d.vocab import DEFAULT_VOCABULARY

    assets = AssetDatabase.load(f"{data}/assets")
    truth = {s.scene_id: s for s in load_split(data, category, split, assets)}
    sp = read_perceived(perceived, category, split)
    n = sent = same = joined = 0
    preds: collections.Counter = collections.Counter()
    for room in (sp.rooms[:rooms] if rooms else sp.rooms):
        groups = collections.defaultdict(list)
        for o in truth[room.scene_id].objects:
            groups[(o.cls, o.asset_id)].append(o.id)
        node_of, step_of = {}, {}
        for k, (u, tids) in enumerate(zip(room.updates, room.true_ids)):
            for o, t in zip(u.new_objects, tids):
                if t is not None and t not in node_of:
                    node_of[t], step_of[t] = o.id, k
        rel = collections.defaultdict(set)
        for u in room.updates:
            for r in u.new_relations:
                rel[frozenset((r.subject, r.object))].add(r.predicate)
        for ids in groups.values():
            for a, b in itertools.combinations(ids, 2):
                n += 1
                if a in node_of and b in node_of:
                    sent += 1
                    same += step_of[a] == step_of[b]
                    ps = rel.get(frozenset((node_of[a], node_of[b])))
                    joined += bool(ps)
                    preds.update(DEFAULT_VOCABULARY.predicates[p] for p in ps or ())
    return {"category": category, "pairs": n, "both sent": sent, "same update": same / max(sent, 1),
            "joined by an edge": joined / max(sent, 1), "predicates": preds.most_common(4)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="data/world_big")
    ap.add_argument("--perceived", default="data/world_big/perceived/rendered")
    ap.add_argument("--split", default="val")
    ap.add_argument("--rooms", type=int, default=100, help="first N rooms of each file (0: all)")
    ap.add_argument("--categories", default="bedroom,livingroom,diningroom")
    ap.add_argument("--siblings", action="store_true", help="identical-sibling pairs: sent together, joined by an edge")
    args = ap.parse_args(argv)
    if args.siblings:
        print("| category | pairs | both sent | same update | joined by an edge | predicates (pairs) |")
        print("|---|---|---|---|---|---|")
        for c in args.categories.split(","):
            r = sibling_pairs(args.data, args.perceived, c, args.split, args.rooms)
            top = ", ".join(f"{p} {k}" for p, k in r["predicates"])
            print(f"| {c} | {r['pairs']} | {r['both sent']} | {r['same update']:.2f} | {r['joined by an edge']:.2f} | {top} |")
        return 0
    print("| category | rooms | nodes | false nodes | E_pos cm | E_size cm | E_ang deg | median E_ang deg |")
    print("|---|---|---|---|---|---|---|---|")
    for c in args.categories.split(","):
        r = input_errors(args.data, args.perceived, c, args.split, args.rooms)
        print(f"| {c} | {r['rooms']} | {r['nodes']} | {r['false nodes']} | {r['E_pos cm']:.2f} | {r['E_size cm']:.2f} "
              f"| {r['E_ang deg']:.2f} | {r['median E_ang deg']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
