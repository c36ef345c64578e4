"""Benchmark of the recording path, and trace-driven delays (not a test).

    python benchmarks/bench_record.py                 # everything, a few seconds of data each
    python benchmarks/bench_record.py --only delays   # just the LTE delay table

    python benchmarks/bench_record.py --only streaming --repeats 8   # just the recording-path figure

Sections (each prints updates/s of wall time *and* per CPU second of this process, and the load
average: on a shared machine the CPU-time rate is the steadier number):

1. ``streaming`` -- **the recording-path figure** (issue 3: >= 20,000 updates/s of wall time):
   the per-update path on its own. The robot's updates are prepared first (planning,
   perception, relation rules: reported separately, not timed), then timed: encoding every
   update and the ground truth, the link model, and writing the log file (open, all messages,
   close with fsync and atomic rename). Run on one *building*: ``--building`` generated rooms
   tiled on a grid and toured room after room (each room's own sequence plan), so that one
   session has hundreds of updates (stress mode, 30 Hz) and per-file costs are amortised as in a
   long teleoperation session.
2. ``sessions``: whole sessions of ordinary generated living rooms, ``record_session`` end to
   end (robot planning, perception, relation rules, link, comparison streams, log writing), with
   and without comparison streams. These rooms have ~5 updates each, so this rate is dominated
   by per-session work (the sequence planner and the relation rules of the world), not by
   per-update work: it is the throughput of ``teleop-sim record`` on small rooms, not the
   recording path.
3. ``delays``: delay of one 2 KB update and of one raw RGB-D frame (1,536,000 bytes) on an empty
   link, for mahimahi uplink traces, over ``--samples`` send times spread uniformly over the
   trace period (no base delay: the link part only). p50 and p95 in ms.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from inc3d.graph import Box, Relation, Scene, SceneObject  # noqa: E402
from teleop_sim.link import LinkConfig, make_link  # noqa: E402
from teleop_sim.record import SessionConfig, prepare_session, record_session  # noqa: E402
from teleop_sim.robot import RobotConfig  # noqa: E402


RECORDING_PATH_NOTE = """\
  The recording-path figure (issue 3: >= 20,000 updates/s of wall time) is (1): the work the
  recorder does per update (encode, link, write the log), measured on one long session so that
  per-file costs are amortised as in a real teleoperation session. (2) divides the same work
  plus once-per-session robot planning and relation rules by rooms of ~5 updates each, so it
  measures per-session cost, not the per-update path. On a shared machine, CPU-time rates are
  the steadier figure; wall-time rates drop with the load average."""


def tile_plan(rooms: list[Scene], building: Scene):
    """The robot's tour of a tiled building: each room's own plan, room after room (the last
    cluster of a room is made adjacent to the entry of the next)."""
    from inc3d.datasets.sequences import SequencePlan, plan_sequence

    clusters, orders, centres, blocks = [], [], [], []
    nid = 0
    for room in rooms:
        plan = plan_sequence(room)
        idmap = {o.id: nid + i for i, o in enumerate(room.objects)}
        nid += len(room.objects)
        base = len(clusters)
        clusters += [sorted(idmap[i] for i in c) for c in plan.clusters]
        orders.append(np.asarray(plan.order) + base)
        blocks.append(plan.adjacency)
    k = len(clusters)
    adjacency = np.zeros((k, k), dtype=bool)
    base = 0
    for b in blocks:
        adjacency[base:base + len(b), base:base + len(b)] = b
        base += len(b)
    order = np.concatenate(orders)
    bridges = []
    for a, b in zip(orders[:-1], orders[1:]):
        i, j = int(a[-1]), int(b[0])
        adjacency[i, j] = adjacency[j, i] = True
        bridges.append((min(i, j), max(i, j)))
    by_id = building.object_by_id()
    centres = np.array([np.mean([by_id[i].box.centre[:2] for i in c], axis=0) for c in clusters])
    allc = np.array([o.box.centre[:2] for o in building.objects])
    return SequencePlan(clusters, adjacency, bridges, int(order[0]), order, order.copy(), allc.mean(axis=0), centres)


def tile_rooms(rooms: list[Scene], gap: float = 3.0) -> Scene:
    """One scene with the rooms laid out on a square grid, ``gap`` metres apart (ids renumbered)."""
    cols = int(np.ceil(np.sqrt(len(rooms))))
    w = max(r.floor[2] - r.floor[0] for r in rooms) + gap
    h = max(r.floor[3] - r.floor[1] for r in rooms) + gap
    objects, relations, nid = [], [], 0
    for j, room in enumerate(rooms):
        off = np.array([(j % cols) * w - room.floor[0], (j // cols) * h - room.floor[1], 0.0])
        idmap = {}
        for o in room.objects:
            idmap[o.id] = nid
            objects.append(SceneObject(nid, o.cls, Box(o.box.centre + off, o.box.size, o.box.yaw), o.shape_feature,
                                       o.asset_id))
            nid += 1
        relations += [Relation(idmap[r.subject], r.predicate, idmap[r.object]) for r in room.relations]
    floor = [0.0, 0.0, cols * w, int(np.ceil(len(rooms) / cols)) * h]
    return Scene(f"building-{len(rooms)}", rooms[0].room_type, objects, relations, floor)


def _load() -> str:
    import os

    if not hasattr(os, "getloadavg"):
        return "load average n/a"
    return f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs"


def _timed(fn):
    """(result, wall seconds, CPU seconds of this process) of ``fn()``."""
    t0, c0 = time.perf_counter(), time.process_time()
    res = fn()
    return res, time.perf_counter() - t0, time.process_time() - c0


def bench_sessions(rooms, assets, link: LinkConfig, out: Path, repeats: int) -> dict:
    """Whole sessions, one per room, ``record_session`` end to end (planning included)."""
    record_session(rooms[0], out / "warmup.mcap", SessionConfig(link=link, perception_mode="oracle"), 0, assets)  # imports, trace load
    best = {}
    for label, streams in (("without streams", ()), ("with 3 comparison streams", None)):
        cfg = SessionConfig(link=link, perception_mode="oracle") if streams is None else \
            SessionConfig(link=link, perception_mode="oracle", streams=streams)
        for k in range(repeats):
            n, dt, dc = _timed(lambda: sum(record_session(r, out / f"{r.scene_id}.mcap", cfg, i, assets).updates_sent
                                           for i, r in enumerate(rooms)))
            print(f"  sessions {label}, run {k + 1}: {len(rooms)} sessions, {n} updates in {dt:.3f} s wall "
                  f"({dc:.3f} s CPU) = {n / dt:,.0f} updates/s of wall time, {n / max(dc, 1e-9):,.0f} per CPU second "
                  f"({len(rooms) / dt:.1f} sessions/s)")
            w, c = best.get(label, (0.0, 0.0))
            best[label] = (max(w, n / dt), max(c, n / max(dc, 1e-9)))
    for label, (w, c) in best.items():
        print(f"  (2) whole sessions {label}: best {w:,.0f} updates/s of wall time, {c:,.0f} per CPU second; {_load()}")
    return best


def bench_streaming(rooms, assets, link: LinkConfig, out: Path, repeats: int) -> tuple[float, float]:
    building = tile_rooms(rooms)
    # the rooms' own relations (what the rules give at zero noise): the world's rules on ~1000
    # objects at once take minutes; their per-room cost is in section 1
    cfg = SessionConfig(link=link, perception_mode="oracle", streams=(), robot=RobotConfig(stress_rate_hz=30.0, relation_scope="ground_truth"))
    t0 = time.perf_counter()
    plan = tile_plan(rooms, building)
    sent = prepare_session(building, cfg, 0, assets, plan=plan)
    t_prep = time.perf_counter() - t0
    print(f"  building of {len(rooms)} rooms: {len(building)} objects, {len(sent)} updates; robot preparation "
          f"(per-room planning + perception, not timed below) {t_prep:.2f} s")
    record_session(building, out / "building.mcap", cfg, 0, assets, plan=plan, sent=sent)  # warm-up
    walls, cpus = [], []
    for k in range(repeats):
        res, dt, dc = _timed(lambda: record_session(building, out / "building.mcap", cfg, 0, assets, plan=plan,
                                                    sent=sent))
        walls.append(res.updates_sent / dt)
        cpus.append(res.updates_sent / max(dc, 1e-9))
        print(f"  streaming path run {k + 1}: {res.updates_sent} updates ({res.payload_bytes:,} bytes) "
              f"encoded, linked and written in {dt * 1e3:.1f} ms wall ({dc * 1e3:.1f} ms CPU) = "
              f"{walls[-1]:,.0f} updates/s of wall time, {cpus[-1]:,.0f} per CPU second")
    print(f"  (1) per-update recording path: best {max(walls):,.0f} updates/s of wall time (median "
          f"{float(np.median(walls)):,.0f}), best {max(cpus):,.0f} per CPU second (median "
          f"{float(np.median(cpus)):,.0f}); target >= 20,000 of wall time; {_load()}")
    return max(walls), max(cpus)


def bench_delays(traces: list[str], samples: int) -> None:
    print(f"  {'trace':<18}{'mean Mbit/s':>12}{'2 KB p50':>10}{'p95':>9}{'raw frame p50':>15}{'p95':>10}   (ms)")
    for name in traces:
        link = make_link("trace", trace=name)
        tr = link.server.trace
        period_ns = tr.period_ms * 1_000_000
        send = np.sort(np.random.default_rng(0).integers(0, period_ns, samples))
        row = []
        for size in (2048, 1_536_000):
            d = np.array([link.transmit([t], [size]).delay_ns[0] for t in send]) / 1e6
            row += [np.percentile(d, 50), np.percentile(d, 95)]
        print(f"  {name:<18}{tr.mean_rate_bps / 1e6:>12.2f}{row[0]:>10.1f}{row[1]:>9.1f}{row[2]:>15.1f}{row[3]:>10.1f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", choices=("sessions", "streaming", "delays"), default=None)
    p.add_argument("--rooms", type=int, default=20, help="generated living rooms for the session benchmark")
    p.add_argument("--building", type=int, default=100, help="rooms tiled into the streaming-path building")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--trace", default="verizon-lte-up", help="link of sections 1-2 (a trace-driven link)")
    p.add_argument("--traces", default="verizon-lte-up,tmobile-lte-up,att-lte-up,tmobile-umts-up")
    p.add_argument("--samples", type=int, default=400, help="send times per trace in the delay table")
    args = p.parse_args(argv)
    link = LinkConfig(model="trace", trace=args.trace, delay_ms=20.0)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        if args.only in (None, "sessions", "streaming"):
            from teleop_sim.world.asset_library import build_asset_database
            from teleop_sim.world.rooms import generate_split

            assets = build_asset_database(0)
            n = max(args.rooms, args.building)
            rooms = generate_split("livingroom", "test", n, 0, assets)
            if args.only in (None, "streaming"):
                print(f"1. per-update recording path, one long session (link: trace {args.trace} + 20 ms):")
                bench_streaming(rooms[: args.building], assets, link, out, args.repeats)
            if args.only in (None, "sessions"):
                print(f"2. whole sessions of ordinary rooms, planning included (link: trace {args.trace} + 20 ms):")
                bench_sessions(rooms[: args.rooms], assets, link, out, max(1, args.repeats // 2))
            if args.only in (None, "streaming"):
                print(RECORDING_PATH_NOTE)
        if args.only in (None, "delays"):
            print(f"3. delays on an empty link, {args.samples} send times spread over each trace:")
            bench_delays([t for t in args.traces.split(",") if t], args.samples)
    return 0


if __name__ == "__main__":
    sys.exit(main())
