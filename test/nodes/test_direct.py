"""DirectReader: the lock-step streams read from their own wait set, outside any executor."""
import subprocess
import sys
import threading
import time

import pytest
import rclpy

from diseil_ros.msg import EpisodeEvents, StepLossBatch
from diseil_ros.nodes.workarounds.direct import DirectReader
from diseil_ros.nodes.lifecycle import wait_for_subscribers
from diseil_ros.nodes.qos import STREAM_QOS
from .conftest import ros_env


@pytest.fixture
def context(domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def _publisher(context, msg_type, topic: str):
    from rclpy.node import Node

    node = Node(f"pub_{abs(hash(topic)) % 10_000}", context=context)
    return node, node.create_publisher(msg_type, topic, STREAM_QOS)


def test_take_returns_each_message_once_in_order_and_none_after_its_timeout(context):
    reader = DirectReader(context, "reader")
    reader.subscribe(StepLossBatch, "/t/loss", STREAM_QOS)
    node, pub = _publisher(context, StepLossBatch, "/t/loss")
    try:
        assert wait_for_subscribers(pub, 1, 10.0, context)
        for step in range(3):
            pub.publish(StepLossBatch(rollout_id=7, step=step, episode_ids=[1], losses=[0.5]))
        assert [reader.take(5.0).step for _ in range(3)] == [0, 1, 2]
        start = time.monotonic()
        assert reader.take(0.3) is None
        assert 0.25 < time.monotonic() - start < 2.0
    finally:
        reader.destroy()
        node.destroy_node()


def test_stop_wakes_a_take_that_is_waiting(context):
    reader = DirectReader(context, "reader")
    reader.subscribe(StepLossBatch, "/t/loss", STREAM_QOS)
    taken = []
    waiter = threading.Thread(target=lambda: taken.append(reader.take(30.0)))
    waiter.start()
    time.sleep(0.2)
    start = time.monotonic()
    reader.stop()
    waiter.join(5.0)
    try:
        assert not waiter.is_alive() and taken == [None]
        assert time.monotonic() - start < 1.0
    finally:
        reader.destroy()


def test_the_reader_thread_hands_each_subscription_its_own_messages(context):
    reader = DirectReader(context, "reader")
    losses, events = [], []
    reader.subscribe(StepLossBatch, "/t/loss", STREAM_QOS, losses.append)
    reader.subscribe(EpisodeEvents, "/t/events", STREAM_QOS, events.append)
    loss_node, loss_pub = _publisher(context, StepLossBatch, "/t/loss")
    event_node, event_pub = _publisher(context, EpisodeEvents, "/t/events")
    reader.start()
    try:
        assert wait_for_subscribers(loss_pub, 1, 10.0, context)
        assert wait_for_subscribers(event_pub, 1, 10.0, context)
        for step in range(5):
            loss_pub.publish(StepLossBatch(rollout_id=1, step=step, episode_ids=[0], losses=[1.0]))
        event_pub.publish(EpisodeEvents(rollout_id=1, episode_ids=[0], event=EpisodeEvents.END))
        deadline = time.monotonic() + 10
        while (len(losses) < 5 or not events) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert [m.step for m in losses] == [0, 1, 2, 3, 4]
        assert [m.event for m in events] == [EpisodeEvents.END]
    finally:
        reader.destroy()
        loss_node.destroy_node()
        event_node.destroy_node()
    assert reader.error is None


def test_a_message_its_callback_refuses_is_dropped_and_the_next_one_handed_on(context):
    reader = DirectReader(context, "reader")
    handed = []

    def refuse_odd_steps(msg):
        if msg.step % 2:
            raise ValueError(f"step {msg.step} is malformed")
        handed.append(msg.step)

    reader.subscribe(StepLossBatch, "/t/loss", STREAM_QOS, refuse_odd_steps)
    node, pub = _publisher(context, StepLossBatch, "/t/loss")
    reader.start()
    try:
        assert wait_for_subscribers(pub, 1, 10.0, context)
        for step in range(5):
            pub.publish(StepLossBatch(rollout_id=1, step=step))
        deadline = time.monotonic() + 10
        while len(handed) < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        assert handed == [0, 2, 4] and reader.error is None and context.ok()
    finally:
        reader.destroy()
        node.destroy_node()


FAILING_NODE = """
from rclpy.node import Node
from diseil_ros.msg import StepLossBatch
from diseil_ros.nodes.workarounds.direct import DirectReader
from diseil_ros.nodes.lifecycle import spin
from diseil_ros.nodes.qos import STREAM_QOS

class FailingNode(Node):
    def __init__(self):
        super().__init__("failing_node")
        reader = DirectReader(self.context, "failing_reader")
        reader.subscribe(StepLossBatch, "/t/loss", STREAM_QOS, self._fail)
        self.readers = [reader]
        self.pub = self.create_publisher(StepLossBatch, "/t/loss", STREAM_QOS)
        self.create_timer(0.1, lambda: self.pub.publish(StepLossBatch(step=3)))

    def _fail(self, msg):
        raise RuntimeError(f"cannot handle step {msg.step}")

spin(FailingNode)
"""


def test_an_error_other_than_a_refused_message_ends_the_node_with_that_error(domain):
    result = subprocess.run([sys.executable, "-c", FAILING_NODE], env=ros_env(domain),
                            capture_output=True, text=True, timeout=60)
    assert result.returncode != 0
    assert "RuntimeError: cannot handle step 3" in result.stderr


def test_take_refuses_a_reader_of_several_subscriptions(context):
    reader = DirectReader(context, "reader")
    reader.subscribe(StepLossBatch, "/t/loss", STREAM_QOS)
    reader.subscribe(EpisodeEvents, "/t/events", STREAM_QOS)
    try:
        with pytest.raises(RuntimeError, match="one subscription"):
            reader.take(0.1)
    finally:
        reader.destroy()
