"""``teleop-sim inspect``: summarise a session log, or check it against the documented format.

``teleop-sim inspect LOG [--json]`` prints topics (schema, encoding, count, bytes), duration, the
link statistics of the updates and of the comparison streams, and the problems found. Every
message of every channel is decoded, validated against its JSON Schema and value-checked
(:mod:`teleop_sim.log.values`) first, so the problem count is true: a message that the evaluator
would skip is counted here.

``teleop-sim inspect --validate LOG [--json]`` checks a log, for example one written by someone
else's robot stack, against ``docs/log_format.md`` and names every problem, one line each:
file damage, the session metadata (record present, ``format``/``format_version`` supported,
required keys, JSON values), the channels (``/robot/updates`` required; each known topic with its
documented schema name, ``jsonschema`` schema encoding and ``json`` message encoding), every
message (strict JSON, its schema, its values), the times (arrival not before send, the message's
own ``send_time_ns`` equal to the MCAP ``publish_time``, its ``sequence`` equal to the MCAP
sequence) and the sequences (unique send counters whose send times never go backwards). The
ground truth is optional (only timing can be evaluated without it). Exit status: 0 when the log
is clean, 1 when there is any problem, 2 when the path cannot be read as a log.
"""

from __future__ import annotations

import json
import sys
import warnings
from pathlib import Path

#: Session metadata keys a log must have (the others of ``topics.METADATA_KEYS`` are optional).
REQUIRED_METADATA = ("format", "format_version", "scene_id")


def _pct_ms(values_ns, q) -> float | None:
    import numpy as np

    v = np.asarray(values_ns, dtype=np.float64)
    return None if v.size == 0 else round(float(np.percentile(v, q)) / 1e6, 3)


def decode_all(reader) -> None:
    """Decode and check every message of every channel of ``reader`` (a
    :class:`~teleop_sim.log.reader.LogReader`) as the evaluator would (values, limits), then
    check each against its channel's JSON Schema; the problems land in ``reader.problem_list``.
    A message whose values were already reported is not reported again for its schema (the
    schema error is the same defect seen from the schema)."""
    from teleop_sim.log import topics
    from teleop_sim.log.problems import LogProblem
    from teleop_sim.log.schemas import loads, schema_errors

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # counted in problem_list; inspect prints them itself
        reader.updates()  # reads the ground truth first
        reader.link_stats()
        reader.stream_frames()
        for m in reader.messages:
            if m.topic not in topics.SCHEMA_NAMES:
                reader._decode_json(m)  # other channels (added later or foreign): JSON at least
    flagged = {(p.topic, p.sequence) for p in reader.problem_list}
    for m in reader.messages:
        if m.topic not in topics.SCHEMA_NAMES or (m.topic, m.sequence) in flagged:
            continue
        try:
            d = loads(m.data)
        except ValueError:
            continue
        errors = schema_errors(topics.SCHEMA_NAMES[m.topic], d)
        if errors:
            reader.problem_list.append(LogProblem("schema", f"does not match {topics.SCHEMA_NAMES[m.topic]}: "
                                                            + "; ".join(errors), m.topic, m.sequence))


def _reader(path):
    from teleop_sim.log.reader import LogReader

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = LogReader(path)
        decode_all(r)
    return r, caught


