"""Prescribe: proposal -> concrete configuration -> checks -> accept, or fall back (eq:verify).

A prescriber (the deterministic rule, a language model, a teacher) proposes; this module
decodes the proposal against the round's evidence, runs the verifier (the constraint
store's symbolic checks and the solvability screen), feeds every rejection reason back to
the next attempt, and after J_max rejections falls back to the nearest untried failure of
the target mode. Rejected proposals never reach the expert and cost no budget.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Protocol
from collections.abc import Callable, Sequence

import numpy as np

from diseil_ros.core.coverage import CoverageRecord
from diseil_ros.core.types import EPISODE_ID_MAX, Failure, FailureMode, Partition, Start


class Kind(str, Enum):
    """What a prescription hands the expert; its value is what summaries and messages hold
    (and what it prints as)."""

    SELECT = "SELECT"  # restore a cited failure's anchored state; the expert continues from t*
    BRIDGE = "BRIDGE"  # a new start configuration built from >= 2 cited failures
    FALLBACK = "FALLBACK"  # nearest untried failure after J_max rejections
    QUERY = "QUERY"  # a query gate fired: the expert takes over the episode at that state
    STATES = "STATES"  # STAGGER: the expert labels single states, no rollout

    def __str__(self) -> str:
        return self.value

    def __format__(self, spec: str) -> str:
        return format(self.value, spec)


class Rejected(Exception):
    """A proposal or a start that a check refused: ``check`` names the check (parse,
    citation, shape, workspace, reachability, valid_path, solved, simulator, teacher),
    ``reason`` says why in words. Raised by decoding and by a screen that cannot build the
    start; any other exception inside a check is a bug and is not recorded as a rejection.
    A teacher's decline also names the teacher and the seconds the decision took."""

    def __init__(self, check: str, reason: str, teacher: str = "", seconds: float = 0.0) -> None:
        super().__init__(check, reason)
        self.check, self.reason, self.teacher, self.seconds = check, reason, teacher, seconds

    def __str__(self) -> str:
        return f"{self.check}: {self.reason}"


class ProposalError(ValueError):
    """A prescriber could not produce a decodable proposal (e.g. an unparsable reply)."""


@dataclass(frozen=True)
class Proposal:
    kind: Kind
    cited: tuple[int, ...]  # episode ids from the context set
    config: tuple[float, ...] | None = None  # BRIDGE only: the proposed start configuration
    confidence: int | None = None  # 0-100 when the prescriber reports one
    rationale: str = ""


class _StartFields:
    """Read-only views of ``start`` for the records that carry one."""

    start: Start

    @property
    def config(self) -> np.ndarray:
        return self.start.config

    @property
    def from_anchor(self) -> bool:
        return self.start.from_anchor

    @property
    def anchor_state(self) -> np.ndarray | None:
        return self.start.anchor_state

    @property
    def anchor_step(self) -> int:
        return self.start.anchor_step


@dataclass(frozen=True)
class Candidate(_StartFields):
    """A decoded proposal: what the expert would be asked to do."""

    kind: Kind
    cited: tuple[int, ...]
    start: Start
    rationale: str = ""  # the proposal's, shown to a teacher consulted on the candidate
    teacher_edit: TeacherEdit | None = None  # what a consulted teacher did to the start


@dataclass(frozen=True)
class TeacherEdit:
    """A consulted teacher's work on a proposal's start: who edited it and from which start
    (empty when they accepted the proposal as it was), and each edit a check refused."""

    edited_by: str = ""
    proposed: tuple[float, ...] | None = None  # the proposal's configuration, before the edit
    refused: tuple[str, ...] = ()  # "check: reason" of each refused edit, in order


@dataclass(frozen=True)
class Rejection:
    attempt: int  # j, 1-based
    check: str  # parse, citation, shape, workspace, reachability, valid_path, solved
    reason: str
    kind: Kind | None = None
    cited: tuple[int, ...] = ()
    config: tuple[float, ...] | None = None
    teacher: str = ""  # check teacher: who declined
    seconds: float = 0.0  # check teacher: the seconds from the proposal shown to the decline


def declined_seconds(prescription: Prescription) -> float:
    """The teacher's seconds on the proposals of this prescription they declined."""
    return float(sum(r.seconds for r in prescription.rejected if r.check == "teacher"))


