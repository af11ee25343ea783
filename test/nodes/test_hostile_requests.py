"""Hostile service requests (issue 19): each is refused with ``ok: false`` naming what is
wrong, and the node answers a valid request afterwards. Each of these crashed, hung or
poisoned a node at 46b87cb."""
import copy
import math

import pytest

from diseil_ros.msg import FailureRecord
from diseil_ros.nodes import topics
from diseil_ros.nodes.services import call

from .test_services import GOOD, _client, _demo, graph  # noqa: F401  (the module's graph)

NAN, INF = math.nan, math.inf


def _with(demo, **fields):
    out = copy.deepcopy(demo)
    for name, value in fields.items():
        setattr(out, name, value)
    return out


@pytest.mark.parametrize("action", [99.0, -1.0, NAN, INF])
def test_the_policy_refuses_actions_outside_the_action_space(graph, action):  # noqa: F811
    from diseil_ros.srv import Fit, TrajectoryLoss

    node, children = graph
    demo = _demo(node)
    bad = _with(demo, actions=[action] + list(demo.actions)[1:])
    fit = _client(node, Fit, topics.FIT)
    res = call(fit, Fit.Request(seed=1, reset_dataset=False, demonstrations=[bad]), 30)
    assert not res.ok and "actions" in res.message
    res = call(_client(node, TrajectoryLoss, topics.TRAJECTORY_LOSS),
               TrajectoryLoss.Request(trajectory=bad), 30)
    assert not res.ok and "actions" in res.message
    assert call(fit, Fit.Request(seed=1, reset_dataset=True, demonstrations=[demo]), 60).ok
    assert children.dead() is None


def test_the_policy_refuses_poisoned_empty_or_oversized_demonstrations(graph):  # noqa: F811
    from diseil_ros.srv import Fit

    node, children = graph
    demo = _demo(node)
    fit = _client(node, Fit, topics.FIT)
    assert call(fit, Fit.Request(seed=1, reset_dataset=True, demonstrations=[demo]), 60).ok
    poisoned = _with(demo, state=[NAN] * len(demo.state))
    res = call(fit, Fit.Request(seed=1, reset_dataset=False, demonstrations=[poisoned]), 30)
    assert not res.ok and "not finite" in res.message
    empty = _with(demo, length=0, state=[], actions=[], expert_steps=0)
    res = call(fit, Fit.Request(seed=1, reset_dataset=False, demonstrations=[empty]), 30)
    assert not res.ok and "at least one step" in res.message
    steps = 10**6 // demo.state_dim
    huge = _with(demo, length=steps, state=[0.0] * (steps * demo.state_dim),
                 actions=[0.0] * steps, expert_steps=steps)
    res = call(fit, Fit.Request(seed=1, reset_dataset=False, demonstrations=[huge]), 60)
    assert not res.ok and "exceeds" in res.message
    good = call(fit, Fit.Request(seed=2, reset_dataset=False, demonstrations=[demo]), 60)
    assert good.ok and math.isfinite(good.eta) and good.dataset_demonstrations == 2
    assert children.dead() is None


@pytest.mark.parametrize("timeout", [NAN, INF, 1e9, -1.0])
def test_the_failure_monitor_refuses_unbounded_waits(graph, timeout):  # noqa: F811
    from diseil_ros.srv import GetFailures

    node, children = graph
    client = _client(node, GetFailures, topics.GET_FAILURES)
    res = call(client, GetFailures.Request(rollout_id=5, eta=0.1, run_length=2,
                                           episode_ids=[0], timeout_s=timeout), 10)
    assert not res.ok and "timeout_s" in res.message
    res = call(client, GetFailures.Request(rollout_id=5, eta=0.1, run_length=2,
                                           episode_ids=[0], timeout_s=0.2), 10)
    assert not res.ok and "unknown" in res.message  # still serving
    assert children.dead() is None


def test_the_failure_monitor_answers_an_unknown_rollout_at_once(graph):  # noqa: F811
    """H2: a long wait for a rollout nothing was heard of is refused after a short grace,
    not held for the whole timeout (the call's 60 s is the hang guard)."""
    from diseil_ros.srv import GetFailures

    node, children = graph
    client = _client(node, GetFailures, topics.GET_FAILURES)
    res = call(client, GetFailures.Request(rollout_id=987_654, eta=0.1, run_length=2,
                                           episode_ids=[0], timeout_s=599.0), 60)
    assert not res.ok and "rollout 987654 is unknown" in res.message
    assert children.dead() is None


