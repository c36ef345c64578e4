#!/usr/bin/env python
"""Hand-made mutation audit of the project's critical paths (a dev tool, not part of the suite).

Each mutation is a realistic bug written as a text substitution in one source file: an
off-by-one, ``<`` for ``<=``, a wrong axis or slice, mean for sum, indexing by position instead of
id, swapped subject/object, a dropped ``abs``, a wrong unit, a wrong sign in a frame conversion,
floor for ceil, a wrong sort key. For every mutation the tool patches the file, runs the area's
tests with ``pytest -x -q`` (in a subprocess, with ``PYTHONPATH`` = the repository root, so the
patched source is the one imported), restores the file byte for byte, and records whether a test
failed (*killed*) or all passed (*survived*). A mutation whose text is no longer in the file (the
code was refactored) is reported as ``n/a`` and not counted (re-target it at the same bug in the
new code); one that does not compile is a bug of
this list and stops the run.

Usage (from the repository root)::

    python tools/mutation_audit.py                 # every module
    python tools/mutation_audit.py metrics noise   # some areas (see AREAS)
    python tools/mutation_audit.py --list          # print the mutations only
    python tools/mutation_audit.py --only-existing # run the tests without tests/test_exact_*.py
    python tools/mutation_audit.py --round1        # only the first-round list (86 mutations)
    python tools/mutation_audit.py --round2        # only the 18 added with the later rounds of tests

It prints one line per mutation and then ``killed/total`` per module. The source files are
restored even on Ctrl-C; ``git diff`` after a run should be empty.
"""

from __future__ import annotations

import argparse
import os
import py_compile
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    """One realistic bug: replace the ``occurrence``-th (1-based) ``old`` by ``new`` in ``path``."""

    path: str
    old: str
    new: str
    what: str
    occurrence: int = 1


#: area -> (existing test files, this audit's exact test files) that guard it.
AREAS: dict[str, tuple[list[str], list[str]]] = {
    "metrics": (["tests/test_metrics.py"], ["tests/test_exact_metrics.py"]),
    "noise": (["tests/test_noise.py"], ["tests/test_exact_noise.py"]),
    "link": (["tests/test_link.py"], ["tests/test_exact_link.py"]),
    "log": (["tests/test_log.py"], ["tests/test_exact_log.py"]),
    "playback": (["tests/test_evaluate.py"], ["tests/test_exact_playback.py"]),
    "nn": (["tests/test_nn.py"], ["tests/test_exact_nn.py"]),
    "sgfront": (["tests/test_sgfront.py"], ["tests/test_exact_sgfront.py"]),
    "sequences": (["tests/test_sequences.py"], ["tests/test_exact_sequences.py"]),
}

M = Mutation
MET, NOI = "inc3d/metrics.py", "inc3d/noise.py"
LNK, LOS, SRV, TRC = ("teleop_sim/link/links.py", "teleop_sim/link/loss.py", "teleop_sim/link/servers.py",
                      "teleop_sim/link/traces.py")
RDR, SCN, PLB = "teleop_sim/log/reader.py", "teleop_sim/log/scan.py", "teleop_sim/evaluate/playback.py"
GCN, ENC, DEC = "inc3d/nn/triplet_gcn.py", "inc3d/nn/encoder.py", "inc3d/nn/decoders.py"
SGF, SEQ = "inc3d/datasets/sgfront.py", "inc3d/datasets/sequences.py"

