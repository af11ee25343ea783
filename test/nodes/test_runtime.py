"""The teardown guard every node's spin() runs its cleanup under."""
import signal
import subprocess
import sys
import time

SCRIPT = """
import time
from diseil_ros.nodes.runtime import bounded_teardown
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