def test_sim_bridge_refuses_episode_ids_past_uint32(graph):  # noqa: F811
    from diseil_ros.srv import Rollout

    node, children = graph
    rollout = _client(node, Rollout, topics.ROLLOUT)
    res = call(rollout, Rollout.Request(rollout_id=11, purpose="heldout", controller="policy",
                                        first_episode_id=2**32 - 1, config_length=10,
                                        configs=[float(v) for v in GOOD] * 2), 30)
    assert not res.ok and "overflow" in res.message
    res = call(rollout, Rollout.Request(rollout_id=12, purpose="heldout", controller="policy",
                                        anchor_length=13, anchors=[0.0, 0.0, 1e6, *map(float, GOOD)]),
               30)
    assert not res.ok and "step must be in" in res.message
    assert children.dead() is None


def _round(node):
    from diseil_ros.srv import Partition

    failures = [FailureRecord(episode_id=i, t_star=0, descriptor=[float(i)] * 6,
                              loss_trace=[0.5, 0.1], anchor_state=[0.0, 0.0, 0.0, *map(float, GOOD)],
                              start_config=list(map(float, GOOD)), episode_length=2)
                for i in range(3)]
    modes = call(_client(node, Partition, topics.PARTITION),
                 Partition.Request(round_index=1, failures=failures), 30)
    assert modes.ok
    return failures, modes.mode_set


def _bad_mode_sets(modes):
    out_of_range = copy.deepcopy(modes)
    out_of_range.modes[0].representative_index = 99
    no_context = copy.deepcopy(modes)
    no_context.context_indices, no_context.context_episode_ids = [], []
    nan_scale = copy.deepcopy(modes)
    nan_scale.scale = [NAN] * len(nan_scale.scale)
    nan_centroid = copy.deepcopy(modes)
    nan_centroid.modes[0].centroid = [NAN] * len(nan_centroid.modes[0].centroid)
    contradicts = copy.deepcopy(modes)  # W6: 10^6 failures in k = 10^6 modes, says the header
    contradicts.k, contradicts.n_failures = 10**6, 10**6
    overlapping = copy.deepcopy(modes)
    overlapping.modes[0].member_indices = list(overlapping.modes[0].member_indices) + \
        [overlapping.modes[-1].member_indices[0]]
    narrow_mean = copy.deepcopy(modes)  # widths that do not match the failures' descriptors
    narrow_mean.mean = list(narrow_mean.mean)[:3]
    narrow_centroid = copy.deepcopy(modes)
    narrow_centroid.modes[0].centroid = list(narrow_centroid.modes[0].centroid)[:2]
    return {"mode_set.mean has shape (3,)": narrow_mean,
            "centroid has shape (2,)": narrow_centroid,
            "representative_index": out_of_range, "context_indices": no_context,
            "scale": nan_scale, "centroid": nan_centroid, "but holds": contradicts,
            "partition": overlapping}


def test_the_prescriber_refuses_malformed_rounds(graph):  # noqa: F811
    from diseil_ros.srv import Prescribe

    node, children = graph
    failures, modes = _round(node)
    prescribe = _client(node, Prescribe, topics.PRESCRIBE)
    for field, bad in _bad_mode_sets(modes).items():
        res = call(prescribe, Prescribe.Request(round_index=1, mode_set=bad, failures=failures), 30)
        assert not res.ok and field in res.message, (field, res.message)
    nan_anchor = copy.deepcopy(failures)
    nan_anchor[0].anchor_state = [NAN] * len(nan_anchor[0].anchor_state)
    outside = copy.deepcopy(failures)
    outside[1].start_config = [9.0] * 10
    repeated = copy.deepcopy(failures)
    repeated[1].episode_id = repeated[0].episode_id
    for field, bad in {"anchor_state": nan_anchor, "outside": outside, "more than once": repeated}.items():
        res = call(prescribe, Prescribe.Request(round_index=1, mode_set=modes, failures=bad), 30)
        assert not res.ok and field in res.message, (field, res.message)
    bad_coverage = {"not finite": (6, [NAN] * 6), "coverage_dim": (5, [0.0] * 10),
                    "rows of 6": (6, [0.0] * 7)}
    for field, (dim, values) in bad_coverage.items():
        res = call(prescribe, Prescribe.Request(round_index=1, mode_set=modes, failures=failures,
                                                coverage_dim=dim, coverage=values), 30)
        assert not res.ok and field in res.message, (field, res.message)
    good = call(prescribe, Prescribe.Request(round_index=1, mode_set=modes, failures=failures), 60)
    assert good.ok and good.prescription.kind in ("SELECT", "FALLBACK")
    covered = call(prescribe, Prescribe.Request(round_index=1, mode_set=modes, failures=failures,
                                                coverage_dim=6, coverage=[0.0] * 12), 60)
    assert covered.ok and covered.prescription.kind in ("SELECT", "BRIDGE", "FALLBACK")
    assert children.dead() is None


