"""Malformed service requests get an error response, and the node keeps serving."""
import os
import time

import pytest

from diseil_ros.config import load_config, to_ros_parameters
from diseil_ros.msg import Start
from diseil_ros.nodes import topics
from diseil_ros.nodes.services import call

from .conftest import _DOMAINS, our_node_processes

GOOD = [0, 0, 4, 4, 1, 1, 2, 2, 3, 3]


@pytest.fixture(scope="module")
def graph(tmp_path_factory):
    """The six nodes as processes, and a client node in this process."""
    import yaml

    from diseil_ros.graph.children import Children
    from diseil_ros.nodes.lifecycle import spinning_node

    domain = next(_DOMAINS)
    tmp = tmp_path_factory.mktemp("services")
    params = tmp / "params.yaml"
    params.write_text(yaml.safe_dump(to_ros_parameters(load_config())))
    saved = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    children = Children(params, tmp / "logs", fork=False)  # the fork path: test_graph
    try:
        with spinning_node("probe", domain_id=domain) as node:
            yield node, children
    finally:
        children.stop()
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        assert not our_node_processes(domain)


def _client(node, srv_type, name):
    client = node.create_client(srv_type, name)
    deadline = time.monotonic() + 60
    while not client.service_is_ready():
        assert time.monotonic() < deadline, f"{name} never came up"
        time.sleep(0.05)
    return client


def _demo(node):
    from diseil_ros.srv import Demonstrate

    client = _client(node, Demonstrate, topics.DEMONSTRATE)
    res = call(client, Demonstrate.Request(start=Start(config=[float(v) for v in GOOD])), 30)
    assert res.ok, res.message
    return res.demonstration


def test_sim_bridge_rejects_bad_rollouts_and_keeps_serving(graph):
    from diseil_ros.srv import Fit, ResetToConfig, RestoreAnchor, Rollout

    node, children = graph
    rollout = _client(node, Rollout, topics.ROLLOUT)
    wrong_length = call(rollout, Rollout.Request(rollout_id=9, purpose="heldout", controller="policy",
                                                 config_length=4, configs=[0.0, 0.0, 4.0, 4.0]), 30)
    assert not wrong_length.ok and "10 values" in wrong_length.message
    bad_layout = call(rollout, Rollout.Request(rollout_id=9, purpose="heldout", controller="policy",
                                               config_length=10,
                                               configs=[0.0, 0, 4, 4, 0, 1, 1, 0, 3, 3]), 30)
    assert not bad_layout.ok and "no obstacle-free path" in bad_layout.message
    ragged = call(rollout, Rollout.Request(config_length=10, configs=[0.0] * 7, controller="policy",
                                           purpose="heldout"), 30)
    assert not ragged.ok and "rows of 10" in ragged.message
    nobody = call(rollout, Rollout.Request(config_length=10, configs=GOOD, controller="nobody"), 30)
    assert not nobody.ok and "controller" in nobody.message
    unknown = call(rollout, Rollout.Request(config_length=10, configs=GOOD, controller="policy",
                                            purpose="practice"), 30)
    assert not unknown.ok and "purpose must be one of" in unknown.message
    reset = _client(node, ResetToConfig, topics.RESET_TO_CONFIG)
    assert not call(reset, ResetToConfig.Request(config=[1.0, 2.0]), 30).ok
    assert call(reset, ResetToConfig.Request(config=GOOD), 30).ok
    restore = _client(node, RestoreAnchor, topics.RESTORE_ANCHOR)
    res = call(restore, RestoreAnchor.Request(anchor=[1.0, 1.0, 0.0, *GOOD]), 30)
    assert not res.ok and "free in-grid cell" in res.message
    # still serving: fit the policy and run a real rollout
    fit = _client(node, Fit, topics.FIT)
    assert call(fit, Fit.Request(seed=1, reset_dataset=True, demonstrations=[_demo(node)]), 60).ok
    good = call(rollout, Rollout.Request(rollout_id=10, purpose="heldout", controller="policy",
                                         config_length=10, configs=GOOD), 30)
    assert good.ok and len(good.successes) == 1
    # W3: an id that ran before is refused (its streams would mix with the first run's)
    again = call(rollout, Rollout.Request(rollout_id=10, purpose="heldout", controller="policy",
                                          config_length=10, configs=GOOD), 30)
    assert not again.ok and "rollout_id 10 was run before" in again.message
    assert call(rollout, Rollout.Request(rollout_id=10, run="another run", purpose="heldout",
                                         controller="policy", config_length=10, configs=GOOD),
                30).ok  # a new run on the same nodes numbers its rollouts afresh
    assert call(rollout, Rollout.Request(rollout_id=13, purpose="heldout", controller="policy",
                                         config_length=10, configs=GOOD), 30).ok
    assert children.dead() is None


