"""STAGGER (Li et al., 2025; interactive hybrid imitation learning), GridWorld only: the
expert labels single states instead of demonstrating trajectories.

Each round the learner is rolled out on the same screening pool as every other method and
every visited state is scored by the learner's uncertainty (the entropy of its action
distribution); the expert then labels the Q most uncertain distinct states with its
action. Budget accounting, so the comparison is fair: one round costs one demonstration
of the budget B, and Q is the expert effort of an average demonstration, the mean number of
expert steps in the run's D0 demonstrations (rounded, at least 1). The expert-steps column
of the summary records Q for every round.
"""
from __future__ import annotations

import time

import numpy as np

from diseil_ros.acquisition.base import Acquisition, AcquisitionMethod, RoundContext
from diseil_ros.config import RunConfig


class Stagger(AcquisitionMethod):
    name = "stagger"

    def __init__(self, cfg: RunConfig) -> None:
        if cfg.task != "gridworld":
            raise ValueError("STAGGER queries single states and is compared on GridWorld only")
        self.cfg = cfg
        self.queries_per_round: int | None = None

    def acquire(self, ctx: RoundContext) -> Acquisition | None:
        t0 = time.perf_counter()
        if self.queries_per_round is None:
            d0 = ctx.dataset.actions[: self.cfg.d0_size]
            self.queries_per_round = max(1, int(round(np.mean([len(a) for a in d0]))))
        configs = ctx.sample_resets(self.cfg.rollouts_per_round)
        task, policy = ctx.task, ctx.policy
        state = task.reset(configs)
        scored: dict[tuple[float, ...], tuple[float, np.ndarray]] = {}
        while not state.done.all():
            live = np.flatnonzero(~state.done)
            obs = task.observe(state, ctx.obs_kind)[live]
            logp = policy.log_probs(obs)
            entropy = -(np.exp(logp) * logp).sum(axis=1)
            anchors = task.anchor(state)[live]
            acts = logp.argmax(axis=1)
            for j in range(len(live)):
                key = tuple(np.delete(anchors[j], 2))  # the state without its time index
                if key not in scored or entropy[j] > scored[key][0]:
                    scored[key] = (float(entropy[j]), anchors[j])
            full = np.zeros(state.batch, np.int64)
            full[live] = acts
            state = task.step(state, full)
        ranked = sorted(scored.values(), key=lambda item: -item[0])[: self.queries_per_round]
        labelled = np.stack([anchor for _, anchor in ranked])
        record = {"n_failures": int((~state.success).sum()), "prescription_kind": "STATES",
                  "prescriber": self.name, "queries": len(ranked),
                  "max_entropy": ranked[0][0], "rejected": []}
        return Acquisition(labelled[0, 3:], True, labelled[0], record,
                           {"rollout_seconds": time.perf_counter() - t0, "method_seconds": 0.0},
                           labelled_states=labelled)
