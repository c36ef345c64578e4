"""Benchmark of the rendered robot (issue 9; not a test).

    python benchmarks/bench_perception.py                      # 8 test rooms per category
    python benchmarks/bench_perception.py --rooms 20 --quality # plus the estimate errors

Prints, on one CPU core (the process pins itself to one core where the OS allows it; times are
this process's CPU seconds, the steady figure on a shared machine, with wall seconds and the
load average beside them):

1. frames rendered per second at the estimation resolution (depth + instance, Embree), over
   the frames of real walks through generated rooms;
2. seconds per typical session (``perceive_session`` with the default config, streams
   included) per category, median and p90, and the same without stream measurement (what
   recording the training rooms needs: updates only);
3. with ``--quality``: the emitted nodes' centre, size and yaw errors by visible-fraction bin,
   the misclassification rate, missed objects and false nodes.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rooms", type=int, default=8, help="test rooms per category")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--categories", default="bedroom,livingroom,diningroom")
    ap.add_argument("--quality", action="store_true", help="also print estimate errors against the truth")
    args = ap.parse_args(argv)
    if hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        except OSError:
            pass
    from inc3d.metrics import angle_error_deg
    from teleop_sim.perception import PerceptionConfig, perceive_session
    from teleop_sim.perception.camera import Intrinsics, camera_pose, sensor
    from teleop_sim.perception.geometry import build_room_geometry
    from teleop_sim.perception.render import DepthModel, EmbreeRenderer
    from teleop_sim.perception.trajectory import build_trajectory, plan_stops
    from teleop_sim.perception.geometry import resolve_walls
    from teleop_sim.world.asset_library import build_asset_database
    from teleop_sim.world.rooms import generate_split
    from inc3d.datasets.sequences import plan_sequence

    db = build_asset_database()
    cfg = PerceptionConfig()
    no_streams = PerceptionConfig(stream_keyframe_interval_s=0.0)
    print(f"load average {os.getloadavg()[0]:.2f}; config: {cfg.estimation_width}x{cfg.estimation_height} at "
          f"{cfg.frame_rate_hz} Hz, stream keyframes every {cfg.stream_keyframe_interval_s} s at "
          f"{cfg.stream_width}x{cfg.stream_height}")
    spec = sensor(cfg.sensor)
    intr = Intrinsics.from_fov(cfg.estimation_width, cfg.estimation_height, spec.hfov_deg, spec.vfov_deg)
    rows = []
    errs = []
    for cat in args.categories.split(","):
        rooms = generate_split(cat, "test", args.rooms, args.seed, db)
        # 1. rendering alone, over the frames of each room's walk
        n_frames, cpu_render = 0, 0.0
        for scene in rooms:
            plan = plan_sequence(scene)
            rect, _, _ = resolve_walls(scene, cfg.walls, cfg.wall_margin_m)
            vps, stop_cluster = plan_stops(scene, plan, rect, cfg.standoff_m, cfg.wall_clearance_m,
                                           cfg.object_clearance_m, cfg.camera_height_m, cfg.far_side_min_radius_m,
                                           cfg.far_side_min_separation_deg, cfg.far_side_min_objects)
            traj = build_trajectory(vps, plan.cluster_centres[stop_cluster], 0.5, cfg.turn_rate_dps,
                                    cfg.pan_half_angle_deg, cfg.frame_rate_hz)
            r = EmbreeRenderer(build_room_geometry(scene, db, vps[0]))
            model = DepthModel(*cfg.ranges())
            rng = np.random.default_rng(0)
            poses = [camera_pose(p, cfg.camera_height_m, math.radians(cfg.camera_tilt_down_deg)) for p in traj.poses]
            t0 = time.process_time()
            for rot, pos in poses:
                r.render(rot, pos, intr, model, rng)
            cpu_render += time.process_time() - t0
            n_frames += len(poses)
        # 2. whole sessions
        cpu, wall, cpu_ns, n_upd = [], [], [], []
        for i, scene in enumerate(rooms):
            t0, w0 = time.process_time(), time.perf_counter()
            s = perceive_session(scene, db, cfg, seed=i)
            cpu.append(time.process_time() - t0)
            wall.append(time.perf_counter() - w0)
            t0 = time.process_time()
            perceive_session(scene, db, no_streams, seed=i)
            cpu_ns.append(time.process_time() - t0)
            n_upd.append(len(s.updates))
            if args.quality:
                truth = scene.object_by_id()
                for u in s.updates:
                    for o in u.update.new_objects:
                        d = s.diagnostics[o.id]
                        if d.true_id is None:
                            errs.append((cat, None, d.visible_fraction, 0, 0, 0, False))
                            continue
                        g = truth[d.true_id].box
                        errs.append((cat, d.true_id, d.visible_fraction, np.linalg.norm(o.box.centre - g.centre) * 100,
                                     np.linalg.norm(o.box.size - g.size) * 100,
                                     float(angle_error_deg(o.box.yaw, g.yaw)[0]), d.est_class != d.true_class))
                errs.append((cat, "objects", len(scene.objects), len({d.true_id for d in s.diagnostics} - {None}),
                             len(s.frames), s.counters["frames_skipped_inside_object"], False))
        rows.append((cat, n_frames / cpu_render, np.median(cpu), np.percentile(cpu, 90), np.median(wall),
                     np.median(cpu_ns), np.mean(n_upd), len(rooms)))
    print(f"{'category':<11} {'frames/s':>9} {'s/session':>10} {'p90':>6} {'wall':>6} {'no streams':>11} "
          f"{'updates':>8}")
    for cat, fps, med, p90, w, ns, nu, n in rows:
        print(f"{cat:<11} {fps:>9.0f} {med:>10.3f} {p90:>6.3f} {w:>6.3f} {ns:>11.3f} {nu:>8.1f}   ({n} rooms)")
    if args.quality:
        nodes = [e for e in errs if e[1] != "objects"]
        objs = [e for e in errs if e[1] == "objects"]
        true_nodes = [e for e in nodes if e[1] is not None]
        n_obj = sum(e[2] for e in objs)
        found = sum(e[3] for e in objs)
        print(f"\nnodes {len(nodes)}, objects {n_obj}; missed {n_obj - found} ({(n_obj - found) / n_obj:.1%}), "
              f"false nodes {len(nodes) - len(true_nodes)}, misclassified "
              f"{sum(e[6] for e in true_nodes)} ({np.mean([e[6] for e in true_nodes]):.1%} of true nodes), "
              f"frames skipped (camera inside an object) {sum(e[5] for e in objs)} of {sum(e[4] for e in objs)}")
        print(f"{'visible fraction':<17} {'nodes':>6} {'centre cm':>10} {'size cm':>8} {'yaw deg':>8} "
              f"{'yaw<10':>7} (medians)")
        for lo, hi in ((0, 0.1), (0.1, 0.2), (0.2, 0.35), (0.35, 0.5), (0.5, 1.01)):
            b = [e for e in true_nodes if lo <= e[2] < hi]
            if not b:
                continue
            a = np.array([e[3:6] for e in b])
            print(f"[{lo:.2f}, {min(hi, 1):.2f}){'':<5} {len(b):>6} {np.median(a[:, 0]):>10.1f} {np.median(a[:, 1]):>8.1f} "
                  f"{np.median(a[:, 2]):>8.1f} {np.mean(a[:, 2] < 10):>7.0%}")
        a = np.array([e[3:6] for e in true_nodes])
        print(f"{'all':<17} {len(true_nodes):>6} {np.median(a[:, 0]):>10.1f} {np.median(a[:, 1]):>8.1f} "
              f"{np.median(a[:, 2]):>8.1f} {np.mean(a[:, 2] < 10):>7.0%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