def summarise_log(path: str | Path) -> dict:
    """The ``inspect`` summary of a log as a dict (see the module docstring); ``problems`` counts
    every problem found decoding every message, ``problem_counts`` by kind."""
    r, caught = _reader(path)
    t0, t1 = r.time_range_ns()
    counts, nbytes = r.topic_counts(), r.topic_bytes()
    out = {
        "path": str(path), "file_bytes": Path(path).stat().st_size,
        "format_version": r.config.get("format_version"), "scene_id": r.config.get("scene_id"),
        "seed": r.config.get("seed"), "link": r.config.get("link"),
        "duration_s": round((t1 - t0) / 1e9, 6),
        "topics": {t: {"schema": r.schemas.get(t, ("?", "?"))[0], "encoding": r.encodings.get(t, "?"),
                       "messages": counts.get(t, 0), "bytes": nbytes.get(t, 0)} for t in sorted(counts)},
        "problems": r.problems, "problem_counts": r.problem_counts(), "truncated": r.truncated,
        "damaged": r.damaged, "missing_messages": r.missing_counts(), "notes": list(r.recovered),
        "warnings": [str(w.message) for w in caught],
    }
    stats = r.link_stats()
    if stats:
        delays = [s["delay_ns"] for s in stats if not s["lost"] and isinstance(s.get("delay_ns"), int)]
        delivered = {u.sequence for u in r.updates()}
        out["updates"] = {
            "sent": len(stats), "delivered": len(delays), "lost": sum(1 for s in stats if s["lost"]),
            "payload_bytes": sum(s["payload_bytes"] for s in stats),
            "wire_bytes": sum(s["wire_bytes"] for s in stats),
            "packets": sum(s["packets"] for s in stats),
            "retransmissions": sum(s.get("retransmissions", 0) for s in stats),
            "delay_ms": {"p50": _pct_ms(delays, 50), "p95": _pct_ms(delays, 95), "max": _pct_ms(delays, 100)},
            "stats_missing": len(delivered - {s["sequence"] for s in stats}),
            "stats_complete": not r.damaged and delivered <= {s["sequence"] for s in stats},
        }
    streams = {}
    for name, a in r.stream_frames().items():
        ok = ~a["lost"]
        lat = (a["arrival_time_ns"] - a["send_time_ns"])[ok]
        span = (a["send_time_ns"][-1] - a["send_time_ns"][0]) / 1e9 if len(ok) > 1 else 0.0
        streams[name] = {"frames": int(len(ok)), "lost": int((~ok).sum()),
                         "frame_bytes": int(a["frame_bytes"][0]) if len(ok) else 0,
                         "frame_bytes_mean": round(float(a["frame_bytes"].mean()), 1) if len(ok) else 0.0,
                         "offered_mbps": round(float(a["wire_bytes"].sum()) * 8 / 1e6 / span, 3) if span else None,
                         "delay_ms": {"p50": _pct_ms(lat, 50), "p95": _pct_ms(lat, 95), "max": _pct_ms(lat, 100)}}
    out["streams"] = streams
    meta = r.config.get("perception") if isinstance(r.config.get("perception"), dict) else {}
    nodes = r.perception_nodes()
    frames = r.perception_frames()
    out["perception"] = {"mode": meta.get("mode", "oracle"), "nodes": len(nodes),
                         "false_positives": sum(1 for d in nodes if d.get("true_id") is None),
                         "frames": int(len(frames["index"])),
                         "frames_skipped": int(sum(x is not None for x in frames["skipped"])),
                         "attachments": sorted(r.attachments), "warnings": list(meta.get("warnings", []))}
    return out


def format_summary(s: dict) -> str:
    """Human-readable text of :func:`summarise_log`'s dict."""
    lines = [f"{s['path']}: {s['file_bytes']:,} bytes, log format v{s['format_version']}, scene {s['scene_id']}, "
             f"seed {s['seed']}", f"duration: {s['duration_s']:.3f} s"]
    link = s.get("link") or {}
    if isinstance(link, dict) and link:
        keys = ("model", "trace", "rate_mbps", "delay_ms", "jitter_ms", "loss", "queue", "transport")
        lines.append("link: " + ", ".join(f"{k}={link[k]}" for k in keys if k in link and link[k] not in ("", None)))
    lines.append(f"{'topic':<22}{'schema':<26}{'encoding':<10}{'messages':>9}{'bytes':>12}")
    for t, v in s["topics"].items():
        lines.append(f"{t:<22}{v['schema']:<26}{v['encoding']:<10}{v['messages']:>9}{v['bytes']:>12,}")
    u = s.get("updates")
    if u:
        d = u["delay_ms"]
        lines.append(f"updates: {u['sent']} sent, {u['delivered']} delivered, {u['lost']} lost; "
                     f"{u['payload_bytes']:,} payload bytes, {u['wire_bytes']:,} on the wire in {u['packets']} packets, "
                     f"{u['retransmissions']} retransmitted; delay ms p50 {d['p50']} p95 {d['p95']} max {d['max']}")
        if not u["stats_complete"]:
            lines.append(f"link statistics incomplete: {u['stats_missing']} delivered updates have none "
                         f"(the counts above cover the statistics present only)")
    for name, v in s.get("streams", {}).items():
        d = v["delay_ms"]
        size = (f"{v['frame_bytes']:,} B" if v.get("frame_bytes_mean", v["frame_bytes"]) == v["frame_bytes"]
                else f"{v['frame_bytes_mean']:,.0f} B on average")
        lines.append(f"stream {name}: {v['frames']} frames of {size} "
                     f"({v['offered_mbps']} Mbit/s offered), {v['lost']} lost; delay ms p50 {d['p50']} "
                     f"p95 {d['p95']} max {d['max']}")
    p = s.get("perception") or {}
    if p.get("mode") == "rendered":
        lines.append(f"perception: rendered; {p['nodes']} nodes emitted ({p['false_positives']} from no object), "
                     f"{p['frames']} frames ({p['frames_skipped']} skipped), attachments: "
                     f"{', '.join(p['attachments']) or 'none'}")
        lines.extend(f"  perception warning: {w}" for w in p["warnings"])
    elif p:
        lines.append("perception: oracle")
    if s.get("missing_messages"):
        lines.append("missing messages (per the summary): "
                     + ", ".join(f"{t}: {n}" for t, n in s["missing_messages"].items()))
    kinds = ", ".join(f"{k}: {n}" for k, n in s.get("problem_counts", {}).items())
    lines.append(f"problems: {s['problems']}" + (f" ({kinds})" if kinds else "")
                 + (" (truncated)" if s["truncated"] else ""))
    lines.extend(f"  {n}" for n in s["notes"])
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# --validate
# ---------------------------------------------------------------------------------------------

