"""The relay's desk against hostile answers (issue 19's fuzzing, for the teacher's service):
any AnswerTeacher request gets a response, only a well-formed answer to the open request
is taken, and a refused one leaves the request open."""
import re
import threading

import numpy as np
import pytest
import rclpy
from hypothesis import given, strategies as st

from diseil_ros.msg import Prescription as PrescriptionMsg, Start as StartMsg, TeachingRequest
from diseil_ros.nodes import validate
from diseil_ros.nodes.teacher_desk import TeacherDesk
from diseil_ros.srv import AnswerTeacher, ConsultTeacher
from diseil_ros.tasks import make_task

from .test_fuzz import FUZZ, message

GOOD = [0.0, 0.0, 4.0, 4.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0]
KEY = "k" * 64


@pytest.fixture(scope="module")
def desk():
    mp = pytest.MonkeyPatch()
    mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=230)
    node = rclpy.create_node("desk_test", context=ctx)
    desk = TeacherDesk(node, make_task("gridworld"), idle_timeout_s=0.0, key=KEY)
    yield desk
    desk.node.destroy_node()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)
    mp.undo()


def _words_pass(request) -> bool:
    try:
        validate.teacher_reason(request.reason)
        if request.teacher:
            validate.teacher_name(request.teacher)
    except ValueError:
        return False
    return True


def _open(desk: TeacherDesk) -> int:
    """Make a request stand open at the desk (as a consult would) and return its id."""
    with desk.lock:
        desk.request = TeachingRequest(request_id=desk.request.request_id + 1,
                                       phase=TeachingRequest.DECIDING, task="gridworld",
                                       prescription=PrescriptionMsg(kind="SELECT"))
        desk.answer = None
        return desk.request.request_id


@given(message(AnswerTeacher.Request), st.booleans(), st.booleans())
@FUZZ
def test_any_answer_gets_a_response_and_only_a_valid_one_is_taken(desk, request, to_open,
                                                                   with_key):
    open_id = _open(desk)
    if to_open:  # half the answers name the open request
        request.request_id = open_id
    if with_key:  # and half carry the station's credential
        request.credential = KEY
    response = desk._answer(request, AnswerTeacher.Response())
    valid = request.request_id == open_id and request.answer in (
        request.ACCEPT, request.DECLINE) and _words_pass(request) and request.credential == KEY
    if response.ok:
        assert desk.answer is not None and request.request_id == open_id
        assert request.answer in (request.ACCEPT, request.DECLINE, request.EDIT)
    else:
        assert desk.answer is None and response.message
        assert not valid


def test_a_consult_waits_for_the_first_valid_answer_and_refuses_the_rest(desk):
    req = ConsultTeacher.Request(round_index=1, attempt=1, j_max=5,
                                 prescription=PrescriptionMsg(kind="SELECT"))
    result = {}
    consult = threading.Thread(target=lambda: result.update(answer=desk.consult(req)))
    consult.start()
    while desk.request.phase != TeachingRequest.DECIDING:
        threading.Event().wait(0.01)
    open_id = desk.request.request_id
    edit = AnswerTeacher.Request(request_id=open_id, credential=KEY, answer=AnswerTeacher.Request.EDIT,
                                 start=StartMsg(config=[float("nan")] * 10))
    refused = desk._answer(edit, AnswerTeacher.Response())
    assert not refused.ok and "refused" in refused.message
    good = AnswerTeacher.Request(request_id=open_id, credential=KEY, answer=AnswerTeacher.Request.EDIT,
                                 start=StartMsg(config=GOOD), teacher="ana")
    assert desk._answer(good, AnswerTeacher.Response()).ok
    consult.join(10)
    assert np.allclose(result["answer"].start.config, GOOD) and result["answer"].teacher == "ana"
    again = desk._answer(good, AnswerTeacher.Response())
    assert not again.ok and "not open" in again.message


