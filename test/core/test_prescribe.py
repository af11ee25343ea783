import numpy as np
import pytest

from diseil_ros.core.prescribe import (Candidate, Kind, Proposal, ProposalError,
                                       PrescriptionRequest, Rejected, RepresentativePrescriber,
                                       prescribe, verify_candidate)
from diseil_ros.core.types import Start

from .helpers import failure, mode, partition

BRIDGE_CONFIG = (0, 0, 4, 4, 2, 0, 2, 1, 2, 2)


def make_request(bridging: bool = True) -> PrescriptionRequest:
    # failures 0..3 in the target mode (standardized 1-D positions 0, 1, 2, 5), 4 elsewhere
    fails = [failure(10 + i, [x]) for i, x in enumerate([0.0, 1.0, 2.0, 5.0, 9.0])]
    target = mode(0, [0, 1, 2, 3], [2.0], 1.0, rep=2)
    other = mode(1, [4], [9.0], 1.0)
    part = partition([target, other], standardized=[[0.0], [1.0], [2.0], [5.0], [9.0]])
    context = [fails[2], fails[1], fails[3]]
    return PrescriptionRequest(3, target, context, fails, part, config_length=10,
                               bridging_allowed=bridging)


class Scripted:
    """Replays a fixed list of proposals (or exceptions) and records the feedback it saw."""

    name = "scripted"

    def __init__(self, *items):
        self.items = list(items)
        self.seen: list[int] = []

    def propose(self, request, feedback):
        self.seen.append(len(feedback))
        item = self.items.pop(0) if len(self.items) > 1 else self.items[0]
        if isinstance(item, Exception):
            raise item
        return item


def accept_all(candidate):
    return None


def test_select_is_accepted_and_restores_the_anchor():
    result = prescribe(RepresentativePrescriber(), make_request(), accept_all)
    assert result.kind is Kind.SELECT and result.cited == (12,)
    assert result.from_anchor and result.anchor_step == 2
    assert np.array_equal(result.anchor_state, [12.0]) and result.rejected == []


def test_rejection_reasons_are_fed_back_and_j_max_falls_back():
    prescriber = Scripted(Proposal(Kind.SELECT, (12,)))
    result = prescribe(prescriber, make_request(), lambda c: Rejected("solved", "already solved"), j_max=5)
    assert prescriber.seen == [0, 1, 2, 3, 4]
    assert [r.attempt for r in result.rejected] == [1, 2, 3, 4, 5]
    assert all(r.check == "solved" and r.reason == "already solved" for r in result.rejected)
    # fallback: nearest untried member to the centroid (2.0); 12 was tried -> 11 or 13 (both 1 away) -> 11
    assert result.kind is Kind.FALLBACK and result.cited == (11,) and result.from_anchor


def test_fallback_leaves_the_target_mode_only_when_all_of_it_was_tried():
    class Walker:
        name = "walker"
        def propose(self, request, feedback):
            order = [12, 11, 13, 10]
            return Proposal(Kind.SELECT, (order[len(feedback)],))
    request = make_request()
    request.context = request.failures[:4]
    result = prescribe(Walker(), request, lambda c: Rejected("solved", "no"), j_max=4)
    assert result.kind is Kind.FALLBACK and result.cited == (14,)


def test_representative_prescriber_walks_the_context_set():
    seen = []
    def verify(candidate):
        seen.append(candidate.cited)
        return Rejected("solved", "no") if len(seen) < 3 else None
    result = prescribe(RepresentativePrescriber(), make_request(), verify)
    assert seen == [(12,), (11,), (13,)] and result.cited == (13,)
    assert len(result.rejected) == 2


def test_representative_prescriber_runs_out_and_says_why():
    result = prescribe(RepresentativePrescriber(), make_request(),
                       lambda c: Rejected("solved", "no"), j_max=5)
    assert [r.check for r in result.rejected] == ["solved"] * 3 + ["parse"] * 2
    assert result.kind is Kind.FALLBACK


@pytest.mark.parametrize("proposal,check", [
    (Proposal(Kind.SELECT, (99,)), "citation"),  # not in the context set
    (Proposal(Kind.SELECT, (14,)), "citation"),  # in the round, but not cited
    (Proposal(Kind.SELECT, (12, 11)), "citation"),
    (Proposal(Kind.BRIDGE, (12,), BRIDGE_CONFIG), "citation"),  # BRIDGE with one id
    (Proposal(Kind.BRIDGE, (12, 12), BRIDGE_CONFIG), "citation"),
    (Proposal(Kind.BRIDGE, (12, 11)), "shape"),
    (Proposal(Kind.BRIDGE, (12, 11), (1.0, 2.0)), "shape"),
    (Proposal(Kind.BRIDGE, (12, 11), (float("nan"),) * 10), "shape"),
])
def test_malformed_proposals_are_rejected_before_any_check(proposal, check):
    called = []
    result = prescribe(Scripted(proposal), make_request(),
                       lambda c: called.append(c) or None, j_max=2)
    assert called == [] and result.kind is Kind.FALLBACK
    assert [r.check for r in result.rejected] == [check, check]


