"""Topic names, schema names, metadata keys and the format version of a session log.

Every name that appears in a log file is defined here once; the writer, the reader, the docs
(``docs/log_format.md``) and the independent node checker (``tools/mcap_check``) all use these.

Changing the meaning or layout of a channel's messages requires bumping :data:`FORMAT_VERSION`;
readers refuse versions they do not know with :class:`teleop_sim.log.errors.LogVersionError`.
"""

from __future__ import annotations

#: Name of the log format (stored in the session metadata under ``format``).
FORMAT_NAME = "teleop-inc3d-session"
#: Version of the log format this build writes. 2 added the perception channels
#: (:data:`PERCEPTION_NODES`, :data:`PERCEPTION_FRAMES`), the ``perception`` metadata key and the
#: sample-frame attachments; a version-1 log (none of these) still reads, as an oracle session.
FORMAT_VERSION = 2
#: Versions this build can read.
SUPPORTED_VERSIONS: tuple[int, ...] = (1, 2)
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
#: Simulator-side perception diagnostics, one message per emitted node (never sent to the
#: operator): the true object it came from (or none), true and estimated class, visible fraction,
#: frames seen, and the robot's estimate as emitted. publish_time = log_time = emission time.
PERCEPTION_NODES = "/perception/nodes"
#: Per processed camera frame: true and estimated robot pose (odometry drift) and skip reason,
#: in batches of frames.
PERCEPTION_FRAMES = "/perception/frames"

#: Topic -> schema name (schema_encoding ``jsonschema``, message_encoding ``json``).
SCHEMA_NAMES: dict[str, str] = {
    UPDATES: "teleop_sim.RobotUpdate",
    LINK_STATS: "teleop_sim.LinkStats",
    GROUND_TRUTH: "teleop_sim.GroundTruth",
    STREAM_FRAMES: "teleop_sim.StreamFrames",
    PERCEPTION_NODES: "teleop_sim.NodeDiagnostic",
    PERCEPTION_FRAMES: "teleop_sim.PerceptionFrames",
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
    "perception",      # JSON: {"mode": "rendered"|"oracle", "config": PerceptionConfig or null} (v2)
)

#: Perception modes of a session (``perception`` metadata ``mode``); a log without the key
#: (version 1) is an ``oracle`` session.
PERCEPTION_MODES: tuple[str, ...] = ("rendered", "oracle")

#: MCAP attachments of a rendered session: one sample camera frame (v2).
SAMPLE_COLOUR_ATTACHMENT = "sample_frame/colour.png"  # RGB8 PNG
SAMPLE_DEPTH_ATTACHMENT = "sample_frame/depth.png"  # 16-bit greyscale PNG, millimetres, 0 = invalid
SAMPLE_INSTANCE_ATTACHMENT = "sample_frame/instance.png"  # 16-bit greyscale PNG, object id + 1, 0 = none
SAMPLE_ATTACHMENTS: tuple[str, ...] = (SAMPLE_COLOUR_ATTACHMENT, SAMPLE_DEPTH_ATTACHMENT, SAMPLE_INSTANCE_ATTACHMENT)
