"""The teacher's two services in the hostile request set (``hostile_requests.py``): each
case's ``build`` takes the relay's TeacherDesk and returns the response the relay gives:
AnswerTeacher from the desk's own handler, ConsultTeacher from the check the relay makes
before it publishes the request to the teacher."""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from diseil_ros.msg import FailureRecord, Prescription, Start, TeachingRequest
from diseil_ros.nodes import topics, validate
from diseil_ros.srv import AnswerTeacher, ConsultTeacher

from hostile_cases import ANCHOR, GOOD, HUGE, INF, NAN, Case, graph_cases

KEY = "k" * 64


def _consult(desk: Any, **fields: Any) -> Any:
    base = dict(round_index=1, attempt=1, j_max=5, prescription=Prescription(kind="SELECT"),
                target_mode_size=3, target_severity=1.0, context_episode_ids=[1],
                cited=[FailureRecord(episode_id=1, start_config=GOOD, anchor_state=ANCHOR,
                                     descriptor=[0.5] * 6, loss_trace=[0.5, 0.1],
                                     episode_length=2)])
    request = ConsultTeacher.Request(**{**base, **fields})
    response = ConsultTeacher.Response()
    try:  # what the relay's handler checks before it publishes the request to the teacher
        validate.consult_request(request, desk.task)
        response.ok = True
    except ValueError as err:
        response.ok, response.message = False, str(err)
    return response


def _answer(desk: Any, **fields: Any) -> Any:
    with desk.lock:  # a request stands open, as while a consult waits
        desk.request = TeachingRequest(request_id=desk.request.request_id + 1,
                                       phase=TeachingRequest.DECIDING, task="gridworld",
                                       prescription=Prescription(kind="SELECT"))
        desk.answer = None
        open_id = desk.request.request_id
    base = dict(request_id=open_id, credential=KEY, answer=AnswerTeacher.Request.ACCEPT,
                teacher="ana", reason="looks right")
    request = AnswerTeacher.Request(**{**base, **fields})
    return desk._answer(request, AnswerTeacher.Response())


def _desk_case(service: str, name: str, build: Callable[[Any], Any], expect: str) -> Case:
    srv = ConsultTeacher if service == "consult" else AnswerTeacher
    topic = topics.TEACHER_CONSULT if service == "consult" else topics.TEACHER_ANSWER
    return Case(service, name, srv, topic, build, expect)


def desk_cases() -> list[Case]:
    def cited(**fields: Any) -> FailureRecord:
        base = dict(episode_id=1, start_config=GOOD, anchor_state=ANCHOR, descriptor=[0.5] * 6,
                    loss_trace=[0.5, 0.1], episode_length=2)
        return FailureRecord(**{**base, **fields})

    consult = {
        "W7: j_max 0": (dict(j_max=0), "j_max"),
        "W7: attempt 2^32-1": (dict(attempt=2**32 - 1), "attempt"),
        "W7: target_severity nan": (dict(target_severity=NAN), "target_severity"),
        "target_severity -inf": (dict(target_severity=-INF), "target_severity"),
        "a cited failure off the grid": (dict(cited=[cited(start_config=[9.0] * 10)]),
                                         "outside"),
        "a 1 MB edit_refused": (dict(edit_refused="e" * HUGE), "edit_refused"),
        "an unknown prescription kind": (dict(prescription=Prescription(kind="GUESS")), "kind"),
        "attempt 0": (dict(attempt=0), "attempt"),
        "attempt past j_max": (dict(attempt=6), "attempt"),
        f"j_max {HUGE}": (dict(j_max=HUGE), "j_max"),
        f"{HUGE} context episodes": (dict(context_episode_ids=list(range(HUGE))), "context"),
        "a cited failure with a non-finite descriptor": (dict(cited=[cited(descriptor=[NAN] * 6)]),
                                                         "finite"),
    }
    answer = {
        "W8: a 1 MB reason": (dict(reason="x" * HUGE), "2000 characters"),
        "W8: a 1 MB name": (dict(teacher="n" * HUGE), "64 characters"),
        "W9: ESC in the name": (dict(teacher="ana\x1b[2J"), "control"),
        "W9: a right-to-left override": (dict(teacher="ana\u202egnp.exe"), "direction"),
        "W9: <script> in the name": (dict(teacher="<script>alert(1)</script>"), "teacher"),
        "no credential": (dict(credential=""), "credential"),
        "a wrong credential": (dict(credential="x" * 64), "credential"),
        "an unknown answer": (dict(answer="MAYBE"), "answer"),
        "a request that is not open": (dict(request_id=2**32 - 1), "not open"),
        "an edit to a non-finite start": (dict(answer=AnswerTeacher.Request.EDIT,
                                              start=Start(config=[NAN] * 10)), "refused"),
        "an edit to a start off the grid": (dict(answer=AnswerTeacher.Request.EDIT,
                                                start=Start(config=[9.0] * 10)), "refused"),
        "an edit with no start": (dict(answer=AnswerTeacher.Request.EDIT), "refused"),
        "a null byte in the reason": (dict(reason="fine\x00"), "control"),
        "a name of spaces only": (dict(teacher="   "), "teacher"),
    }
    return ([_desk_case("consult", name, lambda d, f=fields: _consult(d, **f), expect)
             for name, (fields, expect) in consult.items()]
            + [_desk_case("answer", name, lambda d, f=fields: _answer(d, **f), expect)
               for name, (fields, expect) in answer.items()])


assert len({(c.service, c.name) for c in graph_cases() + desk_cases()}) == \
    len(graph_cases()) + len(desk_cases()), "case names repeat"