MUTATIONS: dict[str, list[Mutation]] = {
    "metrics": [
        M(MET, "return np.linalg.norm(p - g, axis=1) * 100.0", "return np.linalg.norm(p - g, axis=1) * 10.0",
          "E_pos in mm*10 (wrong unit factor)"),
        M(MET, "return np.linalg.norm(p - g, axis=1) * 100.0", "return np.abs(p - g).sum(axis=1) * 100.0",
          "E_size L1 instead of L2", occurrence=2),
        M(MET, "d = np.mod(p - g + math.pi, 2 * math.pi) - math.pi", "d = np.mod(p - g, 2 * math.pi)",
          "E_ang not wrapped to [-pi, pi)"),
        M(MET, "return np.degrees(np.abs(d))", "return np.degrees(d)", "E_ang dropped abs"),
        M(MET, "position_error_cm(p[:, :3], g[:, :3]), size_error_cm(p[:, 3:6], g[:, 3:6])",
          "position_error_cm(p[:, :3], g[:, :3]), size_error_cm(p[:, 3:6], g[:, 2:5])", "size slice off by one"),
        M(MET, "precision = float(np.mean(nearest_distances(p, q) < t))",
          "precision = float(np.mean(nearest_distances(p, q) <= t))", "f_score: boundary d == t counted"),
        M(MET, "precision, recall = float(np.mean(d_pq < t)), float(np.mean(d_qp < t))",
          "precision, recall = float(np.mean(d_pq <= t)), float(np.mean(d_qp <= t))",
          "object_shape_metrics: boundary d == t counted"),
        M(MET, "cd = d_pq.mean() + d_qp.mean()", "cd = d_pq.mean() + d_pq.mean()",
          "object_shape_metrics: one direction twice"),
        M(MET, "return float(a + b) if directions == \"sum\" else float((a + b) / 2)",
          "return float(a + b) if directions == \"sum\" else float(max(a, b))", "chamfer 'mean' uses max"),
        M(MET, "flip = r1 + r2 > 1", "flip = r1 + r2 > 2", "sample_surface: no fold-back (points off the triangle)"),
        M(MET, "cdf = (area / total).cumsum()", "cdf = np.ones_like(area).cumsum()",
          "sample_surface: faces chosen uniformly, not by area"),
    ],
    "noise": [
        M(NOI, "return int(math.floor(rate * n + 1e-9))", "return int(math.floor(rate * n))",
          "floor(pN) without the rounding guard"),
        M(NOI, "return int(math.floor(rate * n + 1e-9))", "return int(math.ceil(rate * n - 1e-9))",
          "ceil instead of floor"),
        M(NOI, "others = [c for c in classes if c != obj.cls]", "others = list(classes)",
          "node_label may redraw the true class"),
        M(NOI, "others = [p for p in range(NUM_PREDICATES) if p != r.predicate]",
          "others = [p for p in range(1, NUM_PREDICATES) if p != r.predicate]",
          "edge_predicate never draws predicate 0 (1-based range)"),
        M(NOI, "out.relabelled[obj.id] = (obj.cls, new_cls)", "out.relabelled[j] = (obj.cls, new_cls)",
          "relabelled keyed by list position, not id"),
        M(NOI, "updates[i].new_relations[j] = Relation(r.subject, new_p, r.object)",
          "updates[i].new_relations[j] = Relation(r.object, new_p, r.subject)",
          "edge_predicate swaps subject and object"),
        M(NOI, "if (i, j) not in drop]", "if (j, i) not in drop]", "missing_edge: (update, edge) index swapped"),
        M(NOI, "if r.subject not in gone and r.object not in gone]", "if r.subject not in gone]",
          "missing_node keeps edges whose object is gone"),
    ],
    "link": [
        M(LNK, "k = np.maximum(1, -(-n // pp))", "k = np.maximum(1, n // pp)", "packets: floor instead of ceil"),
        M(LNK, "return k, n + k * self.config.header_bytes", "return k, n + self.config.header_bytes",
          "one header per message instead of per packet"),
        M(LNK, "sizes[-1] = payload - (k - 1) * pp + h", "sizes[-1] = payload - (k - 1) * pp",
          "last packet without its header"),
        M(LNK, "accepted[: max(0, min(sizes.size, c.queue_limit - waiting_pk))] = True",
          "accepted[: max(0, min(sizes.size, c.queue_limit - waiting_pk + 1))] = True",
          "droptail packet queue holds one more"),
        M(LNK, "arrival = np.maximum(arrival + np.round(jit).astype(np.int64), d.depart_time_ns)",
          "arrival = arrival + np.round(jit).astype(np.int64)", "jitter may arrive before departure"),
        M(LNK, "t_timer = (int(departs.max()) if departs.size else t) + delay_ns + rto_ns",
          "t_timer = (int(departs.max()) if departs.size else t) + rto_ns", "RTO timer ignores the one-way delay"),
        M(LNK, "if failed.size and c.transport == \"reliable\" and rnd < c.max_retries:",
          "if failed.size and c.transport == \"reliable\" and rnd <= c.max_retries:", "one retry too many"),
        M(LOS, "return self.rng.random(int(n)) < self.rate", "return self.rng.random(int(n)) > self.rate",
          "Bernoulli loses 1 - p"),
        M(LOS, "prob = np.where(state, self.loss_bad, self.loss_good)",
          "prob = np.where(state, self.loss_good, self.loss_bad)", "GE loss probabilities of the states swapped"),
        M(LOS, "pi_bad = self.p / (self.p + self.r)", "pi_bad = self.r / (self.p + self.r)",
          "GE stationary bad share inverted"),
        M(SRV, "return cw + np.maximum.accumulate(a - (cw - w))", "return cw + np.maximum.accumulate(a - cw)",
          "Lindley: off by one service time"),
        M(SRV, "self._ns_per_byte = 8e9 / self.rate_bps", "self._ns_per_byte = 1e9 / self.rate_bps",
          "rate in bytes/s (bits forgotten)"),
        M(SRV, "return self.trace.opportunity_time_ns((clock - 1) // OPPORTUNITY_BYTES) - self.offset_ns",
          "return self.trace.opportunity_time_ns(clock // OPPORTUNITY_BYTES) - self.offset_ns",
          "trace departure one opportunity late at exact multiples"),
        M(TRC, "r = np.searchsorted(self.opportunities_ms * 1_000_000, off, side=\"right\")",
          "r = np.searchsorted(self.opportunities_ms * 1_000_000, off, side=\"left\")",
          "opportunity at the enqueue time usable (not strictly after)"),
        M(TRC, "return len(self.opportunities_ms) * OPPORTUNITY_BYTES * 8 * 1000.0 / self.period_ms",
          "return len(self.opportunities_ms) * OPPORTUNITY_BYTES * 8 / self.period_ms", "mean rate per ms, not s"),
        M(TRC, "return Trace(name, name, ms, int(ms[-1]))", "return Trace(name, name, ms, int(ms[-1] - ms[0]))",
          "period = last - first timestamp"),
    ],
    "log": [
        M(RDR, "out.sort(key=lambda r: (r.arrival_time_ns, r.sequence))",
          "out.sort(key=lambda r: (r.send_time_ns, r.sequence))", "updates sorted by send, not arrival"),
        M(RDR, "out.sort(key=lambda r: (r.arrival_time_ns, r.sequence))",
          "out.sort(key=lambda r: (r.arrival_time_ns, -r.sequence))", "arrival ties broken the wrong way"),
        M(RDR, "ReceivedUpdate(update, int(m.publish_time_ns), int(m.log_time_ns), sequence)",
          "ReceivedUpdate(update, int(m.log_time_ns), int(m.publish_time_ns), sequence)", "send/arrival swapped"),
        M(SCN, "            for r in inner:\n", "            for r in inner[:-1]:\n", "last record of every chunk dropped"),
        M(RDR, "fallback = {i + 1: t for i, t in enumerate(topics.TOPICS)}",
          "fallback = {i: t for i, t in enumerate(topics.TOPICS)}", "fallback channel ids off by one"),
        M(RDR, "self._link_stats = sorted(out, key=lambda d: d[\"sequence\"])", "self._link_stats = out",
          "link stats not sorted by sequence"),
        M(RDR, "batches.sort(key=lambda d: d[\"first_frame\"])", "pass", "stream batches not sorted by first frame"),
    ],
    "playback": [
        M(PLB, "else max(a.arrival_time_ns, prev_finish)", "else min(a.arrival_time_ns, prev_finish)",
          "realtime start = min instead of max"),
        M(PLB, "latency = finish - a.send_time_ns if", "latency = finish - a.arrival_time_ns if",
          "latency from arrival, not send"),
        M(PLB, "rate = (n - 1) * 1e9 / (fin[-1] - fin[0])", "rate = n * 1e9 / (fin[-1] - fin[0])",
          "update rate counts n intervals"),
        M(PLB, "matched = [(p, gt_by_id[t]) for p in placed if (t := truth_of(p.id)) in gt_by_id]",
          "matched = [(p, gt.objects[k]) for k, p in enumerate(placed) if (t := truth_of(p.id)) in gt_by_id]",
          "layout errors pair by position, not id"),
        M(PLB, "\"queue_ns\": int(start - a.arrival_time_ns)", "\"queue_ns\": int(start - a.send_time_ns)",
          "queue from send"),
        M(PLB, "\"bandwidth_kbps\": wire * 8 / 1e3 / span", "\"bandwidth_kbps\": wire / 1e3 / span",
          "bandwidth in kB/s"),
        M(PLB, "\"n_lost_link\": int((objects[\"perceived\"] & ~objects[\"received\"]).sum())",
          "\"n_lost_link\": int((objects[\"perceived\"] & objects[\"missing\"]).sum())",
          "lost on link counts every missing object"),
        M(PLB, "e_size_cm=float(e.size_cm[0]), e_ang_deg=float(e.ang_deg[0])",
          "e_size_cm=float(e.pos_cm[0]), e_ang_deg=float(e.ang_deg[0])", "object E_size copies E_pos"),
    ],
    "nn": [
        M(GCN, "rho = pooled / count[:, None]", "rho = pooled", "GCN sums instead of averaging"),
        M(GCN, "count = torch.bincount(ends, minlength=a).clamp_min(1).to(x.dtype)",
          "count = (torch.bincount(ends, minlength=a) + 1).to(x.dtype)", "GCN count off by one"),
        M(GCN, "msgs = torch.cat([psi_s, psi_o])", "msgs = torch.cat([psi_o, psi_s])",
          "subject/object messages swapped"),
        M(GCN, "torch.cat([x.index_select(0, s), edge_attr, x.index_select(0, o)], dim=1)",
          "torch.cat([x.index_select(0, o), edge_attr, x.index_select(0, s)], dim=1)", "triplet order reversed"),
        M(GCN, "return x_act + self.g2(rho), edge_attr + e_new", "return x_act + self.g2(rho), e_new",
          "edge update not residual"),
        M(ENC, "x = act if old_states is None else torch.cat([act, old_states[:, l]])",
          "x = act if old_states is None else torch.cat([act, old_states[:, l + 1]])", "cache layer off by one"),
        M(ENC, "old_rows[key] = n + c + len(old_keys)", "old_rows[key] = n + len(old_keys)",
          "old rows overlap the CLS rows"),
        M(ENC, "local = {i: base + r for r, i in enumerate(p.new_ids)}", "local = {i: r for r, i in enumerate(p.new_ids)}",
          "batched parts forget their row offset"),
        M(ENC, "cls_row = n + k", "cls_row = n", "every part uses the first CLS node"),
        M(ENC, "for v in list(local.values()) + linked:", "for v in list(local.values()):",
          "linked old nodes not joined to CLS"),
        M(ENC, "                subj += [v, cls_row]\n                obj += [cls_row, v]",
          "                subj += [v, v]\n                obj += [cls_row, cls_row]", "CLS edges one way only"),
        M(DEC, "size = boxes_in[:, 3:6] * torch.exp(d[:, 3:6] * self.size_step)",
          "size = boxes_in[:, 3:6] + d[:, 3:6] * self.size_step", "additive size correction"),
        M(DEC, "return torch.remainder(torch.round(yaw / self.bin_width), self.yaw_bins).long()",
          "return torch.remainder(torch.floor(yaw / self.bin_width), self.yaw_bins).long()",
          "yaw bin by floor, not nearest centre"),
        M(DEC, "return self.bin_centres[bins] + 0.5 * self.bin_width * torch.tanh(r)",
          "return self.bin_centres[bins] + self.bin_width * torch.tanh(r)", "yaw residual spans two bins"),
        M(DEC, "yaw = boxes_in[:, 6] + torch.atan2(d[:, 7], 1.0 + d[:, 6])",
          "yaw = boxes_in[:, 6] - torch.atan2(d[:, 7], 1.0 + d[:, 6])", "continuous yaw correction sign"),
        M(DEC, "yaw = self.yaw_from_bins(logits, res, logits.argmax(dim=1))",
          "yaw = self.yaw_from_bins(logits, res, logits.argmin(dim=1))", "argmin of the yaw logits"),
    ],
    "sgfront": [
        M(SGF, "return Box([z, x, yb + h / 2.0], [sz, sx, h], angle)",
          "return Box([x, z, yb + h / 2.0], [sx, sz, h], angle)", "import: x/z not swapped (left-handed frame)"),
        M(SGF, "return Box([z, x, yb + h / 2.0], [sz, sx, h], angle)",
          "return Box([z, x, yb + h], [sz, sx, h], angle)", "import: centre at top"),
        M(SGF, "return Box([z, x, yb + h / 2.0], [sz, sx, h], angle)",
          "return Box([z, x, yb + h / 2.0], [sz, sx, h], -angle)", "import: yaw sign"),
        M(SGF, "return Box([z, x, yb + h / 2.0], [sz, sx, h], angle)",
          "return Box([z, x, yb + h / 2.0], [sx, sz, h], angle)", "import: sizes not swapped with the centre"),
        M(SGF, "float(cz - dz / 2.0)", "float(cz)", "export: centre written as bottom"),
        M(SGF, "return s, o, pid - 1", "return o, s, pid - 1", "triplet subject/object swapped"),
        M(SGF, "int(r.predicate) + 1, PREDICATES[r.predicate]", "int(r.predicate), PREDICATES[r.predicate]",
          "export: predicate id 0-based"),
        M(SGF, "floor = np.array([z0, x0, z1, x1], dtype=np.float64)",
          "floor = np.array([x0, z0, x1, z1], dtype=np.float64)", "import: floor x/z not swapped"),
        M(SGF, "if not (floor[0] <= x <= floor[2] and floor[1] <= y <= floor[3]):",
          "if not (floor[0] < x < floor[2] and floor[1] < y < floor[3]):", "object on the floor edge counted outside"),
        M(SGF, "objects.append(SceneObject(oid, cls, box, None, asset_id))",
          "objects.append(SceneObject(len(objects) + 1, cls, box, None, asset_id))", "ids renumbered by position"),
    ],
    "sequences": [
        M(SEQ, "entry = int(np.argmax(far))  # ties: lowest index", "entry = int(np.argmin(far))",
          "entry nearest the centroid"),
        M(SEQ, "centroid = centres.mean(axis=0)", "centroid = cluster_centres.mean(axis=0)",
          "centroid of cluster centres, not of objects"),
        M(SEQ, "        cand = adjacency[cur] & ~visited\n", "        cand = ~visited\n",
          "greedy ignores adjacency"),
        M(SEQ, "for j in js[delta < -TWO_OPT_TOLERANCE]:", "for j in js[delta < TWO_OPT_TOLERANCE]:",
          "2-opt takes ties (zero-gain moves)"),
        M(SEQ, "has_next = js + 1 < k", "has_next = js + 1 <= k", "2-opt delta wrong at the open end"),
        M(SEQ, "adjacency = near < config.adjacency_distance", "adjacency = near <= config.adjacency_distance",
          "adjacency at exactly the distance"),
        M(SEQ, "per_step[max(step[cs], step[co])].append(r)", "per_step[step[cs]].append(r)",
          "relation carried by its subject's step"),
        M(SEQ, "objects = sorted(scene.objects, key=lambda o: o.id)", "objects = list(scene.objects)",
          "clusters depend on object order"),
        M(SEQ, "        for k in (0, 1):\n            edge = quad", "        for k in (0,):\n            edge = quad",
          "SAT misses one edge normal"),
        M(SEQ, "if cs == co or plan.adjacency[cs, co]:", "if cs == co:", "relations between adjacent clusters dropped"),
    ],
}


