"""The first-contact probe (rclpy 7.1.6, Fast DDS 2.14.5).

Fast DDS can show a service as ready to a client before the server has matched the
client's reply reader; a reply sent then is dropped ("failed to send response (timeout)"),
and a request that is not safe to repeat stays unanswered for good (the coordinator was
left waiting after round 0). So a client's first call is preceded by probes, the service's
all-empty request, sent every ``PROBE_RESEND_S`` until one is answered; every service of
ours (``services.serve``) answers it at once with ``ok: false`` and does nothing.

Remove when a reply sent right after ``service_is_ready`` is never dropped.
"""
from __future__ import annotations

import time
import weakref
from collections.abc import Callable
from typing import Any

PROBE_REPLY = "empty request: taken as a connection probe, nothing done"

# Seconds a first-contact probe waits for its answer before it is sent again.
PROBE_RESEND_S = 0.5

_answered_clients: weakref.WeakSet[Any] = weakref.WeakSet()


def probe_until_answered(client: Any, deadline: float,
                         answer: Callable[[Any, float], Any]) -> bool:
    """Probe ``client``'s service until it answers (once per client); False when the
    deadline passes first. ``answer(request, until)`` sends one request and returns its
    reply, or None when none came by ``until``."""
    while client not in _answered_clients:
        resend_at = min(deadline, time.monotonic() + PROBE_RESEND_S)
        if answer(client.srv_type.Request(), resend_at) is not None:
            _answered_clients.add(client)
        elif time.monotonic() > deadline:
            return False
    return True


def forget_answered() -> None:
    """Probe every client again before its next call: a server was restarted, and its
    ghost (or the new server, not yet matched) may look ready."""
    _answered_clients.clear()
