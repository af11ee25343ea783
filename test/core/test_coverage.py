"""The coverage record and the deterministic SELECT/BRIDGE rule (core.coverage, core.bridge),
on hand-built requests whose distances are worked out by hand in each test."""
import numpy as np
import pytest

from diseil_ros.core.bridge import CoveragePrescriber
from diseil_ros.core.coverage import CoverageRecord
from diseil_ros.core.prescribe import (Kind, ProposalError, PrescriptionRequest, Rejection,
                                       prescribe)
from diseil_ros.core.types import Failure, Partition

from .helpers import mode


def test_gaps_are_nearest_distances_in_the_standardized_space():
    record = CoverageRecord()
    record.add([[0.0, 0.0], [4.0, 0.0]])
    record.add(np.array([[0.0, 6.0]]))
    assert len(record) == 3
    mean, scale = np.array([0.0, 0.0]), np.array([2.0, 3.0])
    # standardized coverage: (0, 0), (2, 0), (0, 2)
    gaps = record.gaps(np.array([[1.0, 0.0], [0.0, 1.0], [3.0, 4.0], [2.0, 0.0]]), mean, scale)
    # (3, 4): 5 from (0, 0), hypot(1, 4) from (2, 0), hypot(3, 2) from (0, 2)
    assert gaps == pytest.approx([1.0, 1.0, np.hypot(3.0, 2.0), 0.0])


def test_an_empty_record_covers_nothing_and_bad_rows_are_refused():
    record = CoverageRecord()
    assert np.isinf(record.gaps(np.zeros((2, 3)), np.zeros(3), np.ones(3))).all()
    record.add(np.zeros((0, 3)))
    assert len(record) == 0
    record.add(np.ones((2, 3)))
    with pytest.raises(ValueError, match="3 values"):
        record.add(np.ones((1, 4)))
    with pytest.raises(ValueError, match="non-finite"):
        record.add([[np.nan, 0.0, 0.0]])
    assert len(record) == 2


def _failure(episode_id: int, z: float, config: tuple[float, ...]) -> Failure:
    """A failure whose one-value descriptor is ``z`` (mean 0, scale 1: z is standardized);
    its anchored state carries z, which the test's bridge construction reads."""
    return Failure(episode_id=episode_id, start_config=np.asarray(config, float),
                   loss_trace=np.array([0.0, 1.0, 0.5]), t_star=1, crossed=True,
                   anchor_state=np.array([z]), descriptor=np.array([z]), episode_length=3)


def _request(zs: list[float], covered: list[float], bridging: bool = True) -> PrescriptionRequest:
    failures = [_failure(10 + i, z, (100.0 + i,)) for i, z in enumerate(zs)]
    target = mode(0, list(range(len(zs))), [0.0], 1.0)
    part = Partition([target], np.array(zs)[:, None], mean=np.zeros(1), scale=np.ones(1),
                     k=1, clustered=True, silhouette=0.5)
    coverage = CoverageRecord()
    coverage.add(np.array(covered)[:, None])
    return PrescriptionRequest(1, target, failures, failures, part, config_length=1,
                               bridging_allowed=bridging, coverage=coverage)


