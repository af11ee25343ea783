"""Teardown (rclpy 7.1.6, Fast DDS 2.14.5).

- ``bounded_teardown``: ``Node.destroy_node`` was seen to spin forever inside rclpy's C++
  teardown while holding the GIL (once, in a failure_monitor stopped by SIGINT after a run),
  so no Python thread or signal handler could step in; SIGALRM with its default action
  ends the process from the kernel side after ``TEARDOWN_LIMIT_S``.
- ``shutdown_without_parent``: a node whose coordinator was killed outright (SIGKILL, the
  OOM killer) shuts itself down; the alarm is set first, as above.
- ``end_process``: after a clean teardown (nodes and context destroyed, and with them the
  DDS participant and any shared-memory files) the process ends with ``os._exit``:
  interpreter finalization took 0.2-0.5 s a node (torch's the longest), about a second at
  the end of every run with six nodes stopping together on two cores. Joining the spin
  threads before destroying the nodes (``lifecycle.spin``) keeps Fast DDS from aborting.

Remove the alarm when rclpy's teardown is bounded; ``end_process`` when finalization is
cheap.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

# Set by the coordinator for the nodes it starts: the pid they must not outlive.
PARENT_ENV = "DISEIL_COORDINATOR_PID"

# Seconds a node's teardown (executors, nodes, context) may take before the process ends.
TEARDOWN_LIMIT_S = 10


@contextmanager
def bounded_teardown(seconds: int = TEARDOWN_LIMIT_S) -> Iterator[None]:
    """End the process if the block has not finished within ``seconds``. Main thread only
    (elsewhere the block runs unguarded). An alarm already set (by an orphaned node's
    watcher) is never pushed later."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGALRM, signal.SIG_DFL)
    pending = signal.alarm(0)
    signal.alarm(min(pending, seconds) if pending else seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def shutdown_without_parent(parent: int, stop: threading.Event, period: float = 0.5) -> None:
    """Shut rclpy down once the coordinator that started this node is gone.

    A coordinator stops its nodes itself on completion, error or Ctrl-C; only when it is
    killed outright (SIGKILL, a test's timeout, the OOM killer) would they be left spinning
    with nobody to call them. The kernel then hands the orphan to another parent, so
    ``getppid`` changes. The alarm comes first because neither step after it is bounded:
    a service callback that never returns keeps the executor from ever seeing the
    shutdown, and rclpy's C++ teardown has been seen to spin holding the GIL.
    """
    import rclpy

    while not stop.wait(period):
        if os.getppid() != parent:
            signal.alarm(TEARDOWN_LIMIT_S)
            rclpy.try_shutdown()
            return


def end_process() -> None:
    """End a cleanly torn-down node's process now, output flushed."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
