"""The stack's calls answered by a real model over real HTTP (llama.cpp's server on
127.0.0.1 with SmolLM2-135M): the request fields are accepted, the constraints hold, the
replies parse. The quality of the reasoning is not what is tested."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from diseil_ros.config import PrescribeConfig, ReasoningConfig
from diseil_ros.core.prescribe import Kind, prescribe, verify_candidate
from diseil_ros.reasoning.replies import parse_label, parse_prescription
from diseil_ros.reasoning.stack import make_reasoning_prescriber

from .test_stack import TASK, round_request


def test_labelling_and_prescription_through_a_real_server(small_model_config):
    cfg = ReasoningConfig(**small_model_config)
    prescriber, stack = make_reasoning_prescriber(
        TASK, PrescribeConfig(prescriber="language_model"), cfg)
    request = round_request()
    stack.begin_round(request.round_index)
    result = prescribe(prescriber, request,
                       lambda c: verify_candidate(c, TASK.checker.check, lambda _: False), j_max=2)
    labelling = [c for c in stack.transcript if c.call == "labelling"]
    attempts = [c for c in stack.transcript if c.call == "prescription"]
    assert len(labelling) == len(request.context) and attempts
    md = TASK.store.metadata
    for call in labelling:  # the JSON schema was enforced by the server's grammar
        assert call.ok, call.error
        assert call.structured_output == "json_schema" and call.prompt_tokens > 0
        label = parse_label(call.reply, md.root_causes, md.phases)
        assert call.parsed == f"root_cause={label.root_cause} phase={label.phase}"
    for call in attempts:
        assert call.structured_output == "grammar" and call.finish_reason
        if call.ok:
            parsed = parse_prescription(call.reply)
            assert call.parsed.startswith(parsed.decision_line)
    assert request.target_label in md.root_causes
    assert result.kind in (Kind.SELECT, Kind.BRIDGE, Kind.FALLBACK)
    if result.kind is not Kind.FALLBACK:
        assert TASK.checker.check(result.config) is None
        assert 0 <= result.confidence <= 100


STARTS_A_SERVER_AND_HANGS = """
import time
from diseil_ros.reasoning.local_server import LocalModelServer
server = LocalModelServer()
server.start()
print(server.process.pid, flush=True)
time.sleep(600)
"""


def _running(pid: int) -> bool:
    try:
        return not Path(f"/proc/{pid}/stat").read_text().split(") ", 1)[1].startswith("Z")
    except OSError:
        return False


def test_the_server_ends_with_a_killed_owner():
    """A test run or benchmark killed outright never calls stop(); the server goes anyway."""
    owner = subprocess.Popen([sys.executable, "-c", STARTS_A_SERVER_AND_HANGS],
                             stdout=subprocess.PIPE, text=True)
    try:
        pid = int(owner.stdout.readline())
        assert _running(pid)
    finally:
        owner.kill()
        owner.wait()
    deadline = time.monotonic() + 15
    while _running(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    if _running(pid):
        os.kill(pid, signal.SIGKILL)
        raise AssertionError("the model server outlived the process that started it")