@pytest.mark.parametrize("field, value, says", [
    ("reason", "x" * 1_000_000, "at most 2000 characters"),  # W8
    ("teacher", "n" * 1_000_000, "1 to 64 characters"),
    ("teacher", "ana\x1b[31m", "control"),  # W9: ESC
    ("teacher", "ana\u202egnp.exe", "direction"),  # a right-to-left override
    ("teacher", "<script>alert(1)</script>", "< > &"),
    ("reason", "looks fine\u202e", "direction"),
    ("teacher", "   ", "1 to 64 characters"),  # a blank name names no one
])
def test_an_answer_with_hidden_or_oversized_words_is_refused(desk, field, value, says):
    open_id = _open(desk)
    request = AnswerTeacher.Request(request_id=open_id, credential=KEY, answer=AnswerTeacher.Request.DECLINE,
                                    teacher="ana", reason="too close to the wall")
    setattr(request, field, value)
    response = desk._answer(request, AnswerTeacher.Response())
    assert not response.ok and says in response.message and desk.answer is None
    good = AnswerTeacher.Request(request_id=open_id, credential=KEY, answer=AnswerTeacher.Request.DECLINE,
                                 teacher="Ana María", reason="too close to the wall\n(again)")
    assert desk._answer(good, AnswerTeacher.Response()).ok


def test_an_answer_without_the_stations_credential_is_refused_and_the_request_stays_open(desk):
    open_id = _open(desk)
    for credential in ("", "k" * 63, KEY + "x", "K" * 64):
        intruder = AnswerTeacher.Request(request_id=open_id, answer=AnswerTeacher.Request.DECLINE,
                                         teacher="mallory", credential=credential)
        response = desk._answer(intruder, AnswerTeacher.Response())
        assert not response.ok and "credential" in response.message and desk.answer is None
    good = AnswerTeacher.Request(request_id=open_id, credential=KEY,
                                 answer=AnswerTeacher.Request.DECLINE, teacher="ana")
    assert desk._answer(good, AnswerTeacher.Response()).ok and desk.answer.teacher == "ana"


def test_the_station_refuses_a_name_that_would_be_refused_later():
    from diseil_ros.cli import main

    assert main(["teach", "--teacher", "ana\x1b[2J"]) != 0


def _consult_request(**fields):
    from diseil_ros.msg import FailureRecord

    cited = FailureRecord(episode_id=3, t_star=0, descriptor=[0.0] * 6, loss_trace=[0.5, 0.1],
                          anchor_state=[0.0, 0.0, 0.0, *GOOD], start_config=GOOD, episode_length=2)
    req = ConsultTeacher.Request(round_index=1, attempt=1, j_max=5, target_mode_size=2,
                                 target_severity=0.5, prescription=PrescriptionMsg(kind="SELECT"),
                                 cited=[cited])
    for name, value in fields.items():
        setattr(req, name, value)
    return req


@pytest.mark.parametrize("fields, says", [
    ({"j_max": 0}, "j_max must be in [1, 100]"),  # W7
    ({"attempt": 2**32 - 1}, "attempt must be in [1, j_max = 5]"),
    ({"target_severity": float("nan")}, "target_severity must be finite"),
    ({"cited": []}, "cited is empty"),
    ({"prescription": PrescriptionMsg(kind="GUESS")}, "prescription.kind must be SELECT"),
    ({"edit_refused": "e" * 1_000_000}, "edit_refused has 1000000 characters"),
    ({"context_episode_ids": list(range(100_001))}, "context_episode_ids holds 100001 ids"),
])
def test_a_consult_the_teacher_could_not_be_shown_is_refused(fields, says):
    task = make_task("gridworld")
    validate.consult_request(_consult_request(), task)  # the well-formed one passes
    with pytest.raises(ValueError, match=re.escape(says)):
        validate.consult_request(_consult_request(**fields), task)
    bad_start = _consult_request()
    bad_start.cited[0].start_config = [9.0] * 10
    with pytest.raises(ValueError):
        validate.consult_request(bad_start, task)
