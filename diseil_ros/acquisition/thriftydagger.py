"""ThriftyDAgger (Hoque et al., 2021), after ryanhoque/thriftydagger: the expert takes over
when the state is novel (ensemble variance above a threshold set by a target switching
rate) or risky (a learned safety critic, Q(s, a) ~ P(task success), below 0.48).

As in the reference code: the novelty threshold is the (1 - target_rate) quantile of the
ensemble's variance on demonstrations held out from the ensemble (every tenth one here),
target_rate = 0.01; the risk threshold is the fixed 0.48 of ``switch2human_thresh2``; the
critic is trained on all data seen so far (D's expert transitions count as successes, the
learner's screened rollouts carry their episode's outcome). Where we differ: the critic is
fitted by classification on episode outcomes rather than by Bellman backups (the same
fixed point for a 0/1 terminal reward with gamma close to 1), and control does not return
to the learner within the episode (the expert finishes it, as in every gated baseline here).
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from diseil_ros.policies.device import to_numpy

from diseil_ros.acquisition.watch import GateWatch, PolicySide
from diseil_ros.acquisition.uncertainty import Ensemble, aux_seed, total_variation_spread
from diseil_ros.config import RunConfig
from diseil_ros.policies import make_policy

SIZE, TARGET_RATE, RISK_THRESHOLD, HELD_OUT_EVERY = 5, 0.01, 0.48, 10


class SafetyCritic:
    """Q(s, a) = sigmoid(head_a(s)): the policy's architecture with one logit per action."""

    def __init__(self, obs_kind, obs_shape, n_actions, config) -> None:
        self.model = make_policy(obs_kind, obs_shape, n_actions, config)
        self.constant: float | None = None

    def fit(self, observations: np.ndarray, actions: np.ndarray, success: np.ndarray, seed: int):
        y = np.asarray(success, np.float32)
        if y.min() == y.max():
            self.constant = float(y[0])
            return
        self.constant = None
        net, generator = self.model.initialise(seed)
        x, a = self.model.training_tensors(observations, actions)
        loss_fn = nn.BCEWithLogitsLoss()
        self.model.train_minibatches(
            net, generator, (x, a, torch.as_tensor(y).to(self.model.device)),
            lambda xb, ab, tb: loss_fn(net(xb).gather(1, ab[:, None]).squeeze(1), tb),
            self.model.config.train_steps)
        net.eval()
        self.model.net = net

    @torch.no_grad()
    def safety(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        if self.constant is not None:
            return np.full(len(actions), self.constant)
        logits = self.model.fitted_net()(self.model.tensor(observations))
        chosen = torch.as_tensor(actions, dtype=torch.long).to(self.model.device)
        return to_numpy(torch.sigmoid(logits.gather(1, chosen[:, None]).squeeze(1)))


class ThriftyDAgger(GateWatch):
    name = "thriftydagger"

    def __init__(self, cfg: RunConfig) -> None:
        super().__init__(cfg)
        self.online: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (obs, actions, success)

    def prepare(self, ctx: PolicySide) -> None:
        data, task = ctx.dataset, ctx.task
        shape = task.observation_shape(ctx.obs_kind)
        held = [i for i in range(len(data)) if i % HELD_OUT_EVERY == HELD_OUT_EVERY - 1]
        train = [i for i in range(len(data)) if i not in held] or list(range(len(data)))
        self.ensemble = Ensemble(ctx.obs_kind, shape, task.n_actions, self.cfg.policy, SIZE)
        self.ensemble.fit([data.observations[i] for i in train], [data.actions[i] for i in train],
                          ctx.fit_seed, stream=4)
        reference = np.concatenate([data.observations[i] for i in (held or train)])
        self.novelty_threshold = float(np.quantile(
            total_variation_spread(self.ensemble.probs(reference)), 1.0 - TARGET_RATE))
        obs, acts = data.arrays()
        parts = [(obs, acts, np.ones(len(acts), np.float32)), *self.online]
        self.critic = SafetyCritic(ctx.obs_kind, shape, task.n_actions, self.cfg.policy)
        self.critic.fit(np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                        np.concatenate([p[2] for p in parts]), aux_seed(ctx.fit_seed, 4, 99))

    def gate(self, ctx, observations, actions, losses, episodes):
        novelty = total_variation_spread(self.ensemble.probs(observations))
        safety = self.critic.safety(observations, actions)
        fires = (novelty > self.novelty_threshold) | (safety < RISK_THRESHOLD)
        return fires, np.maximum(novelty / max(self.novelty_threshold, 1e-12),
                                 RISK_THRESHOLD / np.maximum(safety, 1e-6))

    def observe_pool(self, ctx, observations, actions, success) -> None:
        """Keep the learner's visited (state, action, outcome) for the next critic."""
        obs, acts, outcome = [], [], []
        for i, episode in enumerate(observations):
            if not episode:
                continue
            obs.append(np.stack(episode))
            acts.append(np.asarray(actions[i], np.int64))
            outcome.append(np.full(len(episode), float(success[i]), np.float32))
        if obs:
            self.online.append((np.concatenate(obs), np.concatenate(acts), np.concatenate(outcome)))