def test_the_clusterer_takes_the_memory_it_is_sent_and_refuses_a_bad_one(graph):  # noqa: F811
    from diseil_ros.msg import MemoryEntry
    from diseil_ros.srv import Partition

    node, children = graph
    failures, _ = _round(node)
    partition = _client(node, Partition, topics.PARTITION)
    first = call(partition, Partition.Request(round_index=1, failures=failures), 30)
    assert first.ok and len(first.memory) == 1 and first.memory[0].round_index == 1
    again = call(partition, Partition.Request(round_index=1, failures=failures), 30)
    assert len(again.memory) == 1  # stateless: the same request, the same answer
    second = call(partition, Partition.Request(round_index=2, failures=failures,
                                               memory=first.memory), 30)
    assert second.ok and [m.round_index for m in second.memory] == [1, 2]
    for entry, field in ((MemoryEntry(centroid=[NAN] * 6, mean_peak_loss=1.0, round_index=0),
                          "not finite"),
                         (MemoryEntry(centroid=[0.0] * 6, mean_peak_loss=1.0, round_index=5),
                          "not before round"),
                         (MemoryEntry(centroid=[0.0] * 3, mean_peak_loss=1.0, round_index=0),
                          "memory centroids have 3 values, the failures' descriptors 6")):
        res = call(partition, Partition.Request(round_index=2, failures=failures, memory=[entry]), 30)
        assert not res.ok and field in res.message, res.message
    outside = copy.deepcopy(failures)  # W5: the prescriber refused these, the clusterer did not
    outside[1].start_config = [9.0] * 10
    res = call(partition, Partition.Request(round_index=1, failures=outside), 30)
    assert not res.ok and "outside" in res.message, res.message
    assert call(partition, Partition.Request(round_index=1, failures=failures), 30).ok
    assert children.dead() is None


def test_the_relay_refuses_more_labels_than_one_demonstrations_worth(graph):  # noqa: F811
    """H3: 100,000 label states were labelled (18 s) and the relay stalled after; more
    states than the expert step limit are refused before any rollout."""
    from diseil_ros.srv import Demonstrate
    from diseil_ros.tasks import make_task

    node, children = graph
    client = _client(node, Demonstrate, topics.DEMONSTRATE)
    state = [0.0, 0.0, 0.0, *map(float, GOOD)]
    n = make_task("gridworld").expert_step_limit + 1
    res = call(client, Demonstrate.Request(state_length=len(state), label_states=state * n), 30)
    assert not res.ok and f"holds {n} states" in res.message
    res = call(client, Demonstrate.Request(state_length=len(state), label_states=state * 2), 30)
    assert res.ok, res.message
    assert children.dead() is None


def test_sim_bridge_refuses_rollouts_no_one_could_answer_or_that_mix_starts(graph):  # noqa: F811
    """H1, W1, W2: a teacher rollout in a run without a teacher waited forever; a rollout
    with both configs and anchors, and an expert-controlled screening rollout, ran."""
    from diseil_ros.srv import Rollout

    node, children = graph
    rollout = _client(node, Rollout, topics.ROLLOUT)
    config = [float(v) for v in GOOD]
    res = call(rollout, Rollout.Request(rollout_id=21, purpose="demonstration", controller="teacher",
                                        step_timeout_s=0.0, config_length=10, configs=config), 30)
    assert not res.ok and "no teacher" in res.message
    res = call(rollout, Rollout.Request(rollout_id=22, purpose="heldout", controller="policy",
                                        config_length=10, configs=config, anchor_length=13,
                                        anchors=[0.0, 0.0, 0.0, *config]), 30)
    assert not res.ok and "not both" in res.message
    res = call(rollout, Rollout.Request(rollout_id=23, purpose="screening", controller="expert",
                                        config_length=10, configs=config), 30)
    assert not res.ok and "controlled by the policy" in res.message
    res = call(rollout, Rollout.Request(rollout_id=24, purpose="heldout", controller="policy",
                                        config_length=10, configs=config), 60)
    assert res.ok, res.message
    assert children.dead() is None


