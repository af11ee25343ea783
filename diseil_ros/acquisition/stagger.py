"""STAGGER (Li et al., 2025; interactive hybrid imitation learning), GridWorld only: the
expert labels single states instead of demonstrating trajectories.

Each round the learner is rolled out on one screening pool and every visited state is
scored by the learner's uncertainty (the entropy of its action distribution; a watch, so
it runs where the policy lives); the expert then labels the Q most uncertain distinct
states with its action. Budget accounting, so the comparison is fair: one round costs one
demonstration of the budget B, and Q is the expert effort of an average demonstration, the
mean number of expert steps in the run's D0 demonstrations (rounded, at least 1). The
expert-steps column of the summary records Q for every round.
"""
from __future__ import annotations

import time
from typing import TYPE_CHECKING, cast

import numpy as np

from diseil_ros.acquisition.base import (Acquisition, AcquisitionMethod, RoundContext,
                                          StageSeconds, WatchResult)
from diseil_ros.acquisition.watch import PolicySide, RolloutWatch
from diseil_ros.config import RunConfig
from diseil_ros.core.prescribe import Kind, Prescription
from diseil_ros.core.records import Query
from diseil_ros.core.types import Start

if TYPE_CHECKING:
    from diseil_ros.policies import DiscretePolicy

TIME_INDEX = 2  # GridWorld's anchor is (row, col, t, *xi): a state is scored without its t


class StaggerWatch(RolloutWatch):
    """Scores every visited state by the learner's action entropy; keeps the Q highest."""

    def __init__(self, cfg: RunConfig) -> None:
        if cfg.task != "gridworld":
            raise ValueError("STAGGER queries single states and is compared on GridWorld only")
        super().__init__(cfg)
        self.queries_per_round: int | None = None

    def prepare(self, side: PolicySide) -> None:
        if self.queries_per_round is None:
            d0 = side.dataset.actions[: self.cfg.d0_size]
            self.queries_per_round = max(1, int(round(np.mean([len(a) for a in d0]))))

    def begin(self, batch: int) -> None:
        self.scored: dict[tuple[float, ...], tuple[float, np.ndarray, int, int]] = {}

    def step(self, episodes, t, observations, actions, losses, anchors) -> None:
        logp = cast("DiscretePolicy", self.side.policy).log_probs(observations)
        entropy = -(np.exp(logp) * logp).sum(axis=1)
        for j in range(len(episodes)):
            key = tuple(np.delete(anchors[j], TIME_INDEX))
            if key not in self.scored or entropy[j] > self.scored[key][0]:
                self.scored[key] = (float(entropy[j]), np.asarray(anchors[j], float),
                                    int(episodes[j]), int(t[j]))

    def end(self, success: np.ndarray) -> WatchResult:
        if self.queries_per_round is None:
            raise RuntimeError("STAGGER's watch was not prepared")
        ranked = sorted(self.scored.values(), key=lambda item: -item[0])[: self.queries_per_round]
        n_failed = int((~np.asarray(success, bool)).sum())
        if not ranked:
            return WatchResult(False, n_failed=n_failed)
        entropy, _, episode, step = ranked[0]
        return WatchResult(True, episode, step, entropy, len(ranked), n_failed,
                           np.stack([anchor for _, anchor, _, _ in ranked]),
                           not bool(success[episode]))


class Stagger(AcquisitionMethod):
    name = "stagger"

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        t0 = time.perf_counter()
        ctx.stages.prepare_watch(ctx.round_index, ctx.fit_seed)
        configs = ctx.sample_resets(ctx.rollouts_per_pool)
        found = ctx.stages.watched_rollout(ctx.round_index, 0, configs)
        if not found.found:
            self.stop_reason = "no state visited"
            return None
        start = Start(configs[found.episode], found.states[0], found.step)
        return Acquisition(Prescription(Kind.STATES, (), start, self.name),
                           query=Query(found.signal, 1, found.candidates, found.n_failed,
                                       found.step, found.episode_failed),
                           labelled_states=found.states,
                           timings=StageSeconds(rollout_seconds=time.perf_counter() - t0))