#: Mutations added after the first exact tests were written, to check the tests added later;
#: the before/after numbers in the report refer to the 86 above.
ROUND_2: dict[str, list[Mutation]] = {
    "metrics": [
        M(MET, "v = np.asarray(mesh.vertices, dtype=np.float64) @ t[:3, :3].T + t[:3, 3]",
          "v = np.asarray(mesh.vertices, dtype=np.float64) @ t[:3, :3] + t[:3, 3]", "placed mesh: rotation transposed"),
    ],
    "noise": [
        M(NOI, "u.new_objects = [o for o in u.new_objects if o.id not in gone]", "u.new_objects = list(u.new_objects)",
          "missing_node drops the edges but keeps the node"),
        M(NOI, "rng = np.random.default_rng(config.seed)", "rng = np.random.default_rng(0)", "noise seed ignored"),
    ],
    "link": [
        M(LNK, "offsets = np.concatenate([[0], np.cumsum(k)[:-1]])", "offsets = np.concatenate([[0], np.cumsum(k)[1:]])",
          "vectorised lost packets summed over the wrong message"),
        M(LNK, "arrival[ok] = np.maximum.accumulate(arrival[ok])", "arrival = np.maximum.accumulate(arrival)",
          "in-order running max includes lost messages"),
        M(LNK, "arrival = d.depart_time_ns.astype(np.int64) + int(round(c.delay_ms * 1e6))",
          "arrival = d.depart_time_ns.astype(np.int64) + int(c.delay_ms) * 1_000_000", "delay truncated to whole ms"),
        M(LOS, "        self.bad = False\n", "        self.bad = True\n", "Gilbert-Elliott chain starts bad"),
    ],
    "log": [
        M(RDR, "times = [m.log_time_ns for m in self.messages]", "times = [m.publish_time_ns for m in self.messages]",
          "time range from publish times"),
    ],
    "playback": [
        M(PLB, "\"scene_cd\": _mean([v[0] for v in shape.values()])", "\"scene_cd\": _mean([c for c, _ in step_shape])",
          "scene CD over this update only"),
        M(PLB, "\"latency_ms_p50\": _pctl(u[\"latency_ns\"].astype(np.float64) / 1e6, 50)",
          "\"latency_ms_p50\": _pctl(u[\"latency_ns\"].astype(np.float64) / 1e3, 50)", "latency p50 in microseconds"),
        M(PLB, "rate = 1.0 / compute.mean() if", "rate = 1.0 / compute.sum() if", "afap rate from total compute"),
    ],
    "nn": [
        M(DEC, "code = feat.box_code(boxes.detach())", "code = feat.box_code(boxes)", "shape loss moves the layout head"),
        M(DEC, "base = f_code if self.residual else torch.zeros_like(f_code)", "base = torch.zeros_like(f_code)",
          "shape head not residual"),
        M("inc3d/nn/model.py", "eg = (sums / cnt[:, None]).index_select(0, graph.new_part)",
          "eg = sums.index_select(0, graph.new_part)", "mean context sums"),
    ],
    "sgfront": [
        M(SGF, "why = dropped.get(s) or dropped.get(o)", "why = dropped.get(s)", "edge whose object was skipped is kept"),
        M(SGF, "        return p.stem\n", "        return p.name\n", "asset id keeps the .ply suffix"),
    ],
    "sequences": [
        M(SEQ, "lower = np.linalg.norm(centres[iu] - centres[ju], axis=1) - radii[iu] - radii[ju]",
          "lower = np.linalg.norm(centres[iu] - centres[ju], axis=1) - radii[iu]", "pruning bound uses one radius"),
        M(SEQ, "comp[comp == comp[b]] = comp[a]", "comp[b] = comp[a]", "bridging merges one cluster, not its component"),
    ],
}


