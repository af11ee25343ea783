"""policy.device: auto finds CUDA where torch sees it and the CPU elsewhere; on the CPU a
named and a chosen device fit and act bit for bit alike; cuda without CUDA is a clear error."""
import numpy as np
import pytest
import torch

from diseil_ros.config import ConfigError, DiffusionConfig, PolicyConfig, load_config
from diseil_ros.policies import make_policy
from diseil_ros.policies.device import resolve_device
from diseil_ros.policies.diffusion import DiffusionPolicy

SMALL = DiffusionConfig(chunk=4, diffusion_steps=20, sampling_steps=4, hidden=32,
                        train_steps=60, batch_size=16)


def test_auto_takes_cuda_only_where_torch_sees_it(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto") == torch.device("cpu") == resolve_device("cpu")
    with pytest.raises(ValueError, match="sees no CUDA device"):
        resolve_device("cuda")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert resolve_device("auto") == torch.device("cuda") == resolve_device("cuda")
    assert resolve_device("cpu") == torch.device("cpu")


def test_a_device_outside_the_choices_is_refused():
    with pytest.raises(ValueError, match="one of auto, cpu, cuda"):
        resolve_device("tpu")
    with pytest.raises(ConfigError, match="device"):
        load_config(overrides={"policy": {"device": "tpu"}})


def _data(rng, obs_dim=3, n=40):
    return rng.normal(size=(n, obs_dim)).astype(np.float32)


@pytest.mark.skipif(torch.cuda.is_available(), reason="auto is CUDA on this machine")
def test_cpu_and_auto_fit_and_act_alike_bit_for_bit(rng):
    obs = _data(rng)
    actions = rng.integers(0, 4, len(obs))
    discrete = [make_policy("state", (3,), 4, PolicyConfig(train_steps=50, device=d))
                for d in ("cpu", "auto")]
    reports = [p.fit(obs, actions, seed=1) for p in discrete]
    assert np.array_equal(reports[0].training_losses, reports[1].training_losses)
    assert np.array_equal(discrete[0].log_probs(obs), discrete[1].log_probs(obs))

    chunks = rng.uniform(-1, 1, size=(len(obs), SMALL.chunk, 2)).astype(np.float32)
    continuous = [DiffusionPolicy((3,), 2, SMALL, device=d) for d in ("cpu", "auto")]
    fits = [p.fit(obs, chunks, seed=2) for p in continuous]
    assert np.array_equal(fits[0].training_losses, fits[1].training_losses)
    acted = [p.act(obs[:5]) for p in continuous]
    assert all(np.array_equal(a, b) for a, b in zip(*acted))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device "
                    "(benchmarks/gpu_check.sh runs it where one is lent)")
def test_cuda_fits_and_acts_on_the_device_and_returns_numpy(rng):
    obs = _data(rng)
    chunks = rng.uniform(-1, 1, size=(len(obs), SMALL.chunk, 2)).astype(np.float32)
    policy = DiffusionPolicy((3,), 2, SMALL, device="cuda")
    report = policy.fit(obs, chunks, seed=2)
    assert next(policy.net.parameters()).is_cuda and np.isfinite(report.training_losses).all()
    actions, losses = policy.act(obs[:5])
    assert actions.shape == (5, 2) and losses.shape == (5,)
    discrete = make_policy("state", (3,), 4, PolicyConfig(train_steps=50, device="cuda"))
    discrete.fit(obs, rng.integers(0, 4, len(obs)), seed=1)
    assert discrete.log_probs(obs).shape == (len(obs), 4)
