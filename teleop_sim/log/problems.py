"""What is wrong with a log, one item per problem: the kinds, and the record of one problem.

Every reader of the log layer (:class:`teleop_sim.log.reader.LogReader`, the value checks of
:mod:`teleop_sim.log.values`, ``teleop-sim inspect --validate``) reports what it skipped as a
:class:`LogProblem` with a ``kind`` from :data:`KINDS`, so that problems can be counted by kind
(:func:`count_kinds`) and a test can assert the exact list.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Problem kinds, by the level they are found at. The value is a one-line description.
KINDS: dict[str, str] = {
    # file level (teleop_sim.log.scan)
    "damaged_bytes": "bytes of the data section that are no readable record (skipped up to the next good record)",
    "chunk_crc": "a chunk whose CRC, decompression or parse failed (its messages are lost)",
    "truncated": "the file ends before its footer (crash, copy cut short)",
    "data_crc": "the data section CRC does not match (damage outside the chunks)",
    "summary_crc": "the summary section fails its CRC (ignored; the records are read instead)",
    "summary_unreadable": "the summary section cannot be parsed (ignored)",
    "summary_mismatch": "the summary disagrees with the records it describes (the records win)",
    "unknown_channel": "a message on a channel with no channel record",
    # message level (teleop_sim.log.reader, teleop_sim.log.values)
    "metadata": "session metadata missing or a value of the wrong type",
    "message_too_large": "a message over the byte limit (LogLimits.max_message_bytes; refused unparsed)",
    "malformed_json": "a message that is not a JSON object",
    "schema": "a message that does not validate against its JSON Schema",
    "missing_field": "a required field is absent (message refused)",
    "bad_field": "a message-level field of the wrong type or an impossible value (message refused)",
    "too_many_objects": "more objects in one message than LogLimits allows (message refused)",
    "too_many_relations": "more relations in one message than LogLimits allows (message refused)",
    # object level (the object is skipped, the rest of its message kept)
    "bad_object": "an object that is not a JSON object with id, cls and box",
    "bad_id": "an object id that is not an integer (a boolean, a fraction, a string)",
    "unknown_class": "an object class outside the SG-FRONT vocabulary",
    "bad_box": "a box whose centre/size are not 3 numbers or whose yaw is not a number",
    "bad_size": "a box size <= 0",
    "non_finite": "a NaN or infinite number (JSON has none; written by a lenient encoder)",
    "bad_feature": "a shape feature that is not null or a list of finite numbers",
    "bad_asset_id": "an asset id that is not null or a string",
    "duplicate_id": "an object id given twice in one message (the first is kept)",
    "redelivered_id": "an object id already delivered by an earlier update (the earlier one is kept)",
    "not_in_ground_truth": "an object whose id is not in the log's ground truth",
    # relation level (the relation is skipped)
    "bad_relation": "a relation that is not [subject id, predicate index, object id] of integers",
    "unknown_predicate": "a predicate index outside [0, 15)",
    "self_loop": "a relation from an object to itself",
    "dangling_relation": "a relation naming an object that is not in the ground truth",
    # validation only (teleop-sim inspect --validate)
    "header": "the MCAP header's profile is not the documented one",
    "channel": "a channel with the wrong schema name, schema encoding or message encoding",
    "missing_channel": "a required channel is absent",
    "time": "a time that breaks the documented order (arrival before send, negative)",
    "sequence": "a sequence number that repeats or goes backwards where it must increase",
}

#: Kinds found while scanning the file's records (damage, not values).
FILE_KINDS = ("damaged_bytes", "chunk_crc", "truncated", "data_crc", "summary_crc", "summary_unreadable",
              "summary_mismatch", "unknown_channel")
#: Kinds of a skipped object inside an otherwise good message.
OBJECT_KINDS = ("bad_object", "bad_id", "unknown_class", "bad_box", "bad_size", "non_finite", "bad_feature",
                "bad_asset_id", "duplicate_id", "redelivered_id", "not_in_ground_truth")
#: Kinds of a skipped relation inside an otherwise good message.
RELATION_KINDS = ("bad_relation", "unknown_predicate", "self_loop", "dangling_relation")
#: Kinds of a whole message refused.
MESSAGE_KINDS = ("message_too_large", "malformed_json", "schema", "missing_field", "bad_field", "too_many_objects",
                 "too_many_relations")


@dataclass(frozen=True)
class LogProblem:
    """One problem found in a log.

    Attributes:
        kind: one of :data:`KINDS`.
        detail: what was expected and what arrived, in words.
        topic: the channel's topic, when the problem is in a message.
        sequence: the MCAP sequence of that message (robot send counter for updates), or None.
        offset: byte offset in the file, for damage found while scanning, or None.
    """

    kind: str
    detail: str
    topic: str | None = None
    sequence: int | None = None
    offset: int | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown problem kind {self.kind!r}; expected one of: {', '.join(KINDS)}")

    def __str__(self) -> str:
        where = []
        if self.topic is not None:
            where.append(self.topic)
        if self.sequence is not None:
            where.append(f"sequence {self.sequence}")
        if self.offset is not None:
            where.append(f"offset {self.offset}")
        return f"{self.kind}" + (f" ({', '.join(where)})" if where else "") + f": {self.detail}"


def count_kinds(problems) -> dict[str, int]:
    """Number of problems per kind, in the order of :data:`KINDS` (kinds with none left out)."""
    counts = {k: 0 for k in KINDS}
    for p in problems:
        counts[p.kind] += 1
    return {k: n for k, n in counts.items() if n}


def kinds_label(counts: dict[str, int]) -> str:
    """``"bad_size:2,duplicate_id:1"`` (empty string when there is none): a flat column value."""
    return ",".join(f"{k}:{n}" for k, n in counts.items() if n)
