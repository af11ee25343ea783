import numpy as np
import pytest

from diseil_ros.policies import PolicyConfig, make_policy
from diseil_ros.runner.loop import collect_demonstrations


@pytest.fixture(scope="module", params=["state", "image"])
def fitted(request, gridworld):
    kind = request.param
    data = collect_demonstrations(gridworld, kind, gridworld.heldout_configs()[:20])
    obs, acts = data.arrays()
    cfg = PolicyConfig(train_steps=150)
    policy = make_policy(kind, gridworld.observation_shape(kind), 4, cfg)
    report = policy.fit(obs, acts, seed=3)
    return kind, policy, report, obs, acts, cfg


def test_fit_is_seeded_and_deterministic(fitted, gridworld):
    kind, policy, report, obs, acts, cfg = fitted
    again = make_policy(kind, gridworld.observation_shape(kind), 4, cfg)
    assert np.array_equal(again.fit(obs, acts, seed=3).training_losses, report.training_losses)


def test_loss_is_the_nll_and_lower_on_training_pairs(fitted):
    kind, policy, report, obs, acts, _ = fitted
    wrong = (acts + 1 + np.random.default_rng(0).integers(0, 3, len(acts))) % 4
    assert policy.loss(obs, acts).mean() < policy.loss(obs, wrong).mean()
    logp = policy.log_probs(obs)
    assert np.allclose(np.exp(logp).sum(axis=1), 1.0, atol=1e-5)
    assert np.allclose(policy.loss(obs, acts), -logp[np.arange(len(acts)), acts])


def test_act_returns_greedy_actions_and_their_nll(fitted):
    _, policy, _, obs, _, _ = fitted
    actions, losses = policy.act(obs)
    assert np.array_equal(actions, policy.log_probs(obs).argmax(axis=1))
    assert np.allclose(losses, policy.loss(obs, actions))


def test_shape_errors_are_clear(fitted):
    _, policy, _, obs, acts, _ = fitted
    with pytest.raises(ValueError, match="observations must be"):
        policy.act(np.zeros((2, 7)))
    with pytest.raises(ValueError, match="actions"):
        policy.loss(obs, acts[:-1])


def test_unfitted_policy_refuses_to_act(gridworld):
    policy = make_policy("state", gridworld.observation_shape("state"), 4, PolicyConfig())
    with pytest.raises(RuntimeError, match="not been fitted"):
        policy.act(np.zeros((1, 162)))