def test_the_clusterer_refuses_descriptors_no_task_has(graph):  # noqa: F811
    """W4: a Partition of 10^6-value descriptors was clustered."""
    from diseil_ros.srv import Partition

    node, children = graph
    failures, _ = _round(node)
    partition = _client(node, Partition, topics.PARTITION)
    huge = copy.deepcopy(failures)
    for f in huge:
        f.descriptor = [0.5] * 10**6
    res = call(partition, Partition.Request(round_index=1, failures=huge), 60)
    assert not res.ok and "a descriptor has 1000000 values" in res.message
    mixed = copy.deepcopy(failures)
    mixed[0].descriptor = [0.5] * 5
    res = call(partition, Partition.Request(round_index=1, failures=mixed), 30)
    assert not res.ok and "different lengths: [5, 6]" in res.message
    assert call(partition, Partition.Request(round_index=1, failures=failures), 30).ok
    assert children.dead() is None


def test_hostile_requests_the_counted_set_found(graph):  # noqa: F811
    """Found by benchmarks/hostile_requests.py: a rollout of 10^6 episodes ran (and held
    the bridge and the policy node); GetFailures took eta < 0, run_length 0 and 10^6 ids;
    a failure's 2-value anchor passed Partition; a zero row width met values with a numpy
    reshape error."""
    from diseil_ros.config import MAX_EPISODES
    from diseil_ros.srv import Demonstrate, GetFailures, Partition, Prescribe, Rollout

    node, children = graph
    rollout = _client(node, Rollout, topics.ROLLOUT)
    res = call(rollout, Rollout.Request(rollout_id=31, purpose="heldout", controller="policy",
                                        config_length=10,
                                        configs=[float(v) for v in GOOD] * (MAX_EPISODES + 1)),
               60)
    assert not res.ok and f"at most {MAX_EPISODES} episodes" in res.message
    res = call(rollout, Rollout.Request(rollout_id=32, purpose="heldout", controller="policy",
                                        config_length=0, configs=[float(v) for v in GOOD]), 30)
    assert not res.ok and "row width of 0" in res.message
    failures = _client(node, GetFailures, topics.GET_FAILURES)
    for fields, says in (({"eta": -1.0}, "eta must be"), ({"run_length": 0}, "run_length"),
                         ({"episode_ids": list(range(MAX_EPISODES + 1))}, "episode_ids holds")):
        request = GetFailures.Request(rollout_id=5, eta=0.1, run_length=2, episode_ids=[0],
                                      timeout_s=0.2)
        for name, value in fields.items():
            setattr(request, name, value)
        res = call(failures, request, 30)
        assert not res.ok and says in res.message, res.message
    records, modes = _round(node)
    short_anchor = copy.deepcopy(records)
    short_anchor[0].anchor_state = [0.0, 0.0]
    res = call(_client(node, Partition, topics.PARTITION),
               Partition.Request(round_index=1, failures=short_anchor), 30)
    assert not res.ok and "anchor_state has 2 values" in res.message
    res = call(_client(node, Prescribe, topics.PRESCRIBE),
               Prescribe.Request(round_index=1, mode_set=modes, failures=records, coverage_dim=0,
                                 coverage=[0.0] * 6), 30)
    assert not res.ok and "coverage_dim is 0" in res.message
    res = call(_client(node, Demonstrate, topics.DEMONSTRATE),
               Demonstrate.Request(state_length=0, label_states=[0.0] * 13), 30)
    assert not res.ok and "state_length is 0" in res.message
    assert call(rollout, Rollout.Request(rollout_id=33, purpose="heldout", controller="policy",
                                         config_length=10, configs=[float(v) for v in GOOD]),
                60).ok
    assert children.dead() is None
