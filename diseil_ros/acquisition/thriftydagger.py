"""ThriftyDAgger (Hoque et al., 2021), after ryanhoque/thriftydagger: the expert takes over
when the state is novel (ensemble variance above a threshold) or risky (a learned safety
critic, Q(s, a) ~ P(task success), below a threshold), both set by a target switching rate.

As in the reference code (``thrifty/algos/thriftydagger.py``): five members, each fitted on
a bootstrap resample of D's transitions; both thresholds are recomputed from the learner's
own visited states so that a fraction target_rate = 0.01 of them would switch to the
expert: the novelty threshold is the (1 - target_rate) quantile of the ensemble variance
over them, the risk threshold the target_rate quantile of the critic's safety over them.
The reference recomputes after every episode from the episodes run so far with the same
policy; a pool here runs its episodes in lock-step, so the thresholds come from the whole
pool's learner states and the gate is read over the pool when it ends. With too few
states (the reference's 25) the initial values stand: the novelty quantile over a tenth of
D's transitions held out from the ensemble, and the reference's a-priori 0.48. The critic
is trained on all data seen so far (D's expert transitions count as successes, the
learner's screened rollouts carry their episode's outcome).

Where we differ: the critic is fitted by classification on episode outcomes rather than
by Bellman backups (the same fixed point for a 0/1 terminal reward with gamma close to 1),
and control does not return to the learner within the episode: one budget unit is one
demonstration, which the expert finishes, as in every gated baseline here.
"""
from __future__ import annotations

import numpy as np
import torch
from torch import nn

from diseil_ros.policies.device import to_numpy

from diseil_ros.acquisition.base import WatchResult
from diseil_ros.acquisition.watch import GateWatch, PolicySide
from diseil_ros.acquisition.uncertainty import Ensemble, aux_seed, total_variation_spread
from diseil_ros.config import RunConfig
from diseil_ros.policies import make_policy

SIZE, TARGET_RATE, INITIAL_RISK_THRESHOLD, HELD_OUT_FRACTION, MIN_STATES = 5, 0.01, 0.48, 0.1, 25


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
        obs, acts = data.arrays()
        order = np.random.default_rng(aux_seed(ctx.fit_seed, 4, 98)).permutation(len(acts))
        n_held = int(HELD_OUT_FRACTION * len(acts))
        held, train = order[:n_held], order[n_held:]
        self.ensemble = Ensemble(ctx.obs_kind, shape, task.n_actions, self.cfg.policy, SIZE)
        self.ensemble.fit([obs[i:i + 1] for i in train], [acts[i:i + 1] for i in train],
                          ctx.fit_seed, stream=4)
        reference = obs[held] if n_held else obs
        self.initial_novelty = float(np.quantile(
            total_variation_spread(self.ensemble.probs(reference)), 1.0 - TARGET_RATE))
        parts = [(obs, acts, np.ones(len(acts), np.float32)), *self.online]
        self.critic = SafetyCritic(ctx.obs_kind, shape, task.n_actions, self.cfg.policy)
        self.critic.fit(np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                        np.concatenate([p[2] for p in parts]), aux_seed(ctx.fit_seed, 4, 99))
        self.thresholds = (self.initial_novelty, INITIAL_RISK_THRESHOLD)

    def start_pool(self, batch: int) -> None:
        self.visited: list[tuple[int, int, np.ndarray, float, float]] = []

    def signals(self, observations: np.ndarray, actions: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """(novelty, safety) of the learner's actions at B states."""
        return (total_variation_spread(self.ensemble.probs(observations)),
                self.critic.safety(observations, actions))

    def crossing(self, novelty: np.ndarray, safety: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(fires, signal) against the thresholds in force: novel or risky, and how far."""
        novel_at, risky_at = self.thresholds
        return ((novelty > novel_at) | (safety < risky_at),
                np.maximum(novelty / max(novel_at, 1e-12), risky_at / np.maximum(safety, 1e-6)))

    def gate(self, ctx, observations, actions, losses, episodes):
        return self.crossing(*self.signals(observations, actions))

    def step(self, episodes, t, observations, actions, losses, anchors) -> None:
        """Keep every visited state's novelty and safety; the gate is read when the pool
        ends, against thresholds set from the pool's own states."""
        novelty, safety = self.signals(observations, actions)
        for j, i in enumerate(int(e) for e in episodes):
            self.seen[i].append(observations[j])
            self.taken[i].append(actions[j])
            self.visited.append((i, int(t[j]), np.asarray(anchors[j], float),
                                 float(novelty[j]), float(safety[j])))

    def end(self, success: np.ndarray) -> WatchResult:
        novelty = np.array([v[3] for v in self.visited], float)
        safety = np.array([v[4] for v in self.visited], float)
        if len(self.visited) > MIN_STATES:
            self.thresholds = (float(np.quantile(novelty, 1.0 - TARGET_RATE)),
                               float(np.quantile(safety, TARGET_RATE)))
        fires, signal = self.crossing(novelty, safety)
        for (episode, t, anchor, _, _), fired, value in zip(self.visited, fires, signal):
            if fired and episode not in self.first:  # visited is in step order
                self.first[episode] = (t, anchor, float(value))
        return super().end(success)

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
