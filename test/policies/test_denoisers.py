"""The diffusion policy's denoisers: shapes, conditioning, dropout, and that both learn."""
import numpy as np
import pytest
import torch

from diseil_ros.config import DiffusionConfig
from diseil_ros.policies.denoisers import FiLMDenoiser, MLPDenoiser, make_denoiser, sinusoid
from diseil_ros.policies.diffusion import DiffusionPolicy


def test_the_step_embedding_is_sin_then_cos_of_geometric_frequencies():
    emb = sinusoid(torch.tensor([0, 3]), dim=4)
    # frequencies 1 and 1000^(-1/2)
    want = [[0.0, 0.0, 1.0, 1.0],
            [np.sin(3.0), np.sin(3.0 / np.sqrt(1000.0)), np.cos(3.0), np.cos(3.0 / np.sqrt(1000.0))]]
    assert emb.numpy() == pytest.approx(np.array(want, np.float32), abs=1e-6)


@pytest.mark.parametrize("kind, cls", [("mlp", MLPDenoiser), ("film", FiLMDenoiser)])
@pytest.mark.parametrize("obs_shape", [(5,), (3, 48, 48)])
def test_a_denoiser_maps_a_chunk_to_a_chunk(kind, cls, obs_shape):
    cfg = DiffusionConfig(chunk=4, hidden=32, denoiser=kind, film_blocks=2)
    net = make_denoiser(obs_shape, 3, cfg)
    assert isinstance(net, cls)
    out = net(torch.randn(6, 4, 3), torch.randint(0, 50, (6,)), torch.rand(6, *obs_shape))
    assert out.shape == (6, 4, 3)


def test_film_blocks_are_counted_and_the_output_depends_on_observation_and_step():
    net = make_denoiser((5,), 2, DiffusionConfig(chunk=4, hidden=32, denoiser="film",
                                                 film_blocks=3)).eval()
    assert len(net.blocks) == 3
    x, t, o = torch.randn(2, 4, 2), torch.tensor([3, 3]), torch.randn(2, 5)
    base = net(x, t, o)
    assert not torch.allclose(base, net(x, t, o + 1.0))
    assert not torch.allclose(base, net(x, t + 20, o))


def test_film_dropout_makes_train_mode_stochastic_and_eval_mode_not():
    net = make_denoiser((5,), 2, DiffusionConfig(chunk=4, hidden=32, denoiser="film"),
                        dropout=0.5)
    x, t, o = torch.randn(2, 4, 2), torch.tensor([1, 2]), torch.randn(2, 5)
    net.train()
    assert not torch.allclose(net(x, t, o), net(x, t, o))
    net.eval()
    assert torch.equal(net(x, t, o), net(x, t, o))


def test_the_film_policy_learns_an_observation_dependent_chunk():
    """a = -0.5 o[:2] repeated over the chunk: the FiLM denoiser's samples find it."""
    cfg = DiffusionConfig(chunk=4, diffusion_steps=20, sampling_steps=4, hidden=64,
                          train_steps=600, batch_size=64, learning_rate=3e-3,
                          denoiser="film", film_blocks=2, prediction="sample")
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (512, 3)).astype(np.float32)
    chunks = np.repeat((-0.5 * obs[:, :2])[:, None, :], 4, axis=1)
    policy = DiffusionPolicy((3,), 2, cfg)
    policy.fit(obs, chunks, seed=0)
    test = rng.uniform(-1, 1, (64, 3)).astype(np.float32)
    error = np.abs(policy.act(test)[0] - (-0.5 * test[:, :2])).mean()
    assert error < 0.1
