"""The query gates on constructed cases: the signal crosses -> the expert is called from that state."""
import numpy as np
import pytest

from diseil_ros.acquisition.base import RoundContext
from diseil_ros.acquisition.dataset import collect_demonstrations, fit_policy
from diseil_ros.acquisition.gated import GatedQuery
from diseil_ros.acquisition.uncertainty import discrepancy, total_variation_spread
from diseil_ros.policies.base import with_dropout
from diseil_ros.acquisition.watch import GateWatch, PolicySide
from diseil_ros.config import load_config
from diseil_ros.policies import make_policy
from diseil_ros.runner.in_process import InProcess

LAYOUT = np.array([[0, 0, 0, 4, 2, 0, 2, 1, 2, 2]], float)  # straight run along row 0


class Scripted:
    """A policy that always moves right, with a fixed NLL."""

    def act(self, obs):
        return np.full(len(obs), 3), np.full(len(obs), 0.1)


def _round(cfg, policy, watch, resets):
    """A round of the gated method over in-process stages with a scripted policy."""
    stages = InProcess(cfg)
    stages.policy, stages.watch = policy, watch
    return RoundContext(1, 0.1, 3, stages, resets, np.random.default_rng(0), 1)


def _side(gridworld, policy, data):
    return PolicySide(gridworld, policy, "state", data, 3)


def test_total_variation_spread_and_discrepancy_by_hand():
    probs = np.array([[[1.0, 0.0]], [[0.0, 1.0]]])  # two members disagree completely
    assert total_variation_spread(probs) == pytest.approx([0.5])
    assert discrepancy(probs, np.array([0])) == pytest.approx([0.5])
    same = np.array([[[0.7, 0.3]], [[0.7, 0.3]]])
    assert total_variation_spread(same) == pytest.approx([0.0])
    assert discrepancy(same, np.array([1])) == pytest.approx([0.7])


def test_the_expert_is_called_from_the_state_where_the_gate_first_fires(gridworld):
    cfg = load_config(overrides={"rollouts_per_round": 1})

    class AtStep2(GateWatch):
        name = "at-step-2"

        def prepare(self, ctx):
            self.calls = 0

        def gate(self, ctx, observations, actions, losses, episodes):
            self.calls += 1
            return np.array([self.calls >= 3]), np.array([float(self.calls)])

    queue = iter([LAYOUT])
    acquisition = GatedQuery("at-step-2").acquire(
        _round(cfg, Scripted(), AtStep2(cfg), lambda n: next(queue)))
    # steps 0 and 1 move right; the gate fires at step 2 with the agent on (0, 2)
    start = acquisition.start
    assert start.from_anchor and start.anchor_step == 2
    assert start.anchor_state[:3].tolist() == [0.0, 2.0, 2.0]
    assert acquisition.prescription.kind.value == "QUERY" and acquisition.query.pools == 1
    # the record says where it queried, and that the learner would have finished the run
    assert acquisition.query.step == 2 and not acquisition.query.episode_failed
    demo = gridworld.expert_demonstration(gridworld.begin(start), "state")
    assert demo.success and demo.expert_steps == 2


def test_no_crossing_in_any_pool_stops_with_a_reason(gridworld):
    cfg = load_config(overrides={"rollouts_per_round": 1})

    class Never(GateWatch):
        name = "never"

        def prepare(self, ctx):
            pass

        def gate(self, ctx, observations, actions, losses, episodes):
            return np.zeros(len(observations), bool), np.zeros(len(observations))

    method = GatedQuery("never")
    assert method.acquire(_round(cfg, Scripted(), Never(cfg), lambda n: LAYOUT)) is None
    assert "no query" in method.stop_reason


@pytest.fixture(scope="module")
def fitted(gridworld):
    cfg = load_config(overrides={"policy": {"train_steps": 150}})
    data = collect_demonstrations(gridworld, "state", gridworld.heldout_configs()[:20])
    policy = make_policy("state", gridworld.observation_shape("state"), 4, cfg.policy)
    fit_policy(policy, data, 0, 0.99)
    return cfg, data, policy


def _prepared(method_cls, cfg, data, policy, gridworld):
    method = method_cls(cfg)
    method.prepare_round(_side(gridworld, policy, data))
    return method


def test_ensembledagger_fires_where_the_members_disagree(fitted, gridworld):
    from diseil_ros.acquisition.ensembledagger import EnsembleDAgger

    cfg, data, policy = fitted
    method = _prepared(EnsembleDAgger, cfg, data, policy, gridworld)
    obs, _ = data.arrays()
    learner, _ = policy.act(obs)
    fires, _ = method.gate(None, obs, learner, None, None)
    assert fires.mean() <= 0.05  # calibrated at the 0.99 quantile of D's own states
    # a learner action the ensemble gives no mass to is a discrepancy: the gate fires
    probs = method.ensemble.probs(obs)
    unlikely = probs.mean(axis=0).argmin(axis=1)
    fires, _ = method.gate(None, obs, unlikely, None, None)
    assert fires.mean() > 0.9


