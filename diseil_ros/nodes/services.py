"""Service plumbing of every node: serve a handler, call a service and wait for its reply
(with a timeout, noticing dead peers), behind the first-contact probe
(``workarounds.probe``)."""
from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

from diseil_ros.nodes.lifecycle import shutting_down
from diseil_ros.nodes.workarounds.probe import PROBE_REPLY, probe_until_answered


class ServiceTimeout(RuntimeError):
    pass


class PeerDied(RuntimeError):
    pass


def serve(node: Any, srv_type: Any, name: str, handler: Callable[[Any, Any], Any]) -> Any:
    """``node.create_service`` for every service of ours: the default (all-empty) request
    is the probe that ``call`` sends first; it is answered at once and changes nothing.
    No real request of ours is all-empty. An exception the handler does not turn into a
    refusal itself is one too (``ok: false``, its type and text, and a log line with the
    traceback): a bad request never ends the node."""
    empty = srv_type.Request()

    def callback(request: Any, response: Any) -> Any:
        if request == empty:
            if hasattr(response, "message"):
                response.ok, response.message = False, PROBE_REPLY
            return response
        try:
            return handler(request, response)
        except Exception as err:  # noqa: BLE001 - the node must go on serving
            import traceback

            node.get_logger().error(f"{name}: request failed: {traceback.format_exc()}")
            response = srv_type.Response()
            if hasattr(response, "message"):
                response.ok = False
                response.message = f"{name} failed on this request: {type(err).__name__}: {err}"[:2000]
            return response

    return node.create_service(srv_type, name, callback)


# A rollout waits for as long as its work needs, whatever the service timeout: up to this
# much per episode-step it runs (a camera frame about 30 ms; the Push-T expert's planning
# about 40 ms a step on this CPU, alone).
SECONDS_PER_EPISODE_STEP = 0.1


def rollout_wait_s(timeout: float, episodes: int, steps: int) -> float:
    """Seconds to wait for a rollout of ``episodes`` episodes of up to ``steps`` steps."""
    return max(timeout, SECONDS_PER_EPISODE_STEP * episodes * steps)


def call(client: Any, request: Any, timeout: float,
         alive: Callable[[], str | None] | None = None,
         meanwhile: Callable[[], None] | None = None) -> Any:
    """Call a service and wait for the reply in this thread (an executor spins elsewhere).

    A client's first call is preceded by the first-contact probe (``workarounds.probe``).
    ``alive``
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
    if not probe_until_answered(client, deadline, lambda req, until: _answer(client, req, until,
                                                                             alive)):
        raise ServiceTimeout(f"service {client.srv_name} answered no probe within "
                             f"{timeout:.0f} s")
    result = _answer(client, request, deadline, alive, meanwhile)
    if result is None:
        raise ServiceTimeout(f"service {client.srv_name} did not answer within {timeout:.0f} s")
    return result


def _answer(client: Any, request: Any, deadline: float,
            alive: Callable[[], str | None] | None,
            meanwhile: Callable[[], None] | None = None) -> Any:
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


def _check(client: Any, alive: Callable[[], str | None] | None) -> None:
    if shutting_down(client.context):
        raise PeerDied(f"shutting down while waiting for {client.srv_name}")
    if alive is not None:
        message = alive()
        if message:
            raise PeerDied(message)


def graph_services() -> dict[str, tuple[Any, str]]:
    """The six nodes' services by a short name: (service type, name). The teacher's two
    (TEACHER_CONSULT, TEACHER_ANSWER) exist only with a person at the station."""
    from diseil_ros.nodes import topics
    from diseil_ros.srv import (CheckConstraint, Demonstrate, Fit, GetFailures, Partition,
                                PrepareWatch, Prescribe, ResetToConfig, RestoreAnchor, Rollout,
                                TrajectoryLoss, WatchResult)

    return {
        "rollout": (Rollout, topics.ROLLOUT), "reset": (ResetToConfig, topics.RESET_TO_CONFIG),
        "restore": (RestoreAnchor, topics.RESTORE_ANCHOR), "fit": (Fit, topics.FIT),
        "loss": (TrajectoryLoss, topics.TRAJECTORY_LOSS),
        "prepare_watch": (PrepareWatch, topics.PREPARE_WATCH),
        "watch_result": (WatchResult, topics.WATCH_RESULT),
        "failures": (GetFailures, topics.GET_FAILURES), "partition": (Partition, topics.PARTITION),
        "prescribe": (Prescribe, topics.PRESCRIBE),
        "check": (CheckConstraint, topics.CHECK_CONSTRAINT),
        "demonstrate": (Demonstrate, topics.DEMONSTRATE),
    }
