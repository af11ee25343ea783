"""Chunk execution: a sampled chunk is executed for n steps per episode, with a per-step
loss at every executed step."""
import numpy as np
import pytest

from diseil_ros.acquisition.chunks import ChunkExecution, StepActor, actor_for
from diseil_ros.config import ConfigError, DiffusionConfig, load_config
from diseil_ros.policies.diffusion import DiffusionPolicy

SMALL = DiffusionConfig(chunk=4, execute=3, diffusion_steps=20, sampling_steps=4, hidden=32,
                        train_steps=50, batch_size=32)


@pytest.fixture(scope="module")
def policy():
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, (64, 3)).astype(np.float32)
    chunks = np.repeat((-0.5 * obs[:, :2])[:, None, :], SMALL.chunk, axis=1)
    p = DiffusionPolicy((3,), 2, SMALL)
    p.fit(obs, chunks, seed=0)
    return p


def test_an_episode_executes_n_actions_of_each_chunk(policy, monkeypatch):
    actor = actor_for(policy)
    assert isinstance(actor, ChunkExecution) and actor.execute == 3
    sampled = []
    original = policy.sample
    monkeypatch.setattr(policy, "sample", lambda o: sampled.append(len(o)) or original(o))
    obs = np.zeros((2, 3), np.float32)
    taken = []
    for t in range(7):
        actions, losses = actor.step(obs, [0, 1], np.full(2, t), True)
        taken.append(actions)
        assert losses.shape == (2,)
    assert sampled == [2, 2, 2]  # at steps 0, 3 and 6
    chunk, start = actor._chunks[0]
    assert start == 6 and np.array_equal(taken[6][0], chunk[0])
    # within a chunk the loss is that of the part still to be executed, padded
    first, _ = actor._chunks[1]
    rest = np.concatenate([first[1:], first[-1:]])[None]
    again = actor.step(obs[:1], [1], np.array([7]), True)
    np.testing.assert_allclose(again[1], policy.loss(obs[:1], rest))
    # a step asked again is answered with the same action, without a new sample
    np.testing.assert_array_equal(actor.step(obs[:1], [1], np.array([7]), False)[0], again[0])
    assert sampled == [2, 2, 2]


def test_one_action_per_chunk_is_the_policy_s_own_act(policy):
    one = policy.config.model_copy(update={"execute": 1})
    single = DiffusionPolicy((3,), 2, one)
    assert isinstance(actor_for(single), StepActor)
    with pytest.raises(ConfigError, match="execute"):
        load_config(task="pusht", overrides={"diffusion": {"execute": 9, "chunk": 8}})
