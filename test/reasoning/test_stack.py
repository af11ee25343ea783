"""The reasoning stack inside the prescription loop, against every way a server can fail.

Real GridWorld failures, the real store checks, the real client, parser and loop; only the
HTTP layer is scripted (fakes.py) and the solvability screen is a stand-in that never
finds the policy already succeeding.
"""
import json

import numpy as np
from hypothesis import given, settings, strategies as st

from diseil_ros.config import PrescribeConfig, ReasoningConfig
from diseil_ros.core.allocate import allocate
from diseil_ros.core.prescribe import Kind, PrescriptionRequest, Rejected, prescribe
from diseil_ros.core.prioritize import ClusterMemory
from diseil_ros.core.types import Failure
from diseil_ros.recording.encode import prescription_msg
from diseil_ros.reasoning.client import ModelClient
from diseil_ros.reasoning.stack import make_reasoning_prescriber, mode_name
from diseil_ros.tasks import make_task

from .fakes import ScriptedOpenAI, http_error, reply, timeout

TASK = make_task("gridworld")
LAYOUTS = TASK.heldout_configs()
CHECKS = {"parse", "citation", "shape", "workspace", "reachability", "valid_path", "solved",
          "simulator"}


def round_request(n: int = 8, seed: int = 0, bridging: bool = True) -> PrescriptionRequest:
    rng = np.random.default_rng(seed)
    failures = []
    for i in range(n):
        config = LAYOUTS[i]
        anchor = TASK.anchor(TASK.reset(config[None, :]))[0]
        trace = rng.uniform(0.0, 2.0, 6)
        failures.append(Failure(100 + i, config, trace, int(np.argmax(trace)), True, anchor,
                                TASK.descriptor(anchor, int(np.argmax(trace)), 6), 6,
                                final_state=anchor))
    alloc = allocate(failures, ClusterMemory(0.5, 0.8, 1.0), round_index=1, kappa=3)
    return PrescriptionRequest(1, alloc.target, [failures[i] for i in alloc.context], failures,
                               alloc.partition, TASK.config_length, bridging_allowed=bridging)


def label_json(cause="wrong_turn", phase="navigation") -> str:
    return json.dumps({"root_cause": cause, "phase": phase, "rationale": "the agent turned away"})


def layout_text(values) -> str:
    return ",".join(str(int(v)) for v in values)


def behaviours(ids: list[int]):
    """Every kind of reply or failure a server can give, as a hypothesis strategy."""
    cited = st.sampled_from(ids)
    good = layout_text(LAYOUTS[50])
    return st.one_of(
        st.just(reply(label_json())),
        st.just(reply(label_json(cause="grasp_failure"))),
        st.just(reply('{"root_cause": "wrong_turn", ')),
        cited.map(lambda i: reply(f"SELECT ep{i}\nCONFIDENCE: 70 - representative")),
        st.integers(0, 99).map(lambda i: reply(f"SELECT ep{i}\nCONFIDENCE: 50 - uncited")),
        cited.map(lambda i: reply(f"BRIDGE ep{i}\nCONFIDENCE: 40 - one id")),
        st.just(reply(f"BRIDGE ep{ids[0]},ep{ids[-1]} CONFIG=[{good}]\nCONFIDENCE: 60 - new")),
        st.just(reply(f"BRIDGE ep{ids[0]},ep{ids[-1]} CONFIG=[0,0,4,6,1,1,2,2,3,3]\n"
                      "CONFIDENCE: 60 - off the grid")),
        st.just(reply(f"BRIDGE ep{ids[0]},ep{ids[-1]} CONFIG=[0,0,4]\nCONFIDENCE: 60 - short")),
        st.just(reply(f"SELECT ep{ids[0]}\nCONFIDENCE: 150 - too sure")),
        st.just(reply("")),
        st.just(reply("SELECT ep1", finish_reason="length")),
        st.text(max_size=80).map(reply),
        st.sampled_from([  # hostile replies (issue 19): each a rejected attempt, never a crash
            "[" * 1000 + "]" * 1000, '{"root_cause": "x", "root_cause": "y"}',
            f"SELECT ep{ids[0]}\ud800\nCONFIDENCE: 50 - lone surrogate",
            "SELECT ep" + "9" * 5000 + "\nCONFIDENCE: 50 - long id",
            f"SELECT ep{ids[0]}\nCONFIDENCE: " + "7" * 5000, "SELECT ep\u0663\nCONFIDENCE: \u0665\u0660",
            "\x00\x1b[2J" * 50, "x" * 200_000]).map(reply),
        # ids at and past uint32 (the prescription message's type): 35 of 10,400 fuzzed
        # replies once crashed the recording of the rejected attempt
        st.integers(2**32 - 2, 10**10 - 1).map(
            lambda i: reply(f"SELECT ep{i}\nCONFIDENCE: 50 - a huge id")),
        st.integers(2**32 - 2, 10**10 - 1).map(
            lambda i: reply(f"BRIDGE ep{ids[0]},ep{i} CONFIG=[{good}]\nCONFIDENCE: 50 - huge")),
        st.just(timeout()),
        st.just(http_error(500)),
    )