def test_policy_rejects_an_empty_dataset_and_bad_trajectories(graph):
    from diseil_ros.msg import Demonstration
    from diseil_ros.srv import Fit, TrajectoryLoss

    node, children = graph
    fit = _client(node, Fit, topics.FIT)
    empty = call(fit, Fit.Request(seed=1, reset_dataset=True), 30)
    assert not empty.ok and "D is empty" in empty.message
    loss = _client(node, TrajectoryLoss, topics.TRAJECTORY_LOSS)
    broken = Demonstration(length=2, state_dim=162, state=[0.0] * 162, action_dim=1, actions=[1.0, 2.0])
    res = call(loss, TrajectoryLoss.Request(trajectory=broken), 30)
    assert not res.ok
    assert call(fit, Fit.Request(seed=1, reset_dataset=True, demonstrations=[_demo(node)]), 60).ok
    assert children.dead() is None


def test_failure_monitor_rejects_an_unknown_rollout(graph):
    from diseil_ros.srv import GetFailures

    node, children = graph
    client = _client(node, GetFailures, topics.GET_FAILURES)
    res = call(client, GetFailures.Request(rollout_id=424242, eta=0.1, run_length=2,
                                           episode_ids=[0, 1], timeout_s=0.5), 30)
    assert not res.ok and "rollout 424242 is unknown" in res.message
    assert children.dead() is None


def test_failure_monitor_drops_malformed_stream_messages_and_keeps_serving(graph):
    from diseil_ros.msg import EpisodeEvents, StepLossBatch
    from diseil_ros.nodes.lifecycle import wait_for_subscribers
    from diseil_ros.nodes.qos import STREAM_QOS
    from diseil_ros.srv import GetFailures

    node, children = graph
    events = node.create_publisher(EpisodeEvents, topics.EPISODE_EVENTS, STREAM_QOS)
    losses = node.create_publisher(StepLossBatch, topics.STEP_LOSS, STREAM_QOS)
    assert (wait_for_subscribers(events, 1, 30.0, node.context)
            and wait_for_subscribers(losses, 1, 30.0, node.context))
    events.publish(EpisodeEvents(rollout_id=7, event=EpisodeEvents.END, purpose=topics.MONITORED_PURPOSE,
                                 episode_ids=[0, 1], config_length=10, configs=[0.0] * 10,
                                 success=[False], lengths=[3, 3]))
    losses.publish(StepLossBatch(rollout_id=7, step=0, episode_ids=[0, 1], losses=[0.5]))
    client = _client(node, GetFailures, topics.GET_FAILURES)
    res = call(client, GetFailures.Request(rollout_id=7, eta=0.1, run_length=2,
                                           episode_ids=[0, 1], timeout_s=0.5), 30)
    assert not res.ok and "rollout 7 is unknown" in res.message  # nothing of it was kept
    assert children.dead() is None
    wanted = [f"dropped a malformed message on /{t}" for t in (topics.EPISODE_EVENTS,
                                                                 topics.STEP_LOSS)]
    log_file, deadline = children.log_dir / "failure_monitor.log", time.monotonic() + 10
    while not all(w in log_file.read_text() for w in wanted) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert all(w in log_file.read_text() for w in wanted), log_file.read_text()[-800:]


