"""How far are the robot's estimates from the truth, on perceived training/validation sequences?

The reference for the checkpoints' validation errors (``val_pos_cm`` / ``val_size_cm`` /
``val_ang_deg`` in ``{method}-{category}.log.csv``): the same per-node mean, over every node of every
update that stands for a true object (false nodes left out, as the trainer leaves them out of the
loss), of the robot's own box against its true object's box. Position and size: L2 in cm; yaw:
absolute wrapped difference in degrees (also its median, since a few objects are 90 or 180 deg off).

    python benchmarks/bench_perceived_inputs.py --data data/world_big --perceived data/world_big/perceived/rendered \
        --split val --rooms 100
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default="data/world_big")
    ap.add_argument("--perceived", default="data/world_big/perceived/rendered")
    ap.add_argument("--split", default="val")
    ap.add_argument("--rooms", type=int, default=100, help="first N rooms of each file (0: all)")
    ap.add_argument("--categories", default="bedroom,livingroom,diningroom")
    args = ap.parse_args(argv)
    print("| category | rooms | nodes | false nodes | E_pos cm | E_size cm | E_ang deg | median E_ang deg |")
    print("|---|---|---|---|---|---|---|---|")
    for c in args.categories.split(","):
        r = input_errors(args.data, args.perceived, c, args.split, args.rooms)
        print(f"| {c} | {r['rooms']} | {r['nodes']} | {r['false nodes']} | {r['E_pos cm']:.2f} | {r['E_size cm']:.2f} "
              f"| {r['E_ang deg']:.2f} | {r['median E_ang deg']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
