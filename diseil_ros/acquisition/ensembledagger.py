"""EnsembleDAgger (Menda et al., 2019): the learner is trusted only where an ensemble
agrees with it and with itself: the expert takes over when the ensemble's variance or its
discrepancy from the learner's action exceeds a threshold.

Five members of the policy's class, each fitted on a bootstrap resample of D's
demonstrations. Variance: mean total-variation distance of the members' action
distributions to their mean; discrepancy: 1 - the ensemble's mean probability of the
learner's action. Each threshold is the 0.99 quantile of its signal over D's states,
recalibrated every round.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.acquisition.watch import GateWatch, PolicySide
from diseil_ros.acquisition.uncertainty import Ensemble, discrepancy, total_variation_spread

SIZE, QUANTILE = 5, 0.99


class EnsembleDAgger(GateWatch):
    name = "ensembledagger"

    def prepare(self, ctx: PolicySide) -> None:
        shape = ctx.task.observation_shape(ctx.obs_kind)
        self.ensemble = Ensemble(ctx.obs_kind, shape, ctx.task.n_actions, self.cfg.policy, SIZE)
        self.ensemble.fit(ctx.dataset.observations, ctx.dataset.actions, ctx.fit_seed, stream=3)
        obs, _ = ctx.dataset.arrays()
        probs = self.ensemble.probs(obs)
        learner, _ = ctx.policy.act(obs)
        self.tau_variance = float(np.quantile(total_variation_spread(probs), QUANTILE))
        self.tau_discrepancy = float(np.quantile(discrepancy(probs, learner), QUANTILE))

    def gate(self, ctx, observations, actions, losses, episodes):
        probs = self.ensemble.probs(observations)
        variance, disagreement = total_variation_spread(probs), discrepancy(probs, actions)
        fires = (variance > self.tau_variance) | (disagreement > self.tau_discrepancy)
        return fires, np.maximum(variance / max(self.tau_variance, 1e-12),
                                 disagreement / max(self.tau_discrepancy, 1e-12))