def test_an_id_past_uint32_is_a_citation_rejection_that_can_be_recorded():
    # any prescriber: an id that no FailureRecord could carry is refused before decoding, and
    # the rejection keeps no id the Prescription message (uint32) could not hold
    result = prescribe(Scripted(Proposal(Kind.SELECT, (2**32,))), make_request(), accept_all,
                       j_max=2)
    assert [(r.check, r.cited) for r in result.rejected] == [("citation", ())] * 2
    assert result.kind is Kind.FALLBACK


def test_unparsable_replies_are_recorded():
    result = prescribe(Scripted(ProposalError("no decision line")), make_request(), accept_all, j_max=3)
    assert [r.reason for r in result.rejected] == ["no decision line"] * 3
    assert result.kind is Kind.FALLBACK


def test_bridge_is_accepted_as_a_new_start():
    prescriber = Scripted(Proposal(Kind.BRIDGE, (12, 13), BRIDGE_CONFIG, confidence=70))
    result = prescribe(prescriber, make_request(), accept_all)
    assert result.kind is Kind.BRIDGE and not result.from_anchor
    assert np.array_equal(result.config, BRIDGE_CONFIG) and result.confidence == 70


def test_bridge_not_offered_is_rejected():
    prescriber = Scripted(Proposal(Kind.BRIDGE, (12, 13), BRIDGE_CONFIG),
                          Proposal(Kind.SELECT, (12,)))
    result = prescribe(prescriber, make_request(bridging=False), accept_all)
    assert result.kind is Kind.SELECT and result.rejected[0].check == "citation"


def test_a_rejected_then_revised_proposal():
    prescriber = Scripted(Proposal(Kind.BRIDGE, (12, 13), BRIDGE_CONFIG), Proposal(Kind.SELECT, (11,)))
    verdicts = iter([Rejected("valid_path", "no path"), None])
    result = prescribe(prescriber, make_request(), lambda c: next(verdicts))
    assert result.kind is Kind.SELECT and result.cited == (11,)
    assert result.rejected[0].check == "valid_path" and result.rejected[0].config == BRIDGE_CONFIG


def test_j_max_must_be_positive():
    with pytest.raises(ValueError, match="J_max"):
        prescribe(RepresentativePrescriber(), make_request(), accept_all, j_max=0)


def _candidate(from_anchor: bool) -> Candidate:
    start = Start(np.zeros(10), np.ones(3), 2) if from_anchor else Start(np.zeros(10))
    return Candidate(Kind.SELECT, (12,), start)


def _verdict(v):
    return None if v is None else (v.check, v.reason)


def test_verify_candidate_store_first_then_the_screen():
    rolled: list[bool] = []

    def solves(candidate):
        rolled.append(candidate.from_anchor)
        return candidate.from_anchor

    def refuses(candidate):
        raise Rejected("simulator", "the simulator refused: cube inside the table")

    def out_of_range(config):
        return ("workspace", "x outside [0, 4]")

    assert _verdict(verify_candidate(_candidate(True), out_of_range, solves)) == \
        ("workspace", "x outside [0, 4]")
    assert rolled == []  # a V_K rejection costs no rollout
    assert verify_candidate(_candidate(False), None, solves) is None
    check, reason = _verdict(verify_candidate(_candidate(True), accept_all, solves))
    assert check == "solved" and "from t*=2" in reason
    check, reason = _verdict(verify_candidate(_candidate(False), None, refuses))
    assert check == "simulator" and "cube inside the table" in reason
    with pytest.raises(ValueError):  # a bug inside a screen is not recorded as a rejection
        verify_candidate(_candidate(False), None, lambda c: int("x"))


def test_a_select_under_a_deterministic_policy_is_not_rolled_out_again():
    rolled: list[Kind] = []

    def solves(candidate):
        rolled.append(candidate.kind)
        return True

    select = _candidate(True)
    bridge = Candidate(Kind.BRIDGE, (12, 13), Start(np.zeros(10)))
    # the recorded failure is the screen's answer: accepted without a rollout
    assert verify_candidate(select, accept_all, solves, deterministic_policy=True) is None
    assert rolled == []
    # the store still decides first
    assert _verdict(verify_candidate(select, lambda c: ("workspace", "out"), solves,
                                     deterministic_policy=True)) == ("workspace", "out")
    # a BRIDGE start was never rolled out, and a sampling policy may succeed the second time
    assert verify_candidate(bridge, accept_all, solves, deterministic_policy=True).check == "solved"
    assert verify_candidate(select, accept_all, solves).check == "solved"
    assert rolled == [Kind.BRIDGE, Kind.SELECT]
