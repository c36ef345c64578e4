"""The MCAP session log format: topics, schemas, writer, reader, errors.

See ``docs/log_format.md`` for the channels, their JSON Schemas and the metadata.
"""

from teleop_sim.log.errors import (LogCorruptError, LogError, LogRecoveryWarning, LogUsageError,
                                   LogVersionError)
from teleop_sim.log.reader import LogReader, ReceivedUpdate
from teleop_sim.log.schemas import SCHEMAS, decode_scene, decode_update, encode_scene, encode_update
from teleop_sim.log.topics import FORMAT_NAME, FORMAT_VERSION
from teleop_sim.log.writer import SessionWriter

__all__ = [
    "FORMAT_NAME", "FORMAT_VERSION", "LogCorruptError", "LogError", "LogReader", "LogRecoveryWarning",
    "LogUsageError", "LogVersionError", "ReceivedUpdate", "SCHEMAS", "SessionWriter", "decode_scene",
    "decode_update", "encode_scene", "encode_update",
]
