"""The teacher as the prescription loop's last check (acquisition/teacher.py), by hand."""
import numpy as np

from diseil_ros.acquisition.teacher import ACCEPT, DECLINE, EDIT, TeacherAnswer, verify_with_teacher
from diseil_ros.core.prescribe import Candidate, Kind, Rejected
from diseil_ros.core.types import Start

PROPOSED = Candidate(Kind.BRIDGE, (3, 7), Start(np.array([1.0, 2.0])))
GOOD, BAD = Start(np.array([5.0, 5.0])), Start(np.array([9.0, 9.0]))


def store(candidate):  # refuses one configuration
    return Rejected("workspace", "outside") if candidate.config[0] == 9.0 else None


def teacher(*answers):
    asked = []

    def consult(candidate, refused):
        asked.append((tuple(candidate.config), refused))
        return answers[len(asked) - 1]

    return consult, asked


def test_accept_passes_the_candidate_and_decline_is_a_teacher_rejection():
    consult, asked = teacher(TeacherAnswer(ACCEPT))
    assert verify_with_teacher(store, consult)(PROPOSED) is None
    consult, _ = teacher(TeacherAnswer(DECLINE, "  too close to the wall "))
    verdict = verify_with_teacher(store, consult)(PROPOSED)
    assert (verdict.check, verdict.reason) == ("teacher", "too close to the wall")


def test_a_decline_says_who_declined_and_its_seconds_count_toward_a_seconds_budget():
    from diseil_ros.core.budget import Budget
    from diseil_ros.core.prescribe import Prescription, Rejection, declined_seconds
    from diseil_ros.core.records import RoundTimings

    consult, _ = teacher(TeacherAnswer(DECLINE, "no", teacher="ana", seconds=24.0))
    verdict = verify_with_teacher(store, consult)(PROPOSED)
    assert (verdict.teacher, verdict.seconds) == ("ana", 24.0)
    prescription = Prescription(Kind.SELECT, (3,), GOOD, "coverage", [
        Rejection(1, "teacher", "no", teacher="ana", seconds=24.0),
        Rejection(2, "workspace", "outside"),  # a store refusal takes no teacher's time
        Rejection(3, "teacher", "again no", teacher="ana", seconds=115.0)])
    assert declined_seconds(prescription) == 139.0
    timings = RoundTimings(shared_seconds=0, fit_seconds=0, expert_seconds=0, rollout_seconds=0,
                           method_seconds=0, teacher_seconds=30.0,
                           declined_seconds=declined_seconds(prescription))
    budget = Budget(200.0, "teacher_seconds")
    budget.spend(5, timings.teacher_spent)  # 30 s demonstrating + 139 s declining
    assert budget.spent == 169.0 and budget.remaining == 31.0


def test_a_store_refusal_never_reaches_the_teacher():
    consult, asked = teacher()
    bad = Candidate(Kind.BRIDGE, (3, 7), BAD)
    assert verify_with_teacher(store, consult)(bad).check == "workspace" and asked == []


def test_a_refused_edit_goes_back_with_its_reason_and_a_good_one_replaces_the_candidate():
    consult, asked = teacher(TeacherAnswer(EDIT, start=BAD), TeacherAnswer(EDIT, start=GOOD))
    edited = verify_with_teacher(store, consult)(PROPOSED)
    assert isinstance(edited, Candidate) and list(edited.config) == [5.0, 5.0]
    assert edited.cited == (3, 7) and edited.kind is Kind.BRIDGE
    assert asked == [((1.0, 2.0), ""), ((1.0, 2.0), "workspace: outside")]


def test_an_edited_start_records_who_edited_it_the_proposal_and_every_refused_edit():
    consult, _ = teacher(TeacherAnswer(EDIT, start=BAD, teacher="ana"),
                         TeacherAnswer(EDIT, start=GOOD, teacher="ana",
                                       refused_edits=("start: outside the grid",)))
    edited = verify_with_teacher(store, consult)(PROPOSED)
    assert edited.config.tolist() == [5.0, 5.0]
    edit = edited.teacher_edit
    assert edit.edited_by == "ana" and edit.proposed == (1.0, 2.0)
    # the store's refusal here, and the one the desk made before the second answer
    assert edit.refused == ("workspace: outside", "start: outside the grid")
    consult, _ = teacher(TeacherAnswer(EDIT, start=BAD), TeacherAnswer(ACCEPT))
    accepted = verify_with_teacher(store, consult)(PROPOSED)  # accepted as proposed at last
    assert accepted.config.tolist() == [1.0, 2.0]
    assert accepted.teacher_edit.edited_by == "" and accepted.teacher_edit.refused == (
        "workspace: outside",)