def run_loop(script, use_vlm=False, bridging=True):
    request = round_request(bridging=bridging)
    fake = ScriptedOpenAI(script, default=reply(""))
    cfg = ReasoningConfig(use_vlm=use_vlm, max_retries=0)
    prescriber, stack = make_reasoning_prescriber(
        TASK, PrescribeConfig(prescriber="language_model"), cfg, ModelClient(cfg, fake))
    verified = []

    def verify(candidate):
        verdict = TASK.checker.check(candidate.config)
        if verdict is None:
            verified.append(candidate)
            return None
        return Rejected(*verdict)

    stack.begin_round(request.round_index)
    return request, prescribe(prescriber, request, verify, j_max=5), stack, verified, fake


@settings(max_examples=150, deadline=None)
@given(st.data())
def test_the_loop_survives_any_server_behaviour(data):
    ids = [f.episode_id for f in round_request().context]
    script = data.draw(st.lists(behaviours(ids), min_size=0, max_size=12))
    request, result, stack, verified, _ = run_loop(script)
    prescription_msg(result, request.round_index)  # what the round's bag records, as built live
    assert len(result.rejected) <= 5
    assert all(r.reason and r.check in CHECKS for r in result.rejected)
    context_ids = {f.episode_id for f in request.context}
    if result.kind is Kind.FALLBACK:
        assert len(result.rejected) == 5
    else:  # accepted only after the checks passed, citing only the context set
        assert any(np.array_equal(c.config, result.config) and c.cited == result.cited
                   for c in verified)
        assert set(result.cited) <= context_ids
        assert TASK.checker.check(result.config) is None
        if result.kind is Kind.BRIDGE:
            assert len(result.cited) >= 2
    attempts = [c for c in stack.transcript if c.call == "prescription"]
    assert len(attempts) == len(result.rejected) + (result.kind is not Kind.FALLBACK)
    assert all(c.ok == (not c.error) for c in stack.transcript)
    assert sum(c.call == "labelling" for c in stack.transcript) == len(request.context)


def test_a_valid_run_labels_names_the_mode_and_selects():
    ids = [f.episode_id for f in round_request().context]
    script = [reply(label_json()), reply(label_json(cause="timeout")), reply(label_json()),
              reply(f"Mode is tight.\nSELECT ep{ids[1]}\nCONFIDENCE: 85 - tight mode")]
    request, result, stack, _, fake = run_loop(script)
    assert result.kind is Kind.SELECT and result.cited == (ids[1],) and result.confidence == 85
    assert request.target_label == "wrong_turn" == mode_name(request.target, request.failures)
    assert result.from_anchor and result.anchor_step == request.context[1].t_star
    prompt = fake.requests[-1]["messages"][1]["content"]
    assert "PRESELECTED TARGET FAILURE MODE: mode" in prompt and "'wrong_turn'" in prompt
    assert all(f"ep{i}:" in prompt for i in ids) and "(B) BRIDGE" in prompt
    assert "FEEDBACK: none (first attempt)" in prompt


def test_rejections_are_fed_back_and_bridge_can_be_withheld():
    ids = [f.episode_id for f in round_request().context]
    script = [reply(label_json())] * 3 + [
        reply("SELECT ep9999\nCONFIDENCE: 10 - x"),
        reply(f"SELECT ep{ids[0]}\nCONFIDENCE: 20 - y")]
    _, result, _, _, fake = run_loop(script, bridging=False)
    assert result.kind is Kind.SELECT and result.rejected[0].check == "citation"
    second = fake.requests[-1]["messages"][1]["content"]
    assert "Attempt 1 was rejected (citation)" in second and "(B) BRIDGE" not in second


def test_a_failed_vlm_call_leaves_the_geometry_as_evidence():
    script = [http_error(500), reply(label_json())] * 3 + [reply("SELECT ep1\nCONFIDENCE: 1 - x")]
    request, _, stack, _, fake = run_loop(script, use_vlm=True)
    perception = [c for c in stack.transcript if c.call == "perception"]
    assert len(perception) == len(request.context)
    assert perception[0].frames == [f"ep{request.context[0].episode_id}:{n}"
                                    for n in ("start", "first_uncertain", "end")]
    assert not perception[0].ok and "HTTP 500" in perception[0].error
    labelling_prompt = fake.requests[1]["messages"][1]["content"]
    assert "the vision-language call failed" in labelling_prompt and "geometry:" in labelling_prompt
    assert len(fake.requests[0]["messages"][1]["content"]) == 4  # text + 3 frames
