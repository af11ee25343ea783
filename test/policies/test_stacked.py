"""fit_stacked trains K members as K calls to fit would: same seeds, data and updates."""
import numpy as np
import pytest
import torch

from diseil_ros.policies import PolicyConfig, make_policy
from diseil_ros.policies.stacked import fit_stacked
from diseil_ros.acquisition.dataset import collect_demonstrations


@pytest.fixture(scope="module")
def demonstrations(gridworld):
    return {kind: collect_demonstrations(gridworld, kind, gridworld.heldout_configs()[:12])
            for kind in ("state", "image")}


def _resamples(data, k: int):
    rng = np.random.default_rng(5)
    out = []
    for _ in range(k):
        picks = rng.integers(0, len(data.actions), len(data.actions))
        out.append((np.concatenate([data.observations[i] for i in picks]),
                    np.concatenate([data.actions[i] for i in picks])))
    return out


def _members(gridworld, kind, cfg, k):
    return [make_policy(kind, gridworld.observation_shape(kind), 4, cfg) for _ in range(k)]


def _weights(policy):
    return torch.cat([p.detach().flatten() for p in policy.net.parameters()])


def test_stacked_mlp_members_equal_sequential_fits(gridworld, demonstrations):
    # a fixed step count: under a schedule, the stacked members all take the steps of the
    # largest resample (one loop), where one by one each would take its own
    cfg = PolicyConfig(train_steps=60, batch_size=32, steps_per_sample=0)
    datasets = _resamples(demonstrations["state"], 3)
    seeds = [7, 8, 9]
    sequential = _members(gridworld, "state", cfg, 3)
    for member, (obs, acts), seed in zip(sequential, datasets, seeds):
        member.fit(obs, acts, seed)
    stacked = _members(gridworld, "state", cfg, 3)
    reports = fit_stacked(stacked, datasets, seeds)
    for one, other, report, (obs, acts) in zip(sequential, stacked, reports, datasets):
        assert torch.allclose(_weights(one), _weights(other), rtol=0, atol=1e-6)
        assert np.allclose(report.training_losses, one.loss(obs, acts), rtol=0, atol=1e-5)
        assert report.samples == len(acts)
    assert not torch.equal(_weights(stacked[0]), _weights(stacked[1]))  # members differ


def test_cnn_members_are_fitted_in_turn(gridworld, demonstrations):
    cfg = PolicyConfig(train_steps=15, batch_size=32)
    datasets = _resamples(demonstrations["image"], 2)
    sequential = _members(gridworld, "image", cfg, 2)
    for member, (obs, acts), seed in zip(sequential, datasets, [3, 4]):
        member.fit(obs, acts, seed)
    stacked = _members(gridworld, "image", cfg, 2)
    fit_stacked(stacked, datasets, [3, 4])
    for one, other in zip(sequential, stacked):
        assert torch.equal(_weights(one), _weights(other))


def test_members_with_different_batch_sizes_are_fitted_one_by_one(gridworld, demonstrations):
    cfg = PolicyConfig(train_steps=20, batch_size=64)
    obs, acts = demonstrations["state"].arrays()
    datasets = [(obs, acts), (obs[:40], acts[:40])]  # the second is smaller than the batch
    stacked = _members(gridworld, "state", cfg, 2)
    fit_stacked(stacked, datasets, [1, 2])
    alone = _members(gridworld, "state", cfg, 1)[0]
    alone.fit(obs[:40], acts[:40], 2)
    assert torch.equal(_weights(stacked[1]), _weights(alone))  # the same fit call


def test_mismatched_members_or_arguments_are_refused(gridworld, demonstrations):
    obs, acts = demonstrations["state"].arrays()
    members = [make_policy("state", gridworld.observation_shape("state"), 4, PolicyConfig(hidden=32)),
               make_policy("state", gridworld.observation_shape("state"), 4, PolicyConfig(hidden=64))]
    with pytest.raises(ValueError, match="share"):
        fit_stacked(members, [(obs, acts)] * 2, [0, 1])
    with pytest.raises(ValueError, match="one dataset and one seed"):
        fit_stacked(members[:1], [(obs, acts)] * 2, [0])