def test_dropoutdagger_threshold_and_signal(fitted, gridworld):
    from diseil_ros.acquisition.dropoutdagger import DropoutDAgger

    cfg, data, policy = fitted
    method = _prepared(DropoutDAgger, cfg, data, policy, gridworld)
    obs, acts = data.arrays()
    fires, spread = method.gate(None, obs, acts, None, None)
    assert fires.mean() <= 0.05 and np.all(spread >= 0)
    noise = np.random.default_rng(0).random(obs.shape).astype(np.float32)  # far from any state
    fires, spread_far = method.gate(None, noise, acts, None, None)
    assert spread_far.mean() > spread.mean()


def test_with_dropout_inserts_dropout_in_the_dense_head():
    import torch.nn as nn

    net = nn.Sequential(nn.Linear(4, 8), nn.ReLU(), nn.Linear(8, 8), nn.ReLU(), nn.Linear(8, 2))
    layers = list(with_dropout(net, 0.3).children())
    assert [type(m).__name__ for m in layers] == ["Linear", "ReLU", "Dropout", "Linear", "ReLU",
                                                   "Dropout", "Linear"]


def test_safedagger_labels_are_cross_fitted_and_the_classifier_fires_on_deviation(fitted, gridworld):
    from diseil_ros.acquisition.safedagger import SafeDAgger

    cfg, data, policy = fitted
    method = _prepared(SafeDAgger, cfg, data, policy, gridworld)
    obs, acts = data.arrays()
    fires, unsafe = method.gate(None, obs, acts, None, None)
    assert np.all((unsafe >= 0) & (unsafe <= 1))
    assert np.array_equal(fires, unsafe > 0.5)


def test_safedagger_counts_an_equally_short_move_as_no_deviation():
    from diseil_ros.acquisition.safedagger import deviates

    expert = np.array([0, 3, 1])
    predicted = np.array([3, 3, 2])
    optimal = np.array([[1, 0, 0, 1], [0, 0, 0, 1], [0, 1, 0, 0]], bool)
    assert deviates(predicted, expert).tolist() == [1, 0, 1]  # the expert's own move only
    assert deviates(predicted, expert, optimal).tolist() == [0, 0, 1]  # a tie is no deviation


def test_thriftydagger_starts_from_the_a_priori_risk_threshold(fitted, gridworld):
    from diseil_ros.acquisition.thriftydagger import ThriftyDAgger

    cfg, data, policy = fitted
    method = _prepared(ThriftyDAgger, cfg, data, policy, gridworld)
    obs, acts = data.arrays()
    assert method.critic.constant == 1.0  # only successful expert data so far
    method.critic.constant = 0.4  # a critic that expects failure everywhere
    fires, _ = method.gate(None, obs, acts, None, None)
    assert fires.all()
    method.critic.constant = 0.9
    fires, _ = method.gate(None, obs, acts, None, None)
    assert fires.mean() <= 0.2  # novelty alone, at the 0.99 quantile of held-out transitions


def test_thriftydagger_thresholds_switch_at_the_target_rate_of_the_learners_states(fitted, gridworld):
    from diseil_ros.acquisition.thriftydagger import ThriftyDAgger

    cfg, data, policy = fitted
    method = _prepared(ThriftyDAgger, cfg, data, policy, gridworld)
    method.critic.constant = None
    obs, acts = data.arrays()
    n = 200  # 20 episodes of 10 steps: every state of D, in turn
    states = np.resize(np.arange(len(obs)), n)
    novelty = np.linspace(0.0, 1.0, n)  # one state in a hundred above the 0.99 quantile
    safety = np.linspace(1.0, 0.5, n)[::-1]  # ... and one in a hundred below the 0.01 one
    method.signals = lambda o, a: (novelty[o[:, 0].astype(int)], safety[o[:, 0].astype(int)])
    method.begin(20)
    for t in range(10):
        idx = np.arange(20) * 10 + t
        marks = np.zeros((20, obs.shape[1]), np.float32)
        marks[:, 0] = idx
        method.step(np.arange(20), np.full(20, t), marks, acts[states[idx]], np.zeros(20),
                    np.zeros((20, 13)))
    found = method.end(np.ones(20, bool))
    novel_at, risky_at = method.thresholds
    assert novel_at == pytest.approx(np.quantile(novelty, 0.99))
    assert risky_at == pytest.approx(np.quantile(safety, 0.01))
    fired = (novelty > novel_at) | (safety < risky_at)
    assert fired.sum() == 4  # 2 % of the states: 1 % novel, 1 % risky
    first = min(int(i) // 10 for i in np.flatnonzero(fired))
    assert found.found and found.episode == first and not found.episode_failed