def validate_log(path: str | Path) -> list:
    """Every problem of the log at ``path`` against ``docs/log_format.md``, as
    :class:`~teleop_sim.log.problems.LogProblem` items in a stable order (file, metadata,
    channels, messages, times and sequences). Empty when the log is clean.

    Raises:
        teleop_sim.log.errors.LogError: the path is no readable log (missing, not MCAP, nothing usable).
    """
    from teleop_sim.log import topics
    from teleop_sim.log.errors import LogVersionError
    from teleop_sim.log.problems import LogProblem
    from teleop_sim.log.schemas import loads_strict

    try:
        r, _ = _reader(path)
    except LogVersionError as e:
        return [LogProblem("metadata", str(e))]
    problems: list = []
    file_level = list(r.problem_list)
    md = r.metadata
    if md:
        for key in REQUIRED_METADATA:
            if key not in md:
                problems.append(LogProblem("metadata", f"required metadata key {key!r} is absent "
                                                       f"(record {topics.SESSION_METADATA!r})"))
    # channels
    present = set(r.topic_counts())
    if topics.UPDATES not in present and topics.UPDATES not in r.schemas:
        problems.append(LogProblem("missing_channel", f"no messages on {topics.UPDATES} (required: the robot's "
                                                      f"scene-graph updates)"))
    for topic in sorted(set(r.schemas) | set(r.encodings)):
        if topic not in topics.SCHEMA_NAMES:
            continue
        name, encoding = r.schemas.get(topic, (None, None))
        if name != topics.SCHEMA_NAMES[topic]:
            problems.append(LogProblem("channel", f"schema name {name!r}, expected {topics.SCHEMA_NAMES[topic]!r}",
                                       topic))
        if encoding != topics.SCHEMA_ENCODING:
            problems.append(LogProblem("channel", f"schema encoding {encoding!r}, expected "
                                                  f"{topics.SCHEMA_ENCODING!r}", topic))
        if r.encodings.get(topic) != topics.MESSAGE_ENCODING:
            problems.append(LogProblem("channel", f"message encoding {r.encodings.get(topic)!r}, expected "
                                                  f"{topics.MESSAGE_ENCODING!r}", topic))
    # strict JSON (the reader also accepts NaN/Infinity to save the good objects of a message)
    for m in r.messages:
        if len(m.data) > r.limits.max_message_bytes:
            continue
        try:
            loads_strict(m.data)
        except ValueError:
            try:
                json.loads(m.data)
            except (ValueError, TypeError):
                continue  # not JSON at all: the reader reported it
            problems.append(LogProblem("malformed_json", "not RFC 8259 JSON (NaN or Infinity: JSON has none)",
                                       m.topic, m.sequence))
    problems.extend(_time_problems(r))
    if topics.GROUND_TRUTH in present and r.topic_counts()[topics.GROUND_TRUTH] > 1:
        problems.append(LogProblem("bad_field", f"{r.topic_counts()[topics.GROUND_TRUTH]} ground-truth messages; "
                                                f"the format has one", topics.GROUND_TRUTH))
    return file_level + problems


