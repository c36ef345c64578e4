"""The MCAP session log format: topics, schemas, writer, reader, errors.

See ``docs/log_format.md`` for the channels, their JSON Schemas and the metadata.

The names below are imported on first use (PEP 562): ``teleop_sim.log.topics`` and
``teleop_sim.log.errors`` can be imported without loading mcap, zstandard or orjson (the command
line's parser needs the topic constants, not the reader).
"""

from __future__ import annotations

from teleop_sim.lazy_exports import lazy_exports

#: Public name -> the module that defines it.
_EXPORTS = {
    "LogCorruptError": "errors", "LogError": "errors", "LogRecoveryWarning": "errors", "LogUsageError": "errors",
    "LogVersionError": "errors",
    "LogReader": "reader", "ReceivedUpdate": "reader",
    "SCHEMAS": "schemas", "decode_scene": "schemas", "decode_update": "schemas", "encode_scene": "schemas",
    "encode_update": "schemas",
    "FORMAT_NAME": "topics", "FORMAT_VERSION": "topics",
    "SessionWriter": "writer",
}

__all__ = list(_EXPORTS)

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