def _apply(text: str, m: Mutation) -> str | None:
    start = -1
    for _ in range(m.occurrence):
        start = text.find(m.old, start + 1)
        if start < 0:
            return None
    return text[:start] + m.new + text[start + len(m.old):]


def _tests(area: str, only_existing: bool) -> list[str]:
    existing, exact = AREAS[area]
    files = ([] if only_existing else exact) + existing  # the exact tests first: they are the fast ones
    return [f for f in files if (ROOT / f).is_file()]


def _run_tests(files: list[str], timeout: float) -> tuple[str, float]:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               PYTHONDONTWRITEBYTECODE="1")
    t0 = time.perf_counter()
    try:
        rc = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *files],
                            cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            timeout=timeout).returncode
    except subprocess.TimeoutExpired:
        return "killed (timeout)", time.perf_counter() - t0
    # rc 1: a test failed; rc 2: collection failed (the mutant breaks an import): both kill it
    status = "survived" if rc == 0 else ("killed" if rc in (1, 2) else f"error (pytest rc {rc})")
    return status, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("areas", nargs="*", help=f"areas to audit (default all): {', '.join(MUTATIONS)}")
    ap.add_argument("--list", action="store_true", help="print the mutations and exit")
    ap.add_argument("--round1", action="store_true", help="only the first-round mutations (the report's list)")
    ap.add_argument("--round2", action="store_true", help="only the second-round mutations")
    ap.add_argument("--only-existing", action="store_true", help="run without tests/test_exact_*.py")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds per test run (default 120; a hang counts as killed)")
    args = ap.parse_args(argv)
    if args.round1 and args.round2:
        print("give --round1 or --round2, not both", file=sys.stderr)
        return 2
    mutations = {a: ([] if args.round2 else MUTATIONS[a]) + ([] if args.round1 else ROUND_2.get(a, []))
                 for a in MUTATIONS}
    areas = args.areas or list(MUTATIONS)
    bad = [a for a in areas if a not in MUTATIONS]
    if bad:
        print(f"unknown area {bad[0]!r}; expected one of: {', '.join(MUTATIONS)}", file=sys.stderr)
        return 2
    if args.list:
        for a in areas:
            for m in mutations[a]:
                print(f"{a:10s} {m.path}: {m.what}")
        return 0

    originals: dict[Path, bytes] = {}

    def restore():
        for p, data in originals.items():
            if p.read_bytes() != data:
                p.write_bytes(data)

    def on_signal(signum, frame):
        restore()
        raise SystemExit(130)

    signal.signal(signal.SIGTERM, on_signal)
    results: dict[str, list[str]] = {}
    try:
        for area in areas:
            files = _tests(area, args.only_existing)
            print(f"== {area}: {' '.join(files)}", flush=True)
            results[area] = []
            for m in mutations[area]:
                path = ROOT / m.path
                if path not in originals:
                    originals[path] = path.read_bytes()
                text = originals[path].decode()
                mutated = _apply(text, m)
                if mutated is None:
                    print(f"  n/a       {m.path}: {m.what} (text not found; code changed?)", flush=True)
                    results[area].append("n/a")
                    continue
                path.write_text(mutated)
                try:
                    with tempfile.TemporaryDirectory() as tmp:
                        py_compile.compile(str(path), cfile=os.path.join(tmp, "x.pyc"), doraise=True)
                except py_compile.PyCompileError as e:
                    restore()
                    print(f"mutation does not compile ({m.path}: {m.what}): {e}", file=sys.stderr)
                    return 2
                try:
                    status, secs = _run_tests(files, args.timeout)
                finally:
                    path.write_bytes(originals[path])
                results[area].append(status.split()[0])
                print(f"  {status:9s} {m.path}: {m.what} ({secs:.1f} s)", flush=True)
    finally:
        restore()

    print("\nkilled/total per module (n/a not counted):")
    all_k = all_t = 0
    for area, rs in results.items():
        k = sum(r == "killed" for r in rs)
        t = sum(r in ("killed", "survived") for r in rs)
        na = sum(r == "n/a" for r in rs)
        err = sum(r == "error" for r in rs)
        all_k, all_t = all_k + k, all_t + t
        extra = "".join([f", {na} n/a" if na else "", f", {err} errors" if err else ""])
        print(f"  {area:10s} {k:3d}/{t:<3d}{extra}")
    print(f"  {'all':10s} {all_k:3d}/{all_t:<3d}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