def _midpoint_bridges(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """One new start halfway between two failures, its configuration its descriptor."""
    return np.array([[(first[0] + second[0]) / 2]])


def _rule(admits=lambda config: True) -> CoveragePrescriber:
    return CoveragePrescriber(_midpoint_bridges, lambda config: np.asarray(config, float),
                              admits)


def test_a_spread_mode_in_covered_territory_bridges():
    # failures at z = 0, 4, 8 and D covering 0, 4, 8 exactly: every SELECT has gap 0.
    # Bridges: (10, 11) -> 2, (10, 12) -> 4 (covered, dropped? no: gap 0), (11, 12) -> 6;
    # gaps 2, 0, 2: the first bridge of the two at gap 2 wins.
    request = _request([0.0, 4.0, 8.0], covered=[0.0, 4.0, 8.0])
    options = _rule().options(request)
    assert [(o.kind, o.cited, o.gap) for o in options[:2]] == [
        (Kind.BRIDGE, (10, 11), 2.0), (Kind.BRIDGE, (11, 12), 2.0)]
    proposal = _rule().propose(request, [])
    assert proposal.kind is Kind.BRIDGE and proposal.cited == (10, 11)
    assert proposal.config == (2.0,)


def test_a_tight_mode_selects_its_least_covered_failure():
    # failures at 0, 1, 2; D covers -3 only: SELECT gaps 3, 4, 5; bridges 0.5, 1, 1.5 have
    # gaps 3.5, 4, 4.5, all below the SELECT of episode 12 at 5.
    request = _request([0.0, 1.0, 2.0], covered=[-3.0])
    first = _rule().options(request)[0]
    assert (first.kind, first.cited, first.gap) == (Kind.SELECT, (12,), 5.0)


def test_ties_go_to_select_and_an_empty_record_is_the_representative():
    request = _request([0.0, 4.0, 8.0], covered=[])
    proposal = _rule().propose(request, [])
    assert proposal.kind is Kind.SELECT and proposal.cited == (10,)
    assert "nothing demonstrated yet" in proposal.rationale
    # equal gaps (D at 2: SELECT 10 -> 2, bridge (10, 11) at 2 -> 0, SELECT 11 -> 2)
    request = _request([0.0, 4.0], covered=[2.0])
    assert _rule().propose(request, []).cited == (10,)


def test_no_bridge_without_bridging_or_when_the_store_refuses():
    request = _request([0.0, 4.0, 8.0], covered=[0.0, 4.0, 8.0], bridging=False)
    assert {o.kind for o in _rule().options(request)} == {Kind.SELECT}
    request = _request([0.0, 4.0, 8.0], covered=[0.0, 4.0, 8.0])
    refused_at_2 = _rule(admits=lambda config: config[0] != 2.0)
    options = refused_at_2.options(request)
    assert all(o.config != (2.0,) for o in options)
    assert options[0].cited == (11, 12) and options[0].config == (6.0,)


def test_rejections_walk_down_the_ranking_then_run_out():
    request = _request([0.0, 4.0, 8.0], covered=[0.0, 4.0, 8.0])
    rule = _rule()
    feedback = [Rejection(1, "solved", "x", Kind.BRIDGE, (10, 11), (2.0,))]
    assert rule.propose(request, feedback).config == (6.0,)
    every = [Rejection(j, "solved", "x", o.kind, o.cited, o.config)
             for j, o in enumerate(rule.options(request), 1)]
    with pytest.raises(ProposalError, match="every SELECT and BRIDGE"):
        rule.propose(request, every)


def test_every_bridge_it_emits_passes_the_store(grid_store, gridworld):
    """Through the prescription loop on GridWorld: the accepted BRIDGE's start passes the
    store's checks."""
    from diseil_ros.tasks.gridworld import GridWorld

    task = GridWorld(grid_store)
    configs = task.sample_configs(np.random.default_rng(3), 3)
    failures = []
    for i, config in enumerate(configs):
        anchor = task.anchor(task.reset(config[None]))[0]
        failures.append(Failure(episode_id=i, start_config=config, loss_trace=np.ones(3),
                                t_star=0, crossed=True, anchor_state=anchor,
                                descriptor=task.descriptor(anchor, 0, 3), episode_length=3))
    z = np.array([f.descriptor for f in failures])
    target = mode(0, [0, 1, 2], z.mean(axis=0), 1.0)
    part = Partition([target], z, mean=np.zeros(6), scale=np.ones(6), k=1, clustered=True,
                     silhouette=0.5)
    coverage = CoverageRecord()
    coverage.add(z)  # every failure's own state is covered: a bridge is ahead
    request = PrescriptionRequest(1, target, failures, failures, part, task.config_length,
                                  coverage=coverage)
    rule = CoveragePrescriber(task.bridge_starts, task.start_descriptor,
                              lambda config: task.checker.check(config) is None)
    bridges = [o for o in rule.options(request) if o.kind is Kind.BRIDGE]
    assert bridges and all(task.checker.check(np.array(o.config)) is None for o in bridges)
    result = prescribe(rule, request, lambda candidate: None)
    assert result.kind is Kind.BRIDGE and task.checker.check(result.config) is None


def test_the_rationale_names_the_chosen_gap_and_the_best_rivals():
    # failures at 0, 1, 2; D at -3: SELECT 12 gap 5, then bridge (11, 12) at 1.5 gap 4.5,
    # SELECT 11 gap 4, bridge (10, 12) at 1 gap 4, ... (6 options in all)
    request = _request([0.0, 1.0, 2.0], covered=[-3.0])
    assert _rule().propose(request, []).rationale == (
        "SELECT #12, a cited failure: the least-covered open option of the target mode "
        "(distance to the nearest demonstrated state 5.00); against BRIDGE #11+#12 4.50, "
        "SELECT #11 4.00, BRIDGE #10+#12 4.00 and 2 more")
    # with the first two refused the third leads and the refused are not rivals
    refused = [Rejection(1, "solved", "x", Kind.SELECT, (12,)),
               Rejection(2, "solved", "x", Kind.BRIDGE, (11, 12), (1.5,))]
    assert _rule().propose(request, refused).rationale.startswith("SELECT #11, a cited")
