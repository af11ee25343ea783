"""The coordinator's live copy of what it records: a round can be watched as it happens."""
from __future__ import annotations

from typing import Any


def live_publishers(node: Any) -> dict[str, Any]:
    """A publisher per recorded topic, on the coordinator: a person can watch a round as it
    happens in any ROS tool. RunInfo and the round report are latched (a late viewer sees
    which run this is and where it stands); failures are the failure monitor's own."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from diseil_ros import msg as msgs
    from diseil_ros.recording.bags import TOPICS

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    stream = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    out = {}
    for topic, type_name in TOPICS.items():
        if topic == "/diseil/failures":
            continue
        qos = latched if topic in ("/diseil/run_info", "/diseil/round_report") else stream
        # published relative to the coordinator's namespace, recorded under the bag's name
        out[topic] = node.create_publisher(getattr(msgs, type_name), topic.lstrip("/"), qos)
    return out