def test_clusterer_and_prescriber_reject_malformed_records(graph):
    from diseil_ros.msg import FailureRecord, ModeSet
    from diseil_ros.srv import CheckConstraint, Partition, Prescribe

    node, children = graph
    partition = _client(node, Partition, topics.PARTITION)
    bad = FailureRecord(episode_id=1, t_star=5, descriptor=[0.0] * 6, loss_trace=[0.1, 0.2])
    res = call(partition, Partition.Request(round_index=1, failures=[bad]), 30)
    assert not res.ok and "t*=5" in res.message
    res = call(partition, Partition.Request(round_index=1, failures=[]), 30)
    assert not res.ok
    good = [FailureRecord(episode_id=i, t_star=0, descriptor=[float(i)] * 6, loss_trace=[0.5, 0.1],
                          anchor_state=[0.0, 0.0, 0.0, *map(float, GOOD)],
                          start_config=list(map(float, GOOD)), episode_length=2) for i in range(3)]
    modes = call(partition, Partition.Request(round_index=1, failures=good), 30)
    assert modes.ok and modes.mode_set.k == 3 and not modes.mode_set.clustered
    prescribe = _client(node, Prescribe, topics.PRESCRIBE)
    res = call(prescribe, Prescribe.Request(round_index=1, mode_set=ModeSet(), failures=good), 30)
    assert not res.ok and "at least one mode" in res.message
    res = call(prescribe, Prescribe.Request(round_index=1, mode_set=modes.mode_set, failures=good[:1]), 30)
    assert not res.ok
    check = _client(node, CheckConstraint, topics.CHECK_CONSTRAINT)
    verdict = call(check, CheckConstraint.Request(config=[0.0, 0, 4, 4, 0, 1, 1, 0, 3, 3]), 30)
    assert not verdict.feasible and verdict.check == "valid_path"
    assert call(check, CheckConstraint.Request(config=list(map(float, GOOD))), 30).feasible
    assert children.dead() is None


def test_expert_relay_rejects_an_invalid_start(graph):
    from diseil_ros.srv import Demonstrate

    node, children = graph
    client = _client(node, Demonstrate, topics.DEMONSTRATE)
    res = call(client, Demonstrate.Request(start=Start(config=[9.0] * 10)), 30)
    assert not res.ok and "outside" in res.message
    on_goal = Start(config=list(map(float, GOOD)), from_anchor=True,
                    anchor_state=[4.0, 4.0, 3.0, *map(float, GOOD)])
    res = call(client, Demonstrate.Request(start=on_goal), 30)
    assert not res.ok and "already on the goal" in res.message
    assert _demo(node).success
    assert children.dead() is None


def test_every_service_answers_the_probe_without_running_its_handler(graph):
    """``call`` opens every client with an all-empty request; each service must answer it
    at once and do nothing (the clusterer would otherwise start a new cluster memory)."""
    from diseil_ros import srv
    from diseil_ros.nodes.workarounds.probe import PROBE_REPLY

    node, children = graph
    types = {topics.ROLLOUT: srv.Rollout, topics.RESET_TO_CONFIG: srv.ResetToConfig,
             topics.RESTORE_ANCHOR: srv.RestoreAnchor, topics.FIT: srv.Fit,
             topics.TRAJECTORY_LOSS: srv.TrajectoryLoss, topics.GET_FAILURES: srv.GetFailures,
             topics.PARTITION: srv.Partition, topics.PRESCRIBE: srv.Prescribe,
             topics.CHECK_CONSTRAINT: srv.CheckConstraint, topics.DEMONSTRATE: srv.Demonstrate,
             topics.PREPARE_WATCH: srv.PrepareWatch, topics.WATCH_RESULT: srv.WatchResult}
    assert set(types) == {name for names in topics.SERVICES.values() for name in names}
    for name, srv_type in types.items():
        reply = call(_client(node, srv_type, name), srv_type.Request(), 30)
        if hasattr(reply, "message"):
            assert not reply.ok and reply.message == PROBE_REPLY, name
        else:
            assert reply == srv_type.Response(), name
    assert children.dead() is None
