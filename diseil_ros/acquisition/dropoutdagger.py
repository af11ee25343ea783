"""DropoutDAgger (Menda et al., 2017): Monte-Carlo dropout over the learner's action
distribution; the expert takes over where the dropout samples disagree.

A dropout-enabled copy of the policy's architecture (rate 0.25 in the dense layers) is
fitted on D; at every step 16 dropout samples give 16 action distributions and the signal
is their spread (mean total-variation distance to their mean). The threshold is the 0.99
quantile of that signal over D's own states (the novice is trusted where it is as certain
as on its training data), recalibrated every round; never tuned on the held-out set.
On the continuous robot tasks the dropout copy is the diffusion policy with dropout in its
noise network; its 16 samples start from one noise draw, so their spread is dropout's
alone, and the signal is their mean RMS distance to the mean action.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, cast

import numpy as np

from diseil_ros.acquisition.watch import GateWatch, PolicySide
from diseil_ros.acquisition.uncertainty import aux_seed, total_variation_spread
from diseil_ros.policies import DiscretePolicy, make_task_policy

if TYPE_CHECKING:
    from diseil_ros.policies.diffusion import DiffusionPolicy

RATE, SAMPLES, QUANTILE = 0.25, 16, 0.99


class DropoutDAgger(GateWatch):
    name = "dropoutdagger"

    def prepare(self, ctx: PolicySide) -> None:
        self.model = make_task_policy(ctx.task, ctx.obs_kind, self.cfg, dropout=RATE)
        obs, targets = ctx.dataset.arrays(self.model.targets)
        self.model.fit(obs, targets, aux_seed(ctx.fit_seed, 2))
        self.seed = aux_seed(ctx.fit_seed, 2, 1)
        self.threshold = float(np.quantile(self._spread(obs), QUANTILE))

    def _spread(self, observations: np.ndarray) -> np.ndarray:
        if isinstance(self.model, DiscretePolicy):
            return total_variation_spread(self.model.dropout_probs(observations, SAMPLES, self.seed))
        samples = cast("DiffusionPolicy", self.model).dropout_samples(observations, SAMPLES,
                                                                      self.seed)
        return np.sqrt(((samples - samples.mean(axis=0)) ** 2).mean(axis=2)).mean(axis=0)

    def gate(self, ctx, observations, actions, losses, episodes):
        spread = self._spread(observations)
        return spread > self.threshold, spread
