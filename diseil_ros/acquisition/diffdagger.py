"""Diff-DAgger (Lee et al., 2024; reference code sean1295/DiffDAgger): the diffusion
policy's own denoising loss is the gate.

Each round the threshold is the ``flag.eta_quantile`` (0.99) quantile of the loss over the
dataset's (observation, chunk) pairs under the round's policy. During the rollout every
step's loss of the executed chunk is read by eq:flag's streaming rule
(``core.flagging.StreamingFlag``): the expert is queried once ``flag.run_length`` (2)
consecutive steps exceed it, the reference's patience. Where we differ from the reference:
it rolls out one episode at a time and hands over on the spot; we roll a pool of episodes
in lock-step and take the first (in reset order) whose rule fired, which is the same query
a sequential run would make, on the shared gate skeleton.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.acquisition.watch import GateWatch, PolicySide
from diseil_ros.core.flagging import StreamingFlag, calibrate_threshold


class DiffDAgger(GateWatch):
    name = "diffdagger"

    def prepare(self, ctx: PolicySide) -> None:
        if ctx.task.action_kind != "continuous":
            raise ValueError("diffdagger gates on a diffusion policy's denoising loss; it runs "
                             "on the continuous-action robot tasks")
        obs, chunks = ctx.dataset.arrays(ctx.policy.targets)
        self.threshold = calibrate_threshold(ctx.policy.loss(obs, chunks),
                                             self.cfg.flag.eta_quantile)

    def start_pool(self, batch: int) -> None:
        self.rules = [StreamingFlag(self.threshold, self.cfg.flag.run_length)
                      for _ in range(batch)]

    def gate(self, ctx, observations, actions, losses, episodes):
        fires = np.array([self.rules[int(e)].update(loss) for e, loss in zip(episodes, losses)],
                         bool)
        return fires, np.asarray(losses, float) / max(self.threshold, 1e-12)
