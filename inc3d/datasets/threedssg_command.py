"""``inc3d import-3dssg``: 3DSSG / 3RScan scene graphs -> SG-FRONT JSON (argv parsed only here).

The output directory is what ``inc3d train --data``, ``teleop-sim record --scenes`` and
``teleop-sim world-stats`` read (``relationships_{room_type}_{split}.json``,
``obj_boxes_{room_type}_{split}.json``).
"""

from __future__ import annotations

import sys
import warnings

from inc3d.datasets.threedssg import ThreeDSSGError, ThreeDSSGImportWarning, import_3dssg


def register(subparsers) -> None:
    p = subparsers.add_parser("import-3dssg", help="import 3DSSG scene graphs + 3RScan boxes as SG-FRONT JSON",
                              description=__doc__.splitlines()[0])
    p.add_argument("--relationships", required=True, help="3DSSG relationships.json")
    p.add_argument("--objects", required=True, help="3DSSG objects.json")
    p.add_argument("--scans", required=True, help="3RScan directory: SCANS/<scan id>/semseg.v2.json")
    p.add_argument("--out", required=True, help="output directory (SG-FRONT layout)")
    p.add_argument("--room-type", default="all",
                   help="the files' {type} and the scenes' room type (bedroom, livingroom, diningroom, library; "
                        "default all: room type unknown)")
    p.add_argument("--split", default="test", help="the files' {split} (train, val, test; default test)")
    p.add_argument("--scan", action="append", default=None, help="only this scan id (repeatable)")
    p.add_argument("--max-tilt-deg", type=float, default=10.0, help="count boxes tilted more than this")
    p.set_defaults(func=main)


def main(args) -> int:
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ThreeDSSGImportWarning)  # printed below, once
            (rel, box), report = import_3dssg(args.relationships, args.objects, args.scans, args.out,
                                              args.room_type, args.split, args.scan, args.max_tilt_deg)
    except (ThreeDSSGError, ValueError, OSError) as e:
        print(f"inc3d import-3dssg: error: {e}", file=sys.stderr)
        return 2
    print(report.summary())
    print(f"wrote {rel} and {box}")
    return 0
