"""What every node shares: environment defaults, parameters from the run config, spinning,
and service calls that time out and notice dead peers."""
from __future__ import annotations

import os
import signal
import sys
import threading
import time
import weakref
from contextlib import contextmanager
from typing import Any
from collections.abc import Callable, Iterable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

from diseil_ros.config import ConfigError, RunConfig, flatten, unflatten, validate_config

# Set by the coordinator for the nodes it starts: the pid they must not outlive.
PARENT_ENV = "DISEIL_COORDINATOR_PID"

# Seconds a node's teardown (executors, nodes, context) may take before the process ends.
TEARDOWN_LIMIT_S = 10

# Fast DDS participant profile under config/ (see ros_environment).
FASTDDS_PROFILE = "fastdds_profile.xml"


def ros_environment() -> None:
    """Keep DDS traffic on this machine and off shared memory unless told otherwise, and
    give Fast DDS the package's participant profile (config/fastdds_profile.xml: shorter
    periodic announcements, so a node that starts is discovered within half a second)
    unless a profile file is named already.

    Fast DDS's shared-memory transport leaves /dev/shm/fastrtps_* files behind when a
    process is killed; UDP on loopback leaves nothing and is fast enough for lock-step.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    if not {"FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"} & set(os.environ):
        from diseil_ros.paths import config_dir

        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(config_dir() / FASTDDS_PROFILE)


def _range(field_info) -> tuple[float | None, float | None]:
    lo = hi = None
    for meta in field_info.metadata:
        lo = getattr(meta, "ge", getattr(meta, "gt", lo)) if lo is None else lo
        hi = getattr(meta, "le", getattr(meta, "lt", hi)) if hi is None else hi
    return lo, hi


def _field_info(name: str):
    model: Any = RunConfig
    *parents, leaf = name.split(".")
    for part in parents:
        model = model.model_fields[part].annotation
    return model.model_fields[leaf]


OPTIONAL_INTEGERS = ("heldout_limit", "partition.fixed_k")
"""The run-config fields that default to None (an unset ROS parameter)."""


def declare_run_config(node, prefixes: Iterable[str] = ("",)) -> RunConfig:
    """Declare the run-config parameters under ``prefixes`` (with descriptors) and validate.

    Values come from ``--ros-args --params-file config/<task>.yaml`` or ``-p name:=value``;
    parameters not declared by this node keep the config defaults.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    from rclpy.parameter import Parameter

    prefixes = tuple(prefixes)
    values = flatten(RunConfig().model_dump())
    # a field whose default is None (heldout_limit, partition.fixed_k) is declared by type
    # only: unset, it stays None; a params file or -p sets it
    optional = {name: Parameter.Type.INTEGER for name in OPTIONAL_INTEGERS}
    for name, default in [*values.items(), *optional.items()]:
        if not any(name == p or name.startswith(p) for p in prefixes):
            continue
        info = _field_info(name)
        descriptor = ParameterDescriptor(description=(info.description or name))
        lo, hi = _range(info)
        if isinstance(default, bool) or lo is None or hi is None:
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        elif isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                                  to_value=float(hi), step=0.0)]
        try:
            value = node.declare_parameter(name, default, descriptor).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as err:
            raise ConfigError(f"parameter {name} of node {node.get_name()}: {err}") from None
        if value is not None:
            values[name] = value
    return validate_config(unflatten(values), f"parameters of node {node.get_name()}")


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

    After a clean teardown, which destroys the nodes and the context (and with it the DDS
    participant and any shared-memory files), the process ends with ``os._exit``: what is
    left is the interpreter's own finalization, 0.2-0.5 s a node here (torch's the
    longest), which six nodes stopping together on two cores made about a second at the end
    of every run. A node that fails still ends the ordinary way, with its traceback.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.utilities import get_default_context

    ros_environment()
    rclpy.init(args=args)
    parent_gone = threading.Event()
    if os.environ.get(PARENT_ENV):
        threading.Thread(target=_shutdown_without_parent,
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
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


@contextmanager
def bounded_teardown(seconds: int = TEARDOWN_LIMIT_S):
    """End the process if the block has not finished within ``seconds``.

    Node.destroy_node was seen to spin forever inside rclpy's C++ teardown while holding the
    GIL (once, in a failure_monitor stopped by SIGINT after a run), so no Python thread or
    signal handler could step in; a stopped node must stop all the same. SIGALRM with its
    default action ends the process from the kernel side. Main thread only (elsewhere the
    block runs unguarded). An alarm already set (by an orphaned node's watcher) is never
    pushed later.
    """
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


def _shutdown_without_parent(parent: int, stop: threading.Event, period: float = 0.5) -> None:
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


def shutting_down(context=None) -> bool:
    """True once ``context`` (default: the process's) is shut down, by Ctrl-C or by an
    orphaned node's watcher: a callback that waits in a loop gives up instead of holding
    the executor, which would then never see the shutdown."""
    import rclpy

    return not rclpy.ok(context=context)


def _spin_quietly(executor) -> None:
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
def spinning_node(name: str, args: list[str] | None = None, domain_id: int | None = None):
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


def wait_for_subscribers(publisher, count: int, seconds: float, context=None) -> bool:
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


class RunFailed(RuntimeError):
    """The run cannot go on: a node refused a request, or did not come up in time."""


class ServiceTimeout(RuntimeError):
    pass


class PeerDied(RuntimeError):
    pass


PROBE_REPLY = "empty request: taken as a connection probe, nothing done"

# Seconds a first-contact probe waits for its answer before it is sent again.
PROBE_RESEND_S = 0.5

_answered_clients: weakref.WeakSet[Any] = weakref.WeakSet()


def serve(node, srv_type, name: str, handler: Callable[[Any, Any], Any]):
    """``node.create_service`` for every service of ours: the default (all-empty) request
    is the probe that ``call`` sends first; it is answered at once and changes nothing.
    No real request of ours is all-empty."""
    empty = srv_type.Request()

    def callback(request, response):
        if request == empty:
            if hasattr(response, "message"):
                response.ok, response.message = False, PROBE_REPLY
            return response
        return handler(request, response)

    return node.create_service(srv_type, name, callback)


def call(client, request, timeout: float, alive: Callable[[], str | None] | None = None,
         meanwhile: Callable[[], None] | None = None):
    """Call a service and wait for the reply in this thread (an executor spins elsewhere).

    A client's first call is preceded by probes, repeated until one is answered: Fast DDS
    can show a service as ready to the client before the server has matched the client's
    reply reader, and a reply sent then is dropped ("failed to send response (timeout)"),
    which would leave a request that is not safe to repeat unanswered for good. ``alive``
    returns a message when a peer this call depends on has died; the wait then stops at
    once with PeerDied instead of running into the timeout. ``meanwhile`` is run once the
    request is sent, before the wait: work for this thread while the server is busy.
    """
    deadline = time.monotonic() + timeout
    while not client.service_is_ready():
        if time.monotonic() > deadline:
            raise ServiceTimeout(f"service {client.srv_name} is not available")
        _check(client, alive)
        time.sleep(0.01)
    while client not in _answered_clients:
        resend_at = min(deadline, time.monotonic() + PROBE_RESEND_S)
        if _answer(client, client.srv_type.Request(), resend_at, alive) is not None:
            _answered_clients.add(client)
        elif time.monotonic() > deadline:
            raise ServiceTimeout(f"service {client.srv_name} answered no probe within "
                                 f"{timeout:.0f} s")
    result = _answer(client, request, deadline, alive, meanwhile)
    if result is None:
        raise ServiceTimeout(f"service {client.srv_name} did not answer within {timeout:.0f} s")
    return result


def _answer(client, request, deadline: float, alive: Callable[[], str | None] | None,
            meanwhile: Callable[[], None] | None = None):
    """Send one request; its reply, or None if none came by ``deadline``."""
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _: done.set())
    if meanwhile is not None:
        meanwhile()
    while not done.wait(0.05):
        _check(client, alive)
        if time.monotonic() > deadline:
            client.remove_pending_request(future)
            return None
    return future.result()


def _check(client, alive: Callable[[], str | None] | None) -> None:
    if shutting_down(client.context):
        raise PeerDied(f"shutting down while waiting for {client.srv_name}")
    if alive is not None:
        message = alive()
        if message:
            raise PeerDied(message)