def _time_problems(r) -> list:
    """Time and sequence checks of the updates and the link statistics."""
    from teleop_sim.log import topics
    from teleop_sim.log.problems import LogProblem

    out = []
    seen: dict[int, int] = {}
    sends = []
    for m in r.iter_raw(topics.UPDATES):
        d = r._decode_json(m)
        if d is None:
            continue
        if m.log_time_ns < m.publish_time_ns:
            out.append(LogProblem("time", f"arrives at {m.log_time_ns} ns (log_time), before it was sent at "
                                          f"{m.publish_time_ns} ns (publish_time)", m.topic, m.sequence))
        if d.get("send_time_ns") != m.publish_time_ns:
            out.append(LogProblem("time", f"send_time_ns {d.get('send_time_ns')!r} differs from the MCAP publish_time "
                                          f"{m.publish_time_ns}", m.topic, m.sequence))
        if d.get("sequence") != m.sequence:
            out.append(LogProblem("sequence", f"sequence {d.get('sequence')!r} in the message differs from the MCAP "
                                              f"sequence {m.sequence}", m.topic, m.sequence))
        if m.sequence in seen:
            out.append(LogProblem("sequence", f"send counter {m.sequence} is used by {seen[m.sequence]} earlier "
                                              f"updates; it must be unique", m.topic, m.sequence))
        seen[m.sequence] = seen.get(m.sequence, 0) + 1
        sends.append((m.sequence, m.publish_time_ns))
    sends.sort()
    for (s0, t0), (s1, t1) in zip(sends, sends[1:]):
        if s1 != s0 and t1 < t0:
            out.append(LogProblem("sequence", f"send counter {s1} was sent at {t1} ns, before counter {s0} "
                                              f"({t0} ns); send times must not go backwards", topics.UPDATES, s1))
    stat_seen: set[int] = set()
    for m in r.iter_raw(topics.LINK_STATS):
        d = r._decode_json(m)
        if d is None or not isinstance(d.get("sequence"), int):
            continue
        if d["sequence"] in stat_seen:
            out.append(LogProblem("sequence", f"link statistics for send counter {d['sequence']} given twice",
                                  m.topic, m.sequence))
        stat_seen.add(d["sequence"])
        lost, arr, send = d.get("lost"), d.get("arrival_time_ns"), d.get("send_time_ns")
        if lost is False and (not isinstance(arr, int) or not isinstance(send, int) or arr < send):
            out.append(LogProblem("time", f"delivered, but arrival_time_ns {arr!r} is not an integer >= its "
                                          f"send_time_ns {send!r}", m.topic, m.sequence))
        if lost is True and arr is not None:
            out.append(LogProblem("time", f"lost, but arrival_time_ns is {arr!r} (must be null)", m.topic, m.sequence))
    return out


def format_problems(path, problems: list) -> str:
    """``--validate`` text: one line per problem, then a count by kind (or ``valid``)."""
    from teleop_sim.log.problems import count_kinds

    if not problems:
        return f"{path}: valid"
    lines = [f"{path}: {p}" for p in problems]
    counts = ", ".join(f"{k}: {n}" for k, n in count_kinds(problems).items())
    lines.append(f"{path}: {len(problems)} problems ({counts})")
    return "\n".join(lines)


def run_inspect(args) -> int:
    from teleop_sim.log.errors import LogError

    try:
        if args.validate:
            problems = validate_log(args.log)
        else:
            s = summarise_log(args.log)
    except (LogError, OSError) as e:
        print(f"teleop-sim inspect: error: {e}", file=sys.stderr)
        return 2
    if args.validate:
        if args.json:
            print(json.dumps({"path": str(args.log), "valid": not problems,
                              "problems": [{"kind": p.kind, "detail": p.detail, "topic": p.topic,
                                            "sequence": p.sequence, "offset": p.offset} for p in problems]},
                             indent=1))
        else:
            print(format_problems(args.log, problems))
        return 1 if problems else 0
    print(json.dumps(s, indent=1) if args.json else format_summary(s))
    return 0


def register(subparsers) -> None:
    ins = subparsers.add_parser(
        "inspect", help="summarise a session log, or check it against the documented format (--validate)",
        description="Print topics, counts, duration, bytes, link statistics and problems of a log "
                    "(every message is decoded and checked). With --validate, check the log against "
                    "docs/log_format.md and name every problem: exit 0 when clean, 1 when any, 2 when "
                    "the path cannot be read.")
    ins.add_argument("log", help="a .mcap session log")
    ins.add_argument("--json", action="store_true", help="print the summary (or the problems) as JSON")
    ins.add_argument("--validate", action="store_true",
                     help="check the log against the documented format and list every problem (exit 1 if any)")
    ins.set_defaults(func=run_inspect)
