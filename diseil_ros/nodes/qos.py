"""The QoS of the lock-step streams (importing rclpy.qos loads rclpy: nodes only)."""
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

# Reliable and deep enough that a burst (an event per episode at the start and end of a
# rollout) is never overwritten before a slow subscriber has read it.
STREAM_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)
