"""DropoutDAgger (Menda et al., 2017): Monte-Carlo dropout over the learner's action
distribution; the expert takes over where the dropout samples disagree.

A dropout-enabled copy of the policy's architecture (rate 0.25 in the dense layers) is
fitted on D; at every step 16 dropout samples give 16 action distributions and the signal
is their spread (mean total-variation distance to their mean). The threshold is the 0.99
quantile of that signal over D's own states (the novice is trusted where it is as certain
as on its training data), recalibrated every round; never tuned on the held-out set.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.acquisition.base import RoundContext
from diseil_ros.acquisition.gated import GatedDAgger
from diseil_ros.acquisition.uncertainty import DropoutModel, aux_seed, total_variation_spread

RATE, SAMPLES, QUANTILE = 0.25, 16, 0.99


class DropoutDAgger(GatedDAgger):
    name = "dropoutdagger"

    def prepare(self, ctx: RoundContext) -> None:
        shape = ctx.task.observation_shape(ctx.obs_kind)
        self.model = DropoutModel(ctx.obs_kind, shape, ctx.task.n_actions, self.cfg.policy,
                                  RATE, SAMPLES)
        obs, acts = ctx.dataset.arrays()
        self.model.fit(obs, acts, aux_seed(ctx.fit_seed, 2))
        self.seed = aux_seed(ctx.fit_seed, 2, 1)
        spread = total_variation_spread(self.model.probs(obs, self.seed))
        self.threshold = float(np.quantile(spread, QUANTILE))

    def gate(self, ctx, observations, actions):
        spread = total_variation_spread(self.model.probs(observations, self.seed))
        return spread > self.threshold, spread
