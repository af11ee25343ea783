"""The teacher as the last check of the prescription loop (``expert: teacher``).

A proposal that passed the constraint store and the solvability screen is shown to the
teacher, who accepts it, declines it with a reason, or edits its start. A decline is a
rejected attempt with check ``teacher``, fed back to the prescriber like any other and
counted against J_max; it costs no demonstration. An edited start must pass the same
checks: a refused edit goes back to the teacher with the check and the reason, until the
teacher accepts, declines, or edits again.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from diseil_ros.core.prescribe import Candidate, Rejected, TeacherEdit, Verdict, Verifier
from diseil_ros.core.types import Start

ACCEPT, DECLINE, EDIT = "accept", "decline", "edit"


@dataclass(frozen=True)
class TeacherAnswer:
    verdict: str  # ACCEPT, DECLINE or EDIT
    reason: str = ""
    start: Start | None = None  # the edited start (EDIT)
    teacher: str = ""  # who answered
    seconds: float = 0.0  # from the proposal shown to the answer
    refused_edits: tuple[str, ...] = ()  # edits refused where the teacher answers (the desk)


Consult = Callable[[Candidate, str], TeacherAnswer]
"""Ask the teacher about a candidate; the second argument says why their previous edit was
refused (empty the first time)."""


def verify_with_teacher(verify: Verifier, consult: Consult) -> Verifier:
    """``verify``, then the teacher's answer (see the module docstring)."""

    def check(candidate: Candidate) -> Verdict:
        verdict = verify(candidate)
        if verdict is not None:
            return verdict
        refused = ""
        refusals: list[str] = []
        while True:
            answer = consult(candidate, refused)
            refusals += answer.refused_edits
            if answer.verdict == ACCEPT:  # the refused edits before it are recorded still
                return replace(candidate, teacher_edit=TeacherEdit(refused=tuple(refusals))) \
                    if refusals else None
            if answer.verdict == DECLINE:
                return Rejected("teacher", answer.reason.strip() or "declined by the teacher",
                                answer.teacher, answer.seconds)
            if answer.verdict != EDIT or answer.start is None:
                raise ValueError(f"a teacher answers accept, decline or edit with a start, "
                                 f"not {answer.verdict!r}")
            edited = Candidate(candidate.kind, candidate.cited, answer.start, candidate.rationale)
            outcome = verify(edited)
            if isinstance(outcome, Rejected):
                refused = f"{outcome.check}: {outcome.reason}"
                refusals.append(refused)
                continue
            return replace(edited, teacher_edit=TeacherEdit(
                answer.teacher or "teacher", tuple(float(v) for v in candidate.config),
                tuple(refusals)))

    return check