@dataclass
class PrescriptionRequest:
    """What a prescriber sees: the preselected target, its context set, the constraints."""

    round_index: int
    target: FailureMode
    context: list[Failure]  # S, in context-set order
    failures: list[Failure]  # the whole round
    partition: Partition
    config_length: int
    bridging_allowed: bool = True
    target_label: str | None = None  # set by a prescriber that labels the failures
    coverage: CoverageRecord = field(default_factory=CoverageRecord)  # what D demonstrates
    target_reason: str = ""  # why the target was chosen (Allocation.target_reason)


@dataclass
class Prescription(_StartFields):
    """The round's accepted request to the expert, with every rejected attempt before it.
    Every method produces one: DISEIL's loop, a control's chosen failure, a gate's query."""

    kind: Kind
    cited: tuple[int, ...]
    start: Start
    prescriber: str
    rejected: list[Rejection] = field(default_factory=list)
    confidence: int | None = None
    rationale: str = ""  # the prescriber's: why this start for the target mode
    target_label: str | None = None  # the target mode's majority root-cause label
    target_reason: str = ""  # why the target mode (Allocation.target_reason)
    teacher_edit: TeacherEdit | None = None  # a consulted teacher's edits (acquisition.teacher)


class Prescriber(Protocol):
    name: str

    def propose(self, request: PrescriptionRequest, feedback: Sequence[Rejection]) -> Proposal:
        """Return a proposal, or raise ProposalError; ``feedback`` holds a^(1..j-1)."""


Verdict = Rejected | Candidate | None
"""A check's answer: None accepts the candidate, a Rejected names the check and the
reason, a Candidate accepts that one in its place (a teacher's edited start, which has
passed the same checks)."""

Verifier = Callable[[Candidate], Verdict]

StoreCheck = Callable[[np.ndarray], "tuple[str, str] | None"]


def verify_candidate(candidate: Candidate, store_check: StoreCheck | None,
                     solves: Callable[[Candidate], bool],
                     deterministic_policy: bool = False) -> Verdict:
    """eq:verify for one candidate: V_K, then the solvability screen.

    ``store_check`` is the constraint store's V_K (None under A6, the store removed);
    ``solves`` rolls the current policy out from the candidate (its start, or its anchor
    for SELECT from t*). A configuration the simulator cannot build raises Rejected
    (check ``simulator``), and that refusal is the rejection, so A6 still never hands the expert an impossible
    start.

    A SELECT cites a failure of this round, recorded under the current policy from the
    same anchored state to the same horizon (a teacher's edit of its start is screened like
    any new start). When that policy acts deterministically
    (``deterministic_policy``: the greedy MLP / CNN) the screen would replay the recorded
    episode, so its answer is already known, not solved, and no rollout is spent on it.
    A sampling policy (diffusion) may succeed on a second try, so its SELECTs are screened.
    """
    verdict = store_check(candidate.config) if store_check is not None else None
    if verdict is not None:
        return Rejected(*verdict)
    if deterministic_policy and candidate.kind is Kind.SELECT and candidate.from_anchor:
        return None
    try:
        solved = solves(candidate)
    except Rejected as err:
        return err
    if solved:
        where = f"from t*={candidate.anchor_step}" if candidate.from_anchor else "from this start"
        return Rejected("solved", f"the current policy already solves this configuration "
                        f"{where}; a demonstration there teaches nothing")
    return None


def decode(proposal: Proposal, request: PrescriptionRequest) -> Candidate:
    """Turn a proposal into a concrete configuration; raise Rejected(check, reason)."""
    by_id = {f.episode_id: f for f in request.context}
    cited = tuple(int(c) for c in proposal.cited)
    unknown = [c for c in cited if c not in by_id]
    if unknown:
        raise _reject("citation", f"episode(s) {unknown} are not in the cited context set "
                      f"{sorted(by_id)}")
    if len(set(cited)) != len(cited):
        raise _reject("citation", f"episode ids repeat in {list(cited)}")
    if proposal.kind is Kind.SELECT:
        if len(cited) != 1:
            raise _reject("citation", f"SELECT cites exactly one episode, got {len(cited)}")
        failure = by_id[cited[0]]
        return Candidate(Kind.SELECT, cited, Start.at(failure))
    if proposal.kind is Kind.BRIDGE:
        if not request.bridging_allowed:
            raise _reject("citation", "BRIDGE is not offered for this task; use SELECT")
        if len(cited) < 2:
            raise _reject("citation", f"BRIDGE cites two or more episodes, got {len(cited)}")
        if proposal.config is None:
            raise _reject("shape", "BRIDGE needs a proposed start configuration")
        config = np.asarray(proposal.config, float)
        if config.shape != (request.config_length,) or not np.all(np.isfinite(config)):
            raise _reject("shape", f"a configuration has {request.config_length} finite values, "
                          f"got shape {config.shape}")
        return Candidate(Kind.BRIDGE, cited, Start(config))
    raise _reject("parse", f"a prescriber proposes SELECT or BRIDGE, not {proposal.kind}")


