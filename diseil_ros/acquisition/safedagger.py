"""SafeDAgger (Zhang & Cho, 2017): a safety classifier predicts whether the learner's
action deviates from the expert's at a state; the expert takes over when it says unsafe.

Labels come from cross-fitting, as the original trains its safety policy on data the
learner was not fitted to: D's demonstrations are split in two folds, a learner of the
same class is fitted on each fold and labels the other (1 when its greedy action differs
from the expert's, the discrete form of ||pi(s) - pi*(s)|| > tau). The classifier, the
policy's architecture with two outputs, is fitted on all of D with those labels. The gate
fires when P(unsafe | s) > 0.5, the classifier's own decision rule.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.acquisition.base import RoundContext
from diseil_ros.acquisition.gated import GatedDAgger
from diseil_ros.acquisition.uncertainty import BinaryClassifier, aux_seed
from diseil_ros.policies import make_policy

THRESHOLD = 0.5


class SafeDAgger(GatedDAgger):
    name = "safedagger"

    def prepare(self, ctx: RoundContext) -> None:
        data, task = ctx.dataset, ctx.task
        shape = task.observation_shape(ctx.obs_kind)
        folds = [list(range(0, len(data), 2)), list(range(1, len(data), 2))]
        labels = [np.zeros(len(a), np.int64) for a in data.actions]
        for k, (train, held) in enumerate([(folds[0], folds[1]), (folds[1], folds[0])]):
            if not train or not held:
                continue
            learner = make_policy(ctx.obs_kind, shape, task.n_actions, self.cfg.policy)
            learner.fit(np.concatenate([data.observations[i] for i in train]),
                        np.concatenate([data.actions[i] for i in train]), aux_seed(ctx.fit_seed, 1, k))
            for i in held:
                predicted, _ = learner.act(data.observations[i])
                labels[i] = (predicted != data.actions[i]).astype(np.int64)
        self.classifier = BinaryClassifier(ctx.obs_kind, shape, self.cfg.policy)
        self.classifier.fit(np.concatenate(data.observations), np.concatenate(labels),
                            aux_seed(ctx.fit_seed, 1, 9))

    def gate(self, ctx, observations, actions):
        unsafe = self.classifier.prob(observations)
        return unsafe > THRESHOLD, unsafe
