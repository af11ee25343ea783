"""Subscriptions read straight from a wait set of their own, outside every executor
(rclpy 7.1.6; its SingleThreadedExecutor and MultiThreadedExecutor of that version).

rclpy's SingleThreadedExecutor rebuilds its wait set in Python from every entity of its
node at each wake-up and hands the message to a callback through a task; on the lock-step
streams (one observation batch and one action batch per simulator step) that costs more
than the DDS transport itself. Measured on this machine, a GridWorld state batch of 60
episodes between two processes: 0.96 ms median round trip through executors, 0.43 ms when
both ends take from their own wait set (`benchmarks/dds_roundtrip.py`).

A DirectReader owns a node that no executor spins, so nothing else ever takes its
messages. Either one thread calls ``take`` (sim_bridge waiting for a step's actions inside
its rollout service), or ``start`` runs a thread that hands every message of every
subscription to its callback (the policy, the expert relay, the failure monitor).

Remove when an executor's round trip on these streams is as short as a direct take
(rclpy's EventsExecutor, once it runs here: ``benchmarks/dds_roundtrip.py`` checks).
"""
from __future__ import annotations

import threading
import time
from typing import Any
from collections.abc import Callable

Callback = Callable[[Any], None]

# How often a waiting thread looks at the context and the stop flag when nothing arrives.
POLL_S = 0.5


def _unused(_: Any = None) -> None:
    """The callback rclpy requires of a subscription or guard condition no executor runs."""


class DirectReader:
    def __init__(self, context, name: str, under: Any = None) -> None:
        """``under``: the node this reader reads for; the reader's own node is then named
        under it (``nodes.lifecycle.companion``) and resolves its topics through it."""
        from rclpy.node import Node

        from diseil_ros.nodes.lifecycle import companion

        self.parent = under
        self.node = Node(name, context=context) if under is None else companion(under, name)
        self._subscriptions: list[tuple[Any, Callback | None]] = []
        self._wake = self.node.create_guard_condition(_unused)
        self._wait_set: Any = None  # rclpy's WaitSet, made on the first take
        self._stopped = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: Exception | None = None
        context.on_shutdown(self._wake_up)  # as rclpy's executors do: a wait ends at once

    def subscribe(self, msg_type, topic: str, qos, callback: Callback | None = None):
        """Add a subscription; ``callback`` is what ``start``'s thread hands its messages to."""
        if self._wait_set is not None:
            raise RuntimeError("subscribe before the first take or start")
        if self.parent is not None:
            topic = self.parent.resolve_topic_name(topic)
        subscription = self.node.create_subscription(msg_type, topic, _unused, qos)
        self._subscriptions.append((subscription, callback))
        return subscription

    def take(self, timeout_s: float):
        """The next message of a reader's only subscription; None after ``timeout_s`` without
        one, once the reader is stopped, or once the context is shut down."""
        if len(self._subscriptions) != 1:
            raise RuntimeError("take reads a reader of one subscription; start dispatches several")
        subscription = self._subscriptions[0][0]
        deadline = time.monotonic() + timeout_s
        while True:
            message = self._take_one(subscription)
            if message is not None:
                return message
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self._finished():
                return None
            self._wait(min(remaining, POLL_S))

    def start(self) -> None:
        """Hand every message to its subscription's callback, on a thread of its own; a
        reader whose subscriptions have no callback is left to ``take``."""
        if not any(callback for _, callback in self._subscriptions):
            return
        self._thread = threading.Thread(target=self._dispatch, name=self.node.get_name(),
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Wake and end the waiting thread; a ``take`` in progress returns None."""
        self._stopped.set()
        self._wake_up()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5)

    def _wake_up(self) -> None:
        try:
            self._wake.trigger()
        except Exception:  # the guard condition is already destroyed; the wait ends at its poll
            pass

    def destroy(self) -> None:
        self.stop()
        self.node.destroy_node()

    def _dispatch(self) -> None:
        """A callback that raises ValueError has refused a malformed message: it is logged
        and dropped, and the node goes on. Any other error ends the node, as in an
        executor: it is kept for ``spin`` to raise once the node is torn down, and the
        context is shut down so that the main executor stops and whoever depends on this
        node sees it gone."""
        try:
            while not self._finished():
                idle = True
                for subscription, callback in self._subscriptions:
                    message = self._take_one(subscription)
                    if message is not None:
                        idle = False
                        if callback is not None:
                            self._hand(subscription, callback, message)
                if idle:
                    self._wait(POLL_S)
        except Exception as err:
            if not self._finished():
                self.error = err
                self.node.get_logger().error(f"{type(err).__name__}: {err}")
                self.node.context.try_shutdown()

    def _hand(self, subscription, callback: Callback, message) -> None:
        try:
            callback(message)
        except ValueError as err:
            self.node.get_logger().error(f"dropped a malformed message on "
                                         f"{subscription.topic_name}: {err}")

    def _take_one(self, subscription):
        try:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        except Exception:  # the context was shut down under the take
            if not self._finished():
                raise
            return None
        return None if taken is None else taken[0]

    def _wait(self, seconds: float) -> None:
        """Block until a subscription has data, ``seconds`` pass or the reader is stopped."""
        if self._finished():
            return
        if self._wait_set is None:
            from rclpy.impl.implementation_singleton import rclpy_implementation

            self._wait_set = rclpy_implementation.WaitSet(len(self._subscriptions), 1, 0, 0, 0,
                                                          0, self.node.context.handle)
        wait_set = self._wait_set
        try:
            wait_set.clear_entities()
            for subscription, _ in self._subscriptions:
                wait_set.add_subscription(subscription.handle)
            wait_set.add_guard_condition(self._wake.handle)
            wait_set.wait(int(seconds * 1e9))
        except Exception:  # the context was shut down under the wait
            if not self._finished():
                raise

    def _finished(self) -> bool:
        """Stopped, or its context shut down: nothing more is taken or waited for."""
        return self._stopped.is_set() or not self.node.context.ok()
