import numpy as np
import pytest

from diseil_ros.policies import PolicyConfig, make_policy
from diseil_ros.acquisition.dataset import collect_demonstrations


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


def test_a_recorded_failure_replays_as_a_failure_so_select_needs_no_screen(fitted, gridworld):
    """What verify_candidate relies on to skip a SELECT's solvability screen: the greedy
    policy, rolled out again from a failure's anchored state (a batch of one, as the
    screen runs it), fails again, with the actions it took in the recorded batch."""
    from diseil_ros.acquisition.perceive import perceive
    from diseil_ros.acquisition.wiring import policy_acts_deterministically
    from diseil_ros.acquisition.rollout import rollout_configs, run_to_outcome

    kind, policy, _, _, _, _ = fitted
    assert policy.deterministic and policy_acts_deterministically(gridworld)
    configs = gridworld.heldout_configs()[20:120]
    failures = perceive(gridworld, rollout_configs(gridworld, policy, kind, configs), 0.05, 2)
    assert len(failures) >= 5
    for f in failures:
        assert not run_to_outcome(gridworld, policy, kind, gridworld.restore(f.anchor_state))[0]


def test_the_sampling_policy_is_screened_again():
    from types import SimpleNamespace

    from diseil_ros.acquisition.wiring import policy_acts_deterministically
    from diseil_ros.policies.diffusion import DiffusionPolicy

    assert not DiffusionPolicy.deterministic
    assert not policy_acts_deterministically(SimpleNamespace(action_kind="continuous"))


def test_the_cnn_reads_its_input_scaled_and_cut_into_patches(gridworld):
    """What the CNN trains and acts on: pixels in [0, 1], one row per 3 x 3 cell patch."""
    import torch

    from diseil_ros.policies.cnn import cut_patches

    policy = make_policy("image", gridworld.observation_shape("image"), 4, PolicyConfig())
    images = gridworld.observe(gridworld.reset(gridworld.heldout_configs()[:2]), "image")
    expected = cut_patches(torch.as_tensor(images, dtype=torch.float32) / 255.0, policy.patch)
    assert torch.equal(policy.tensor(images), expected)


def test_symmetric_copies_train_the_policy_but_eta_is_calibrated_on_d(gridworld):
    """With augment_symmetries the fit sees 8x the samples; the losses it reports (eta's
    calibration) are the demonstrations' own, one per step taken."""
    from functools import partial

    from diseil_ros.acquisition.dataset import fit_policy

    config = PolicyConfig(train_steps=60, augment_symmetries=True)
    data = collect_demonstrations(gridworld, "state", gridworld.sample_configs(
        np.random.default_rng(0), 6))
    policy = make_policy("state", gridworld.observation_shape("state"), 4, config)
    seen = []

    def copies(obs, acts):
        out = gridworld.symmetric_copies(obs, acts, "state")
        seen.append(len(out[0]))
        return out

    policy.augment = copies
    obs, acts = data.arrays()
    report = policy.fit(obs, acts, seed=0)
    assert seen == [8 * len(obs)] and len(report.training_losses) == len(obs)
    eta, _ = fit_policy(policy, data, 0, 0.99)
    assert eta == pytest.approx(np.quantile(policy.loss(obs, acts), 0.99))
    policy.augment = partial(gridworld.symmetric_copies, kind="state")  # as the registry sets it
    assert policy.fit(obs, acts, seed=0).samples == len(obs)
