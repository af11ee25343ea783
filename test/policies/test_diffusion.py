"""The diffusion policy: schedule, chunking, deterministic per-step loss, learning."""
import numpy as np
import pytest
import torch

from diseil_ros.config import DiffusionConfig
from diseil_ros.policies.diffusion import (DiffusionPolicy, action_chunks, cosine_alpha_bars,
                                          learning_rate_factor)

SMALL = DiffusionConfig(chunk=4, diffusion_steps=20, sampling_steps=4, hidden=64,
                        train_steps=600, batch_size=64, learning_rate=3e-3)


def test_cosine_schedule_decreases_inside_the_unit_interval():
    abar = cosine_alpha_bars(50)
    assert abar.shape == (50,) and torch.all(abar[1:] < abar[:-1])
    assert 0.99 < abar[0] < 1.0 and 0.0 < abar[-1] < 0.01


def test_learning_rate_warms_up_linearly_then_decays_by_half_a_cosine():
    cfg = DiffusionConfig(train_steps=1100, warmup_steps=100)
    assert learning_rate_factor(0, cfg) == pytest.approx(0.01)
    assert learning_rate_factor(49, cfg) == pytest.approx(0.5)
    assert learning_rate_factor(100, cfg) == pytest.approx(1.0)
    assert learning_rate_factor(600, cfg) == pytest.approx(0.5)  # half-way through the decay
    assert learning_rate_factor(850, cfg) == pytest.approx(0.5 * (1 + np.cos(np.pi * 0.75)))
    assert learning_rate_factor(1100, cfg) == pytest.approx(0.0, abs=1e-12)
    constant = DiffusionConfig(lr_schedule="constant")
    assert {learning_rate_factor(k, constant) for k in (0, 100, 4999)} == {1.0}


def test_the_schedule_reaches_the_optimizer(monkeypatch):
    cfg = DiffusionConfig(chunk=2, diffusion_steps=10, hidden=16, train_steps=20, warmup_steps=5,
                          batch_size=8)
    policy = DiffusionPolicy((3,), 2, cfg)
    rng = np.random.default_rng(1)
    rates = []
    original = torch.optim.AdamW.step

    def record(self, *args, **kwargs):
        rates.append(self.param_groups[0]["lr"])
        return original(self, *args, **kwargs)

    monkeypatch.setattr(torch.optim.AdamW, "step", record)
    policy.fit(rng.normal(size=(16, 3)).astype(np.float32),
               rng.uniform(-1, 1, (16, 2, 2)).astype(np.float32), seed=0)
    assert rates == pytest.approx([cfg.learning_rate * learning_rate_factor(k, cfg) for k in range(20)])


def test_average_last_acts_with_the_mean_of_the_last_iterates(monkeypatch):
    cfg = DiffusionConfig(chunk=2, diffusion_steps=10, hidden=16, train_steps=8, warmup_steps=2,
                          batch_size=8, average_last=0.25)  # the iterates after steps 6 and 7
    policy = DiffusionPolicy((3,), 2, cfg)
    rng = np.random.default_rng(1)
    iterates = []
    original = torch.optim.AdamW.step

    def record(self, *args, **kwargs):
        out = original(self, *args, **kwargs)
        iterates.append([p.detach().clone() for p in self.param_groups[0]["params"]])
        return out

    monkeypatch.setattr(torch.optim.AdamW, "step", record)
    policy.fit(rng.normal(size=(16, 3)).astype(np.float32),
               rng.uniform(-1, 1, (16, 2, 2)).astype(np.float32), seed=0)
    assert len(iterates) == 8
    for acting, last, before in zip(policy.net.parameters(), iterates[-1], iterates[-2]):
        torch.testing.assert_close(acting.detach(), (last + before) / 2)
    iterates.clear()  # a share below one step still averages the last iterate, not none
    tiny = DiffusionPolicy((3,), 2, cfg.model_copy(update={"average_last": 0.01}))
    tiny.fit(rng.normal(size=(16, 3)).astype(np.float32),
             rng.uniform(-1, 1, (16, 2, 2)).astype(np.float32), seed=0)
    for acting, last in zip(tiny.net.parameters(), iterates[-1]):
        torch.testing.assert_close(acting.detach(), last)
    with pytest.raises(ValueError, match="set one of them"):
        DiffusionConfig(ema_decay=0.99, average_last=0.1)


def test_chunks_pad_with_the_last_action():
    acts = np.array([[0.0], [1.0], [2.0]])
    assert action_chunks(acts, 2)[:, :, 0].tolist() == [[0, 1], [1, 2], [2, 2]]


@pytest.fixture(scope="module")
def fitted():
    """A policy fitted on a - 0.5 * o mapping (each chunk repeats it)."""
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (512, 3)).astype(np.float32)
    target = -0.5 * obs[:, :2]
    chunks = np.repeat(target[:, None, :], SMALL.chunk, axis=1)
    policy = DiffusionPolicy((3,), 2, SMALL)
    report = policy.fit(obs, chunks, seed=0)
    return policy, obs, chunks, report


def test_learns_the_mapping_and_acts_batched(fitted):
    policy, obs, chunks, report = fitted
    assert report.training_losses.shape == (512,) and report.seconds > 0
    actions, losses = policy.act(obs[:64])
    assert actions.shape == (64, 2) and losses.shape == (64,)
    assert np.abs(actions - chunks[:64, 0]).mean() < 0.15
    assert np.all(np.abs(policy.sample(obs[:8])) <= 1.0)


