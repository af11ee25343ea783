"""A node's life: spin it on executors of its own until shutdown, tear it down within a
bound, end the process; and a short-lived node for a caller that waits on services."""
from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

from diseil_ros.nodes.workarounds.discovery import ros_environment
from diseil_ros.nodes.workarounds.teardown import (PARENT_ENV, bounded_teardown, end_process,
                                                   shutdown_without_parent)


def spin(node_factory: Callable[[], Any], args: list[str] | None = None) -> None:
    """rclpy.init, build the node, spin until shutdown, clean up, end the process.

    Every node object gets its own SingleThreadedExecutor on its own thread: a node's
    ``io`` companion (clients) keeps being served while a service callback of the main
    node blocks on it. rclpy's MultiThreadedExecutor was measured at 60-160 ms per topic
    round trip on this machine against about 1 ms for a SingleThreadedExecutor. The
    lock-step streams bypass executors altogether: a node's ``readers`` (DirectReader)
    are started here and stopped before anything is destroyed; a message their callback
    refuses with ValueError is logged and dropped, any other error in it ends the node
    like an error in an executor's callback.

    After a clean teardown (bounded: ``workarounds.teardown``) the process ends at once
    (``end_process``); a node that fails still ends the ordinary way, with its traceback.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.utilities import get_default_context

    ros_environment()
    rclpy.init(args=args)
    parent_gone = threading.Event()
    if os.environ.get(PARENT_ENV):
        threading.Thread(target=shutdown_without_parent,
                         args=(int(os.environ[PARENT_ENV]), parent_gone), daemon=True).start()
    nodes: list[Any] = []
    readers: list[Any] = []
    executors: list[Any] = []
    threads: list[threading.Thread] = []
    try:
        node = node_factory()
        nodes = [node, *getattr(node, "companions", [])]
        readers = list(getattr(node, "readers", []))
        for reader in readers:
            reader.start()
        for n in nodes:
            executor = SingleThreadedExecutor()
            executor.add_node(n)
            executors.append(executor)
        for executor in executors[1:]:
            thread = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
            thread.start()
            threads.append(thread)
        executors[0].spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        parent_gone.set()
        with bounded_teardown():
            for reader in readers:
                reader.stop()
            for executor in executors:
                executor.shutdown()
            for thread in threads:
                thread.join(timeout=5)
            for reader in readers:
                reader.destroy()
            for n in nodes:
                n.destroy_node()
            rclpy.try_shutdown()
            get_default_context().destroy()
    failed = next((reader.error for reader in readers if reader.error), None)
    if failed is not None:
        raise failed
    end_process()


def companion(parent: Any, name: str) -> Any:
    """A second node of ``parent``'s process, named under it (``/station_a/prescriber/io``),
    for entities that must be served while ``parent``'s executor is busy (see ``spin``).

    It ignores the command line (``use_global_arguments=False``): ``-r __ns:=`` would
    otherwise move it beside ``parent``, where the same companion name of another node
    would clash. So every topic and service name it uses is resolved by ``parent`` first:
    ``parent.resolve_topic_name(name)``, ``parent.resolve_service_name(name)``."""
    from rclpy.node import Node

    return Node(name, namespace=parent.get_fully_qualified_name(), context=parent.context,
                use_global_arguments=False, start_parameter_services=False)


def shutting_down(context: Any = None) -> bool:
    """True once ``context`` (default: the process's) is shut down, by Ctrl-C or by an
    orphaned node's watcher: a callback that waits in a loop gives up instead of holding
    the executor, which would then never see the shutdown."""
    import rclpy

    return not rclpy.ok(context=context)


def _spin_quietly(executor: Any) -> None:
    import rclpy
    from rclpy.executors import ExternalShutdownException

    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # the context went away under a waiting executor at shutdown
        if rclpy.ok():
            raise


@contextmanager
def spinning_node(name: str, args: list[str] | None = None,
                  domain_id: int | None = None) -> Iterator[Any]:
    """A node on its own context, spun by a SingleThreadedExecutor on a background thread,
    so the calling thread can wait on service futures; everything is shut down on exit."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    context = rclpy.Context()
    if domain_id is None:
        rclpy.init(args=args, context=context)
    else:
        rclpy.init(args=args, context=context, domain_id=domain_id)
    node = Node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=_spin_quietly, args=(executor,), daemon=True)
    spinner.start()
    try:
        yield node
    finally:
        executor.shutdown()
        spinner.join(timeout=5)
        if spinner.is_alive():
            print(f"{name}: its executor thread did not stop within 5 s; going on without it",
                  file=sys.stderr)
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def wait_for_subscribers(publisher: Any, count: int, seconds: float,
                         context: Any = None) -> bool:
    """Wait until ``publisher`` is matched with ``count`` readers; False on timeout or
    shutdown. The count is DDS's own match count for this publisher: a message published
    before a reader is matched never reaches it, and another node seeing that reader in
    the graph says nothing about this publisher."""
    deadline = time.monotonic() + seconds
    while publisher.get_subscription_count() < count:
        if time.monotonic() > deadline or shutting_down(context):
            return False
        time.sleep(0.01)
    return True
