"""Auxiliary models the query gates read: bootstrap ensembles and a binary classifier, of
the round policy's own class, fitted on D each round (Monte-Carlo dropout is the policy's
own ``dropout`` option).

Shapes: ``probs(obs)`` returns (K, B, A) action distributions for B observations.
"""
from __future__ import annotations

import numpy as np

from diseil_ros.config import PolicyConfig
from diseil_ros.policies import DiscretePolicy, make_policy
from diseil_ros.policies.stacked import fit_stacked


def aux_seed(fit_seed: int, stream: int, member: int = 0) -> int:
    return int(np.random.SeedSequence([fit_seed, 1000 + stream, member]).generate_state(1)[0] % 2**31)


def total_variation_spread(probs: np.ndarray) -> np.ndarray:
    """Mean over members of TV(p_k, p_mean): the disagreement of (K, B, A) distributions."""
    mean = probs.mean(axis=0, keepdims=True)
    return 0.5 * np.abs(probs - mean).sum(axis=2).mean(axis=0)


def discrepancy(probs: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """1 - mean probability of the learner's action: how much the members disagree with it."""
    mean = probs.mean(axis=0)
    return 1.0 - mean[np.arange(len(actions)), actions]


class Ensemble:
    """K members, each fitted on a bootstrap resample of D's demonstrations."""

    def __init__(self, obs_kind: str, obs_shape, n_actions: int, config: PolicyConfig, size: int):
        self.members = [make_policy(obs_kind, obs_shape, n_actions, config) for _ in range(size)]

    def fit(self, observations: list[np.ndarray], actions: list[np.ndarray], fit_seed: int,
            stream: int) -> None:
        rng = np.random.default_rng(aux_seed(fit_seed, stream))
        resamples = [rng.integers(0, len(actions), len(actions)) for _ in self.members]
        fit_stacked(self.members,
                    [(np.concatenate([observations[i] for i in picks]),
                      np.concatenate([actions[i] for i in picks])) for picks in resamples],
                    [aux_seed(fit_seed, stream, k + 1) for k in range(len(self.members))])

    def probs(self, observations: np.ndarray) -> np.ndarray:
        return np.stack([np.exp(m.log_probs(observations)) for m in self.members])


class BinaryClassifier:
    """P(label = 1 | observation) with the policy's architecture and two outputs."""

    def __init__(self, obs_kind: str, obs_shape, config: PolicyConfig) -> None:
        self.net: DiscretePolicy = make_policy(obs_kind, obs_shape, 2, config)
        self.constant: float | None = None

    def fit(self, observations: np.ndarray, labels: np.ndarray, seed: int) -> None:
        labels = np.asarray(labels, np.int64)
        if labels.min() == labels.max():  # one class only: nothing to learn
            self.constant = float(labels[0])
            return
        self.constant = None
        self.net.fit(observations, labels, seed)

    def prob(self, observations: np.ndarray) -> np.ndarray:
        if self.constant is not None:
            return np.full(len(observations), self.constant)
        return np.exp(self.net.log_probs(observations))[:, 1]
