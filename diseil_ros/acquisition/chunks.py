"""How a rollout asks a policy for actions: one call per step, or a chunk executed for
several steps (Diffusion Policy's action execution horizon).

``actor_for(policy)`` gives the rollout's actor. Its ``step(observations, keys, steps,
with_loss)`` takes the live episodes' observations (B, ...), a key naming each episode
(an index in process, (rollout id, episode id) in the policy node) and each episode's step
(B,), and returns their actions (B, A) and, ``with_loss``, their per-step losses (B,).

With ``diffusion.execute`` = n > 1, an episode samples a chunk at its first step and then
every n steps, and in between takes the chunk's next action. The per-step loss DISEIL's
flag reads stays defined at every executed step: it is the denoising loss of the
observation with the part of the chunk still to be executed from it (padded with the
chunk's last action to H, as training chunks are padded at an episode's end). t* is
therefore a step like any other, inside a chunk or at its start. With n = 1 every step
samples afresh and the loss is that of the sampled chunk: ``policy.act`` exactly.
"""
from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np


class StepActor:
    """One policy call per step (every discrete policy; a diffusion policy with n = 1)."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy

    def step(self, observations: np.ndarray, keys: Sequence[Hashable], steps: np.ndarray,
             with_loss: bool) -> tuple[np.ndarray, np.ndarray | None]:
        if with_loss:
            actions, losses = self.policy.act(observations)
            return actions, losses
        return self.policy.predict(observations), None


class ChunkExecution:
    """Each episode executes ``execute`` actions of a sampled chunk before sampling again."""

    def __init__(self, policy: Any, execute: int) -> None:
        self.policy, self.execute = policy, execute
        self._chunks: dict[Hashable, tuple[np.ndarray, int]] = {}  # key -> (chunk (H, A), start)

    def step(self, observations: np.ndarray, keys: Sequence[Hashable], steps: np.ndarray,
             with_loss: bool) -> tuple[np.ndarray, np.ndarray | None]:
        steps = np.asarray(steps, np.int64)
        due = [j for j, key in enumerate(keys) if not self._current(key, int(steps[j]))]
        if due:
            sampled = self.policy.sample(observations[due])
            for j, chunk in zip(due, sampled):
                self._chunks[keys[j]] = (chunk, int(steps[j]))
        remaining = np.stack([self._remaining(key, int(t)) for key, t in zip(keys, steps)])
        actions = remaining[:, 0]
        return actions, (self.policy.loss(observations, remaining) if with_loss else None)

    def _current(self, key: Hashable, step: int) -> bool:
        entry = self._chunks.get(key)
        return entry is not None and 0 <= step - entry[1] < self.execute

    def _remaining(self, key: Hashable, step: int) -> np.ndarray:
        chunk, start = self._chunks[key]
        offset = step - start
        return np.concatenate([chunk[offset:], np.repeat(chunk[-1:], offset, axis=0)])


def actor_for(policy: Any) -> StepActor | ChunkExecution:
    """The actor a rollout of ``policy`` steps with (fresh for every rollout)."""
    execute = int(getattr(policy, "execute", 1))
    return ChunkExecution(policy, execute) if execute > 1 else StepActor(policy)