def test_per_step_loss_is_deterministic_and_flags_off_policy_actions(fitted):
    policy, obs, chunks, _ = fitted
    first = policy.loss(obs[:32], chunks[:32])
    assert np.array_equal(first, policy.loss(obs[:32], chunks[:32]))
    wrong = np.clip(chunks[:32] + 0.8, -1, 1)
    assert policy.loss(obs[:32], wrong).mean() > 2 * first.mean()


def test_the_batched_per_step_loss_matches_the_step_by_step_one(fitted):
    """One forward pass over the S diffusion steps (the GPU's path) gives the loss of S
    passes (the CPU's, unchanged) up to float rounding; on the CPU the default is S passes."""
    policy, obs, chunks, _ = fitted
    looped = policy.loss(obs[:32], chunks[:32])
    np.testing.assert_array_equal(looped, policy.loss(obs[:32], chunks[:32], batched=False))
    np.testing.assert_allclose(policy.loss(obs[:32], chunks[:32], batched=True), looped,
                               rtol=1e-5, atol=1e-7)
    images = np.random.default_rng(1).integers(0, 255, (6, 3, 84, 84), dtype=np.uint8)
    cnn = DiffusionPolicy((3, 84, 84), 2, SMALL.model_copy(update={"train_steps": 3}))
    cnn.fit(images, chunks[:6], seed=1)
    np.testing.assert_allclose(cnn.loss(images, chunks[:6], batched=True),
                               cnn.loss(images, chunks[:6]), rtol=1e-5, atol=1e-7)


def test_shapes_are_checked_and_images_are_encoded():
    policy = DiffusionPolicy((3, 84, 84), 7, SMALL.model_copy(update={"train_steps": 3}))
    with pytest.raises(RuntimeError, match="not been fitted"):
        policy.sample(np.zeros((1, 3, 84, 84), np.uint8))
    images = np.random.default_rng(0).integers(0, 255, (16, 3, 84, 84), dtype=np.uint8)
    policy.fit(images, np.zeros((16, SMALL.chunk, 7), np.float32), seed=1)
    assert policy.act(images[:2])[0].shape == (2, 7)
    with pytest.raises(ValueError, match="action chunks"):
        policy.loss(images[:2], np.zeros((2, 7)))


def test_rollout_noise_is_fresh_each_call_and_repeats_after_the_same_fit(fitted):
    policy, obs, chunks, _ = fitted
    again = DiffusionPolicy((3,), 2, SMALL)
    again.fit(obs, chunks, seed=0)
    policy.fit(obs, chunks, seed=0)  # restart the fixture's noise stream too
    first, second = policy.sample(obs[:4]), policy.sample(obs[:4])
    assert not np.array_equal(first, second)  # a new draw of the stochastic policy
    np.testing.assert_array_equal(first, again.sample(obs[:4]))
    np.testing.assert_array_equal(second, again.sample(obs[:4]))
    np.testing.assert_array_equal(policy.sample(obs[:4], seed=7), policy.sample(obs[:4], seed=7))


def test_relative_normalised_chunks_round_trip_and_are_learned():
    """Chunks relative to observation entries (0, 1), min-max normalised per step: the
    encoding inverts exactly, the training chunks span [-1, 1] in the denoiser's space, and
    a fitted policy acts in the task's absolute units."""
    cfg = SMALL.model_copy(update={"relative_actions": True, "normalize_actions": True})
    rng = np.random.default_rng(0)
    obs = rng.uniform(-0.8, 0.8, (512, 3)).astype(np.float32)
    steps = 0.02 * (1 + np.arange(cfg.chunk))[None, :, None]  # the pusher moving +x, +y
    chunks = (obs[:, None, :2] + steps * np.sign(obs[:, None, 2:3])).astype(np.float32)
    policy = DiffusionPolicy((3,), 2, cfg, action_origin=(0, 1))
    policy.fit(obs, chunks, seed=0)
    x, y = torch.as_tensor(obs), torch.as_tensor(chunks)
    z = policy._encode(x, y)
    assert float(z.min()) == pytest.approx(-1.0) and float(z.max()) == pytest.approx(1.0)
    torch.testing.assert_close(policy._decode(x, z), y)
    # step h's displacement is +-0.02 (h + 1): half-range 0.02 (h + 1), centre 0
    torch.testing.assert_close(policy._half_range[:, 0], torch.tensor([0.02, 0.04, 0.06, 0.08]))
    actions = policy.predict(obs[:64])
    assert np.abs(actions - chunks[:64, 0]).mean() < 0.01  # a fifth of one step
    with pytest.raises(ValueError, match="origin"):
        DiffusionPolicy((3,), 2, cfg, action_origin=(0,))


def test_clean_chunk_prediction_learns_and_its_loss_flags_off_policy_chunks():
    """prediction: sample trains f_theta(x_t, t, o) towards the chunk itself; the policy
    still acts in the task's units, and the per-step loss compares f_theta with the chunk."""
    cfg = SMALL.model_copy(update={"prediction": "sample"})
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (512, 3)).astype(np.float32)
    chunks = np.repeat((-0.5 * obs[:, :2])[:, None, :], cfg.chunk, axis=1)
    policy = DiffusionPolicy((3,), 2, cfg)
    policy.fit(obs, chunks, seed=0)
    assert np.abs(policy.predict(obs[:64]) - chunks[:64, 0]).mean() < 0.15
    first = policy.loss(obs[:32], chunks[:32])
    assert np.array_equal(first, policy.loss(obs[:32], chunks[:32]))
    assert policy.loss(obs[:32], np.clip(chunks[:32] + 0.8, -1, 1)).mean() > 2 * first.mean()
