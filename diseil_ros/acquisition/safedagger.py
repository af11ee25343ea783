"""SafeDAgger (Zhang & Cho, 2017): a safety classifier predicts whether the learner's
action deviates from the expert's at a state; the expert takes over when it says unsafe.

Labels come from cross-fitting, as the original trains its safety policy on data the
learner was not fitted to: D's demonstrations are split in two folds, a learner of the
same class is fitted on each fold and labels the other: 1 when its greedy action is not as
good as the expert's (discrete actions, the discrete form of ||pi(s) - pi*(s)|| > tau:
on GridWorld a move off every shortest path, since the BFS expert's choice among equally
short moves is a tie-break that the symmetric copies teach the learner to ignore; where a
task cannot name its equally good actions, any action but the expert's), or,
on the continuous robot tasks, when the RMS per-dimension deviation of its action from the
expert's exceeds tau = 0.25 (an eighth of the [-1, 1] action range; the original leaves tau
a fixed hyperparameter of the action space). The classifier, the MLP / CNN of the task's
observations with two outputs, is fitted on all of D with those labels. The gate fires when
P(unsafe | s) > 0.5, the classifier's own decision rule.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.acquisition.watch import GateWatch, PolicySide
from diseil_ros.acquisition.uncertainty import BinaryClassifier, aux_seed
from diseil_ros.policies import make_task_policy
from diseil_ros.policies.stacked import fit_stacked

THRESHOLD = 0.5
TAU_CONTINUOUS = 0.25


def deviates(predicted: np.ndarray, expert: np.ndarray,
             optimal: np.ndarray | None = None) -> np.ndarray:
    """Per-state 0/1 labels: the learner's action is not the expert's (within tau), or, given
    the (T, n_actions) mask of the actions as good as the expert's, not one of them."""
    predicted, expert = np.asarray(predicted), np.asarray(expert)
    if expert.ndim == 1 and optimal is not None:
        return (~optimal[np.arange(len(predicted)), predicted.astype(np.int64)]).astype(np.int64)
    if expert.ndim == 1:
        return (predicted != expert).astype(np.int64)
    rms = np.sqrt(np.mean((predicted - expert) ** 2, axis=1))
    return (rms > TAU_CONTINUOUS).astype(np.int64)


class SafeDAgger(GateWatch):
    name = "safedagger"

    def prepare(self, ctx: PolicySide) -> None:
        data, task = ctx.dataset, ctx.task
        shape = task.observation_shape(ctx.obs_kind)
        folds = [list(range(0, len(data), 2)), list(range(1, len(data), 2))]
        labels = [np.zeros(len(a), np.int64) for a in data.actions]
        splits = [(k, train, held) for k, (train, held)
                  in enumerate([(folds[0], folds[1]), (folds[1], folds[0])]) if train and held]
        learners = [make_task_policy(task, ctx.obs_kind, self.cfg) for _ in splits]
        fold_data = [(np.concatenate([data.observations[i] for i in train]),
                      np.concatenate([learner.targets(data.actions[i]) for i in train]))
                     for learner, (_, train, _) in zip(learners, splits)]
        seeds = [aux_seed(ctx.fit_seed, 1, k) for k, _, _ in splits]
        fit_stacked(learners, fold_data, seeds)
        for learner, (_, _, held) in zip(learners, splits):
            for i in held:
                states = data.states_of(i)
                optimal = None if states is None else task.optimal_actions(states)
                labels[i] = deviates(learner.predict(data.observations[i]), data.actions[i],
                                     optimal)
        self.classifier = BinaryClassifier(ctx.obs_kind, shape, self.cfg.policy)
        self.classifier.fit(np.concatenate(data.observations), np.concatenate(labels),
                            aux_seed(ctx.fit_seed, 1, 9))

    def gate(self, ctx, observations, actions, losses, episodes):
        unsafe = self.classifier.prob(observations)
        return unsafe > THRESHOLD, unsafe
