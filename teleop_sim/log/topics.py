"""Topic names, schema names, metadata keys and the format version of a session log.

Every name that appears in a log file is defined here once; the writer, the reader, the docs
(``docs/log_format.md``) and the independent node checker (``tools/mcap_check``) all use these.

Changing the meaning or layout of a channel's messages requires bumping :data:`FORMAT_VERSION`;
readers refuse versions they do not know with :class:`teleop_sim.log.errors.LogVersionError`.
"""

from __future__ import annotations

#: Name of the log format (stored in the session metadata under ``format``).
FORMAT_NAME = "teleop-inc3d-session"
#: Version of the log format this build writes and reads.
FORMAT_VERSION = 1
#: Versions this build can read.
SUPPORTED_VERSIONS: tuple[int, ...] = (1,)
#: MCAP header profile.
PROFILE = "teleop-inc3d"

#: Robot scene-graph updates. publish_time = robot send time (ns), log_time = operator arrival
#: time (ns), sequence = robot send counter. Only delivered updates appear here.
UPDATES = "/robot/updates"
#: Per-message link statistics for every update sent, delivered or lost.
LINK_STATS = "/link/stats"
#: The ground truth of the room: every object's box, class, asset id and shape feature.
GROUND_TRUTH = "/world/ground_truth"
#: Comparison streams (raw RGB-D, compressed RGB-D, point cloud) on a copy of the same link,
#: in batches of frames.
STREAM_FRAMES = "/link/streams"

#: Topic -> schema name (schema_encoding ``jsonschema``, message_encoding ``json``).
SCHEMA_NAMES: dict[str, str] = {
    UPDATES: "teleop_sim.RobotUpdate",
    LINK_STATS: "teleop_sim.LinkStats",
    GROUND_TRUTH: "teleop_sim.GroundTruth",
    STREAM_FRAMES: "teleop_sim.StreamFrames",
}
TOPICS: tuple[str, ...] = tuple(SCHEMA_NAMES)

SCHEMA_ENCODING = "jsonschema"
MESSAGE_ENCODING = "json"

#: Name of the MCAP metadata record holding the session configuration.
SESSION_METADATA = "teleop_sim.session"
#: Keys of the session metadata record (values are strings; JSON where noted in the docs).
METADATA_KEYS: tuple[str, ...] = (
    "format",          # FORMAT_NAME
    "format_version",  # str(FORMAT_VERSION)
    "scene_id",        # the room
    "room_type",
    "source",          # "generated" or "sgfront"
    "seed",            # str(int)
    "link",            # JSON: LinkConfig
    "noise",           # JSON: PerceptionNoise
    "robot",           # JSON: RobotConfig
    "streams",         # JSON: list of StreamSpec
    "versions",        # JSON: package versions
)
