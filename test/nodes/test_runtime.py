"""The teardown guard every node's spin() runs its cleanup under, and the watcher that
ends a node whose coordinator is gone."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from diseil_ros.nodes.workarounds.teardown import PARENT_ENV, TEARDOWN_LIMIT_S
from diseil_ros.nodes.workarounds.shm import clean_orphaned_segments
from .conftest import ros_env

SCRIPT = """
import time
from diseil_ros.nodes.workarounds.teardown import bounded_teardown
with bounded_teardown(1):
    {body}
time.sleep(1.5)  # past the limit: the alarm must have been cancelled
print("exited normally")
"""


def _run(body: str) -> tuple[subprocess.CompletedProcess, float]:
    start = time.monotonic()
    result = subprocess.run([sys.executable, "-c", SCRIPT.format(body=body)],
                            capture_output=True, text=True, timeout=30)
    return result, time.monotonic() - start


def test_a_teardown_that_never_returns_ends_the_process():
    result, seconds = _run("while True: pass")
    assert result.returncode == -signal.SIGALRM
    assert "exited normally" not in result.stdout
    assert seconds < 10


def test_a_teardown_that_finishes_cancels_the_alarm():
    result, _ = _run("pass")
    assert result.returncode == 0 and "exited normally" in result.stdout


STUCK_NODE = """
import sys, time
from rclpy.node import Node
from diseil_ros.nodes.lifecycle import spin

class StuckNode(Node):
    def __init__(self):
        super().__init__("stuck_node")
        self.create_timer(0.05, self._never_return)

    def _never_return(self):
        open(sys.argv[1], "w").close()
        while True:
            time.sleep(0.01)

spin(StuckNode)
"""

# Starts the stuck node as its coordinator would, waits until it is stuck, then exits
# without stopping it: the node is orphaned mid-callback.
COORDINATOR_THAT_VANISHES = """
import os, subprocess, sys, time
env = dict(os.environ, {parent_env}=str(os.getpid()))
node = subprocess.Popen([sys.executable, "-c", {script!r}, sys.argv[1]], env=env,
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
while not os.path.exists(sys.argv[1]):
    time.sleep(0.05)
print(node.pid)
"""


def _gone(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1].startswith("Z")
    except OSError:
        return True


def test_an_orphaned_node_stuck_in_a_callback_still_exits(tmp_path, domain):
    """The executor never regains control from the callback, so only the watcher's alarm
    can end the process once its coordinator is gone."""
    script = COORDINATOR_THAT_VANISHES.format(parent_env=PARENT_ENV, script=STUCK_NODE)
    started = subprocess.run([sys.executable, "-c", script, str(tmp_path / "stuck")],
                             env=ros_env(domain), capture_output=True, text=True, timeout=60)
    assert started.returncode == 0, started.stderr
    pid = int(started.stdout)
    orphaned = time.monotonic()
    try:
        while not _gone(pid) and time.monotonic() - orphaned < TEARDOWN_LIMIT_S + 5:
            time.sleep(0.1)
        assert _gone(pid), "the orphaned node outlived its coordinator"
        assert time.monotonic() - orphaned >= TEARDOWN_LIMIT_S - 1  # stuck, not just slow
    finally:
        if not _gone(pid):
            os.kill(pid, signal.SIGKILL)
        clean_orphaned_segments()  # a process the kernel ends leaves its Fast DDS files


def test_a_first_call_is_sent_once_its_probe_is_answered(domain):
    """The first probe's reply never arrives (here: late, as when Fast DDS drops it); call
    probes again and sends the real request once, when a probe has been answered."""
    from diseil_ros.nodes.workarounds.probe import PROBE_RESEND_S
    from diseil_ros.nodes.services import call
    from diseil_ros.nodes.lifecycle import spinning_node
    from diseil_ros.srv import ResetToConfig

    seen = {"probes": 0, "real": 0}

    def handler(request, response):
        if request == ResetToConfig.Request():
            seen["probes"] += 1
            if seen["probes"] == 1:
                time.sleep(2 * PROBE_RESEND_S)
            response.message = "probe"
            return response
        seen["real"] += 1
        response.ok = True
        return response

    with spinning_node("server", domain_id=domain) as server, \
            spinning_node("client", domain_id=domain) as client_node:
        server.create_service(ResetToConfig, "/probe_test", handler)
        client = client_node.create_client(ResetToConfig, "/probe_test")
        assert call(client, ResetToConfig.Request(config=[1.0]), 30).ok
        assert call(client, ResetToConfig.Request(config=[2.0]), 30).ok  # no probe now
    assert seen["probes"] >= 2 and seen["real"] == 2


def test_a_handler_that_raises_is_an_error_reply_and_the_service_goes_on(domain):
    """Any exception a handler does not turn into a refusal itself (an IndexError deep in a
    library, say) becomes ``ok: false`` naming it, and the next request is served."""
    from diseil_ros.nodes.lifecycle import spinning_node
    from diseil_ros.nodes.services import call, serve
    from diseil_ros.srv import ResetToConfig

    def handler(request, response):
        if request.config[0] < 0:
            raise IndexError("target -1 is out of bounds")
        response.ok = True
        return response

    with spinning_node("server", domain_id=domain) as server, \
            spinning_node("client", domain_id=domain) as client_node:
        serve(server, ResetToConfig, "/raising_test", handler)
        client = client_node.create_client(ResetToConfig, "/raising_test")
        bad = call(client, ResetToConfig.Request(config=[-1.0]), 30)
        assert not bad.ok and "IndexError: target -1 is out of bounds" in bad.message
        assert call(client, ResetToConfig.Request(config=[1.0]), 30).ok