def _reject(check: str, reason: str) -> Rejected:
    return Rejected(check, reason)


def nearest_untried(request: PrescriptionRequest, tried: set[int]) -> Failure:
    """The fallback: the failure nearest the target's centroid not yet tried this round.

    Distances are in standardized descriptor space. Members of the target mode come
    first; when all of them were tried the whole round is searched, and when every
    failure was tried the nearest member of the target is used anyway (it is still a
    recorded failure, so the demonstration is valid).
    """
    z = request.partition.standardized
    centre = request.target.standardized_centroid
    def distance(i: int) -> tuple[float, int]:
        return float(np.linalg.norm(z[i] - centre)), i
    for pool in (request.target.members, range(len(request.failures))):
        untried = [i for i in pool if request.failures[i].episode_id not in tried]
        if untried:
            return request.failures[min(untried, key=distance)]
    return request.failures[min(request.target.members, key=distance)]


def prescribe(prescriber: Prescriber, request: PrescriptionRequest, verify: Verifier,
              j_max: int = 5) -> Prescription:
    """Run the propose-verify-revise loop of eq:verify for one round."""
    if j_max < 1:
        raise ValueError(f"J_max must be >= 1, got {j_max}")
    rejected: list[Rejection] = []
    tried: set[int] = set()
    for attempt in range(1, j_max + 1):
        try:
            proposal = prescriber.propose(request, list(rejected))
        except ProposalError as err:
            rejected.append(Rejection(attempt, "parse", str(err)))
            continue
        kind, cited = proposal.kind, tuple(int(c) for c in proposal.cited)
        if any(not 0 <= c <= EPISODE_ID_MAX for c in cited):
            rejected.append(Rejection(attempt, "citation", "cites an episode id outside "
                                      f"0..{EPISODE_ID_MAX}: no such episode", kind))
            continue
        config = tuple(proposal.config) if proposal.config is not None else None
        try:
            candidate = decode(proposal, request)
        except Rejected as err:
            rejected.append(Rejection(attempt, err.check, err.reason, kind, cited, config))
            continue
        config = tuple(float(v) for v in candidate.config)
        candidate = replace(candidate, rationale=proposal.rationale)
        if candidate.kind is Kind.SELECT:
            tried.update(candidate.cited)
        verdict = verify(candidate)
        if isinstance(verdict, Rejected):
            rejected.append(Rejection(attempt, verdict.check, verdict.reason, kind, cited, config,
                                      verdict.teacher, verdict.seconds))
            continue
        if verdict is not None:
            candidate = verdict
        return Prescription(candidate.kind, candidate.cited, candidate.start, prescriber.name,
                            rejected, proposal.confidence, proposal.rationale,
                            request.target_label, request.target_reason, candidate.teacher_edit)
    failure = nearest_untried(request, tried)
    return Prescription(Kind.FALLBACK, (failure.episode_id,), Start.at(failure),
                        prescriber.name, rejected, rationale=(
                            f"no proposal was accepted in J_max = {j_max} attempts: the "
                            "failure nearest the target mode's centre not yet tried"),
                        target_label=request.target_label, target_reason=request.target_reason)


class RepresentativePrescriber:
    """The paper's deterministic rule (A4): SELECT the target mode's representative.

    On a rejection it moves to the next failure of the context set, in context order,
    so the feedback loop still means something for a deterministic prescriber.
    """

    name = "representative"

    def propose(self, request: PrescriptionRequest, feedback: Sequence[Rejection]) -> Proposal:
        refused = {c for r in feedback for c in r.cited}
        for failure in request.context:
            if failure.episode_id not in refused:
                return Proposal(Kind.SELECT, (failure.episode_id,),
                                rationale="representative of the target mode"
                                if failure is request.context[0] else "next cited failure")
        raise ProposalError("every cited failure of the target mode was rejected")
