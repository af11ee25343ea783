"""Diff-DAgger (Lee et al., 2024; reference code sean1295/DiffDAgger): the diffusion
policy's own denoising loss is the gate.

Each round the threshold is the alpha-quantile (0.99) of the loss over the dataset's
(observation, chunk) pairs under the round's policy (``diffdagger_rule``). During the
rollout every step's loss of the executed chunk is compared with it, and the expert is
queried once ``patience`` (2) of the last ``window`` (2) steps exceed it. Where we differ
from the reference: it rolls out one episode at a time and hands over on the spot; we
roll a pool of episodes in lock-step and take the first (in reset order) whose rule fired,
which is the same query a sequential run would make, on the shared gated skeleton.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from diseil_ros.acquisition.base import RoundContext
from diseil_ros.acquisition.diffdagger_rule import ALPHA, PATIENCE, loss_threshold
from diseil_ros.acquisition.gated import GatedDAgger


class DiffDAgger(GatedDAgger):
    name = "diffdagger"
    window = PATIENCE

    def prepare(self, ctx: RoundContext) -> None:
        if ctx.task.action_kind != "continuous" or not hasattr(ctx.policy, "targets"):
            raise ValueError("diffdagger gates on a diffusion policy's denoising loss; it runs "
                             "on the continuous-action robot tasks")
        obs, chunks = ctx.dataset.arrays(ctx.policy.targets)
        self.threshold = loss_threshold(ctx.policy.loss(obs, chunks), ALPHA)

    def start_pool(self, batch: int) -> None:
        self.recent = [deque(maxlen=self.window) for _ in range(batch)]

    def gate(self, ctx, observations, actions, losses, episodes):
        fires = np.zeros(len(losses), bool)
        for j, (episode, loss) in enumerate(zip(episodes, losses)):
            window = self.recent[int(episode)]
            window.append(float(loss) > self.threshold)
            fires[j] = sum(window) >= PATIENCE
        return fires, np.asarray(losses, float) / max(self.threshold, 1e-12)
